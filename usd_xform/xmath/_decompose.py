"""Compose transforms from components and decompose affine matrices into them.

The components recompose, in row-vector form, as

    M = inv(Tp) @ S @ H @ R @ Tp @ T

(the xformCommonAPI order ``[translate, translate:pivot, rotate, scale,
!invert!translate:pivot]``, with Maya's shear between scale and rotate), where

* ``T`` translates by ``translate`` (row 3) and ``Tp`` by ``pivot``;
* ``R`` is the rotation (euler angles in an order, a quaternion or a 3x3 matrix);
* ``S = diag(sx, sy, sz)``;
* ``H`` is the shear of Maya's ``MTransformationMatrix``, ``shear = (xy, xz, yz)``::

      H = [[1,  0,  0],
           [xy, 1,  0],
           [xz, yz, 1]]

  so the basis rows are ``sx * R0``, ``sy * (xy * R0 + R1)`` and
  ``sz * (xz * R0 + yz * R1 + R2)``: row 1 leans towards row 0 and row 2 towards
  rows 0 and 1.

Decomposition (pivot zero) inverts this exactly: the upper 3x3 is factored as
``(S @ H) @ R`` by a Gram-Schmidt of its rows 0, 1, 2 in that order (a QR
factorization of its transpose), so ``R`` is the rotation whose row 0 is along basis
row 0 and whose row 1 is in the plane of basis rows 0 and 1 (Imath's ``extractSHRT``
orders its Gram-Schmidt the same way).  Reflection rule: ``R`` is always a proper
rotation; a negative determinant is carried by a negative ``sx`` (``sy``, ``sz`` are
>= 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._arrays import as_array
from ._euler import euler_from_matrix, matrix_from_euler
from ._metrics import matrix_metrics
from ._quaternion import matrix_from_quaternion, quaternion_from_matrix


@dataclass(frozen=True)
class Decomposition:
    """Components of a batch of affine matrices, batch shape ``(...)``.

    Attributes
    ----------
    translate : ndarray, shape (..., 3)
        Row 3 of the matrix.
    rotation : ndarray, shape (..., 3, 3)
        Proper rotation (row-vector form).
    quaternion : ndarray, shape (..., 4)
        The rotation as ``(w, x, y, z)``, ``w >= 0``.
    euler : ndarray, shape (..., 3)
        The rotation as euler angles in degrees, packed ``(x, y, z)``, in the order
        asked for (see :func:`euler_from_matrix` for ranges and gimbal lock).
    scale : ndarray, shape (..., 3)
        ``(sx, sy, sz)``; ``sx < 0`` for a reflection.
    shear : ndarray, shape (..., 3)
        ``(xy, xz, yz)``, Maya's shear (see the module doc).
    singular : ndarray of bool, shape (...)
        The upper 3x3 is singular (:func:`matrix_metrics`).  The components are still
        filled: the zero scales are exact, the shear terms divided by a zero scale
        are 0 and the rotation is one of many; ``compose`` then gives back a matrix
        with the same rank but not in general the input.
    projective : ndarray of bool, shape (...)
        The last column is not ``(0, 0, 0, 1)`` (within
        :data:`PROJECTIVE_TOLERANCE`, see :class:`Metrics`).  Only the affine part
        (upper 3x3 and row 3) was decomposed; the projective column is lost.
    non_finite : ndarray of bool, shape (...)
        The matrix has nan or inf entries; all components are nan there.
    """

    translate: np.ndarray
    rotation: np.ndarray
    quaternion: np.ndarray
    euler: np.ndarray
    scale: np.ndarray
    shear: np.ndarray
    singular: np.ndarray
    projective: np.ndarray
    non_finite: np.ndarray


def shear_matrix(shear) -> np.ndarray:
    """Maya's shear matrices ``H`` (see the module doc) from ``(xy, xz, yz)``.

    Parameters
    ----------
    shear : array-like, shape (..., 3)

    Returns
    -------
    H : ndarray, shape (..., 3, 3)
        Lower unitriangular.
    """
    shear = as_array(shear, (3,), "shear")
    H = np.broadcast_to(np.eye(3), shear.shape[:-1] + (3, 3)).copy()
    H[..., 1, 0] = shear[..., 0]
    H[..., 2, 0] = shear[..., 1]
    H[..., 2, 1] = shear[..., 2]
    return H


def compose_matrix(
    translate=None,
    rotate=None,
    order="XYZ",
    quaternion=None,
    rotation=None,
    scale=None,
    shear=None,
    pivot=None,
    normalize_quaternion: bool = True,
) -> np.ndarray:
    """Affine transforms from components: ``inv(Tp) @ S @ H @ R @ Tp @ T`` (module doc).

    All components are optional (identity when omitted) and their batch shapes
    broadcast together.

    Parameters
    ----------
    translate : array-like, shape (..., 3), optional
    rotate : array-like, shape (..., 3), optional
        Euler angles in degrees, packed ``(x, y, z)``, in ``order``.
    order : RotationOrder or str, default "XYZ"
        Order of ``rotate`` (USD semantics: ``"XYZ"`` is ``Rx @ Ry @ Rz``).
    quaternion : array-like, shape (..., 4), optional
        ``(w, x, y, z)``.
    rotation : array-like, shape (..., 3, 3), optional
        A rotation matrix (used as given).
    scale : array-like, shape (..., 3), optional
    shear : array-like, shape (..., 3), optional
        ``(xy, xz, yz)``.
    pivot : array-like, shape (..., 3), optional
        The point that rotation, shear and scale are about.
    normalize_quaternion : bool, default True
        Normalize ``quaternion`` first; False uses it as it is, exactly as
        ``UsdSkel.MakeTransform`` does (see :func:`matrix_from_quaternion`).

    Returns
    -------
    M : ndarray, shape (..., 4, 4)

    Raises
    ------
    ValueError
        If more than one of ``rotate``, ``quaternion``, ``rotation`` is given, or for
        a bad shape.
    """
    given = [
        name
        for name, value in (("rotate", rotate), ("quaternion", quaternion), ("rotation", rotation))
        if value is not None
    ]
    if len(given) > 1:
        raise ValueError(f"give one rotation, not {' and '.join(given)}")
    upper = np.eye(3)
    if scale is not None:
        upper = as_array(scale, (3,), "scale")[..., :, None] * upper
    if shear is not None:
        upper = upper @ shear_matrix(shear)
    if rotate is not None:
        upper = upper @ matrix_from_euler(rotate, order)
    elif quaternion is not None:
        upper = upper @ matrix_from_quaternion(quaternion, normalize=normalize_quaternion)
    elif rotation is not None:
        upper = upper @ as_array(rotation, (3, 3), "rotation")
    translation = np.zeros(3) if translate is None else as_array(translate, (3,), "translate")
    if pivot is not None:
        pivot = as_array(pivot, (3,), "pivot")
        # inv(Tp) @ A @ Tp moves the origin of A to the pivot: row 3 is p - p @ A.
        translation = translation + pivot - np.einsum("...i,...ij->...j", pivot, upper)
    batch = np.broadcast_shapes(upper.shape[:-2], translation.shape[:-1])
    M = np.zeros(batch + (4, 4))
    M[..., :3, :3] = upper
    M[..., 3, :3] = translation
    M[..., 3, 3] = 1.0
    return M


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def _unit_or_axis(v: np.ndarray, q0: np.ndarray | None) -> np.ndarray:
    """``v`` normalized; where ``v`` is exactly zero, the world axis least aligned with
    ``q0`` (X where there is no ``q0``) made orthogonal to ``q0`` instead."""
    length = np.sqrt(_dot(v, v))
    zero = length == 0.0
    if np.any(zero):
        if q0 is None:
            axis = np.broadcast_to(np.array([1.0, 0.0, 0.0]), v.shape)
        else:
            axis = np.eye(3)[np.argmin(np.abs(q0), axis=-1)]
            axis = axis - _dot(axis, q0)[..., None] * q0
        v = np.where(zero[..., None], axis, v)
        length = np.sqrt(_dot(v, v))
    return v / length[..., None]


def _lower_times_rotation(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``A = L @ R`` (..., 3, 3): ``L`` lower triangular with ``L11, L22 >= 0`` and
    ``L00 >= 0`` unless ``det(A) < 0``, ``R`` a proper rotation.

    Gram-Schmidt of the rows 0, 1, 2 with one re-orthogonalization pass ("twice is
    enough": orthonormal to round-off however the rows are scaled); row 2 of ``R`` is
    ``R0 x R1``, so a reflection shows as ``L22 < 0`` and is then moved to ``L00`` by
    negating ``R0`` (which negates ``R2`` too)."""
    r0, r1, r2 = A[..., 0, :], A[..., 1, :], A[..., 2, :]
    q0 = _unit_or_axis(r0, None)
    v1 = r1 - _dot(r1, q0)[..., None] * q0
    v1 = v1 - _dot(v1, q0)[..., None] * q0
    q1 = _unit_or_axis(v1, q0)
    q2 = np.cross(q0, q1)
    reflected = _dot(r2, q2) < 0.0
    q0 = np.where(reflected[..., None], -q0, q0)
    q2 = np.where(reflected[..., None], -q2, q2)
    L = np.zeros(A.shape)
    L[..., 0, 0] = _dot(r0, q0)
    L[..., 1, 0] = _dot(r1, q0)
    L[..., 1, 1] = _dot(r1, q1)
    L[..., 2, 0] = _dot(r2, q0)
    L[..., 2, 1] = _dot(r2, q1)
    L[..., 2, 2] = _dot(r2, q2)
    return L, np.stack([q0, q1, q2], axis=-2)


