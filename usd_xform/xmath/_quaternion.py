"""Unit quaternions <-> rotation matrices.

Quaternions are ``(w, x, y, z)``, real part first, as ``Gf.Quatd``.  The matrix of a
unit quaternion ``q`` is USD's (``Gf.Matrix3d(Gf.Rotation(q))``): in row-vector form,
``p @ R`` equals the rotation ``q p q*``; ``(cos(a/2), sin(a/2) * axis)`` is the
right-handed rotation by ``a`` about ``axis``, the same as
``axis_rotation``/``matrix_from_euler`` give.
"""

from __future__ import annotations

import numpy as np

from ._arrays import as_array


def matrix_from_quaternion(q, normalize: bool = True) -> np.ndarray:
    """Rotation matrices of quaternions.

    Parameters
    ----------
    q : array-like, shape (..., 4)
        ``(w, x, y, z)``.
    normalize : bool, default True
        Normalize ``q`` first (a zero quaternion gives the identity), so that the
        result is always a rotation.  False applies the unit-quaternion formula to
        ``q`` as it is, which is what ``Gf.Matrix3d(q)`` and
        ``UsdSkel.MakeTransform`` do: a non-unit ``q`` then gives a matrix that is
        not orthonormal.  (The ``orient`` op is different again, see
        :func:`usd_xform.xmath.orient_matrix`.)

    Returns
    -------
    R : ndarray, shape (..., 3, 3)
        Row-vector convention; proper rotations for unit (or normalized) ``q``.
    """
    q = as_array(q, (4,), "q")
    if normalize:
        norm = np.linalg.norm(q, axis=-1, keepdims=True)
        identity = np.array([1.0, 0.0, 0.0, 0.0])
        q = np.where(norm > 0.0, q / np.where(norm > 0.0, norm, 1.0), identity)
    w, x, y, z = np.moveaxis(q, -1, 0)
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[..., 0, 1] = 2.0 * (x * y + w * z)
    R[..., 0, 2] = 2.0 * (x * z - w * y)
    R[..., 1, 0] = 2.0 * (x * y - w * z)
    R[..., 1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[..., 1, 2] = 2.0 * (y * z + w * x)
    R[..., 2, 0] = 2.0 * (x * z + w * y)
    R[..., 2, 1] = 2.0 * (y * z - w * x)
    R[..., 2, 2] = 1.0 - 2.0 * (x * x + y * y)
    return R


def quaternion_from_matrix(R) -> np.ndarray:
    """Unit quaternions of rotation matrices.

    Shepperd's method: of the four equivalent formulas the one built on the largest
    of ``(trace, R00, R11, R22)`` is used, so the result is accurate for every rotation.

    Parameters
    ----------
    R : array-like, shape (..., 3, 3)
        Proper rotations (row-vector convention).  Other matrices give the quaternion
        of the formula's normalized result; use :func:`nearest_rotation` first.

    Returns
    -------
    q : ndarray, shape (..., 4)
        ``(w, x, y, z)`` with ``w >= 0``; when ``w == 0`` the first nonzero of
        ``(x, y, z)`` is positive, so that every rotation has one answer.
    """
    R = as_array(R, (3, 3), "R")
    r00, r01, r02 = R[..., 0, 0], R[..., 0, 1], R[..., 0, 2]
    r10, r11, r12 = R[..., 1, 0], R[..., 1, 1], R[..., 1, 2]
    r20, r21, r22 = R[..., 2, 0], R[..., 2, 1], R[..., 2, 2]
    # Each candidate is 4 * q[c] * q for the component c it is built on.
    candidates = np.stack(
        [
            np.stack([1.0 + r00 + r11 + r22, r12 - r21, r20 - r02, r01 - r10], axis=-1),
            np.stack([r12 - r21, 1.0 + r00 - r11 - r22, r01 + r10, r20 + r02], axis=-1),
            np.stack([r20 - r02, r01 + r10, 1.0 - r00 + r11 - r22, r12 + r21], axis=-1),
            np.stack([r01 - r10, r20 + r02, r12 + r21, 1.0 - r00 - r11 + r22], axis=-1),
        ],
        axis=-2,
    )
    best = np.argmax(np.stack([r00 + r11 + r22, r00, r11, r22], axis=-1), axis=-1)
    q = np.take_along_axis(candidates, best[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return _canonical_sign(q)


def _canonical_sign(q: np.ndarray) -> np.ndarray:
    """Negate ``q`` where needed so that its first nonzero component is positive."""
    nonzero = q != 0.0
    first = np.argmax(nonzero, axis=-1)
    lead = np.take_along_axis(q, first[..., None], axis=-1)
    return np.where(lead < 0.0, -q, q)


def quaternion_multiply(a, b) -> np.ndarray:
    """Hamilton products ``a * b`` (as ``Gf.Quatd`` multiplies).

    With row vectors, the rotation of ``a * b`` applies ``b`` first:
    ``matrix_from_quaternion(a * b) == matrix_from_quaternion(b) @ matrix_from_quaternion(a)``.

    Parameters
    ----------
    a, b : array-like, shape (..., 4)
        ``(w, x, y, z)``; broadcast against each other.

    Returns
    -------
    ab : ndarray, shape (..., 4)
    """
    a = as_array(a, (4,), "a")
    b = as_array(b, (4,), "b")
    aw, av = a[..., :1], a[..., 1:]
    bw, bv = b[..., :1], b[..., 1:]
    w = aw * bw - np.sum(av * bv, axis=-1, keepdims=True)
    v = aw * bv + bw * av + np.cross(av, bv)
    return np.concatenate([w, v], axis=-1)