def decompose_matrix(M, order="XYZ") -> Decomposition:
    """Translate, rotation, scale and shear of affine transforms (module doc).

    ``compose_matrix(translate, rotation=rotation, scale=scale, shear=shear)``
    (or with ``rotate=euler, order=order`` or ``quaternion=``) gives back ``M`` to
    round-off (tested to 1e-12 relative) for every non-singular affine ``M``.

    Parameters
    ----------
    M : array-like, shape (..., 4, 4)
        Row-vector transforms.
    order : RotationOrder or str, default "XYZ"
        Order of the ``euler`` field.

    Returns
    -------
    Decomposition
        Singular, projective and non-finite inputs are flagged, never raised; see
        :class:`Decomposition` for what their components hold.
    """
    M = as_array(M, (4, 4), "M")
    metrics = matrix_metrics(M)
    finite = ~metrics.non_finite
    A = np.where(finite[..., None, None], M[..., :3, :3], np.eye(3))
    L, R = _lower_times_rotation(A)
    scale = np.diagonal(L, axis1=-2, axis2=-1).copy()
    with np.errstate(divide="ignore", invalid="ignore"):
        shear = np.stack(
            [L[..., 1, 0] / scale[..., 1], L[..., 2, 0] / scale[..., 2], L[..., 2, 1] / scale[..., 2]],
            axis=-1,
        )
    shear = np.where(np.isfinite(shear), shear, 0.0)

    def masked(x: np.ndarray) -> np.ndarray:
        if finite.all():
            return x
        return np.where(finite.reshape(finite.shape + (1,) * (x.ndim - finite.ndim)), x, np.nan)

    return Decomposition(
        translate=masked(M[..., 3, :3].copy()),
        rotation=masked(R),
        quaternion=masked(quaternion_from_matrix(R)),
        euler=masked(euler_from_matrix(R, order)),
        scale=masked(scale),
        shear=masked(shear),
        singular=metrics.singular,
        projective=metrics.projective,
        non_finite=metrics.non_finite,
    )
