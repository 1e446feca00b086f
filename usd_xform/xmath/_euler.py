"""Euler angles <-> rotation matrices for the six USD ``rotateABC`` orders.

Conventions (USD's, see :mod:`usd_xform.conventions`):

* Row vectors: a point rotates as ``p' = p @ R``.  The elementary rotation about X by
  ``a`` is ``[[1, 0, 0], [0, cos a, sin a], [0, -sin a, cos a]]`` (right-handed,
  the transpose of the column-vector textbook matrix); likewise for Y and Z.
* Order ``"ABC"`` means ``R = R_A(a) @ R_B(b) @ R_C(c)``: axis A is applied to points
  first, exactly as USD's ``xformOp:rotateABC``.
* Angle triples are always packed ``(x, y, z)``, whatever the order.

Decomposition (``euler_from_matrix``), for order ``"ABC"``:

* the first and last angles (about A and C) are in [-180, 180] degrees and the middle
  one (about B) in [-90, 90];
* at gimbal lock (the middle angle at +-90 degrees, detected as
  ``hypot(R[A, A], R[A, B]) <= GIMBAL_TOLERANCE``) only the sum or difference of the
  other two is defined: the answer sets the angle about C (the third letter of the
  order) to 0, or, when ``reference`` is given, to the reference's angle about C.
"""

from __future__ import annotations

import numpy as np

from ._arrays import as_array, parse_order

#: ``hypot(R[A, A], R[A, B])`` (the cosine of the middle angle) at or below which a
#: matrix counts as gimbal-locked.  Small enough that setting the third angle to 0
#: there changes the recomposed matrix by at most ~3e-13.
GIMBAL_TOLERANCE = 1e-13

_CYCLIC = {(0, 1, 2), (1, 2, 0), (2, 0, 1)}


def axis_rotation(axis: int, angle) -> np.ndarray:
    """Elementary rotation matrices about one coordinate axis (row-vector form).

    Parameters
    ----------
    axis : int
        0, 1 or 2 for X, Y or Z.
    angle : array-like, shape (...)
        Angles in radians.

    Returns
    -------
    R : ndarray, shape (..., 3, 3)
        ``p @ R`` rotates ``p`` right-handedly about the axis.
    """
    angle = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    j, k = (axis + 1) % 3, (axis + 2) % 3
    R = np.zeros(angle.shape + (3, 3))
    R[..., axis, axis] = 1.0
    R[..., j, j] = c
    R[..., k, k] = c
    R[..., j, k] = s
    R[..., k, j] = -s
    return R


def matrix_from_euler(angles, order="XYZ", degrees: bool = True) -> np.ndarray:
    """Rotation matrices from euler angles, with USD's ``rotateABC`` semantics.

    Parameters
    ----------
    angles : array-like, shape (..., 3)
        Angles packed ``(x, y, z)`` whatever the order.
    order : RotationOrder or str, default "XYZ"
        ``"ABC"`` gives ``R_A @ R_B @ R_C`` (A applied to points first).
    degrees : bool, default True
        Whether ``angles`` are degrees (else radians).

    Returns
    -------
    R : ndarray, shape (..., 3, 3)
        Proper rotations, row-vector convention.

    Raises
    ------
    ValueError
        For a bad shape or an unknown order.
    """
    i, j, k = parse_order(order)
    angles = as_array(angles, (3,), "angles")
    if degrees:
        angles = np.radians(angles)
    return (
        axis_rotation(i, angles[..., i]) @ axis_rotation(j, angles[..., j]) @ axis_rotation(k, angles[..., k])
    )


def _wrap_near(angle: np.ndarray, reference: np.ndarray, period: float) -> np.ndarray:
    """``angle`` plus the multiple of ``period`` that brings it closest to ``reference``."""
    return angle + period * np.round((reference - angle) / period)


def _closest_equivalent(angles: np.ndarray, axes, reference: np.ndarray, period: float) -> np.ndarray:
    """Of the two euler solutions of ``angles`` and their full-turn wraps, the one
    closest (least squares) to ``reference``.  All arrays shape (..., 3), packed xyz."""
    i, j, k = axes
    half = period / 2.0
    other = angles.copy()
    other[..., i] += half
    other[..., j] = half - angles[..., j]
    other[..., k] += half
    first = _wrap_near(angles, reference, period)
    second = _wrap_near(other, reference, period)
    keep_first = np.sum((first - reference) ** 2, axis=-1) <= np.sum((second - reference) ** 2, axis=-1)
    return np.where(keep_first[..., None], first, second)


def euler_from_matrix(R, order="XYZ", degrees: bool = True, reference=None) -> np.ndarray:
    """Euler angles of rotation matrices, with USD's ``rotateABC`` semantics.

    Parameters
    ----------
    R : array-like, shape (..., 3, 3)
        Proper rotations (row-vector convention).  For a matrix that is not
        orthonormal, take :func:`nearest_rotation` first; the answer is otherwise
        that of its rows as they are.
    order : RotationOrder or str, default "XYZ"
        ``"ABC"``: the angles such that ``R == R_A @ R_B @ R_C``.
    degrees : bool, default True
        Degrees (else radians), for the result and for ``reference``.
    reference : array-like, shape (..., 3), optional
        When given, the result is the equivalent triple closest (least squares) to it:
        of the two euler solutions ``(a, b, c)`` and ``(a + 180, 180 - b, c + 180)``
        (angles about A, B, C), each angle shifted by whole turns towards the
        reference.  At gimbal lock the angle about C is taken from the reference.
        Feed each time sample's result as the next one's reference for a
        continuous curve (see :func:`unroll_euler`).

    Returns
    -------
    angles : ndarray, shape (..., 3)
        Packed ``(x, y, z)``.  Without ``reference``: the angles about A and C in
        [-180, 180], about B in [-90, 90]; at gimbal lock (see the module doc) the
        angle about C is 0.

    Raises
    ------
    ValueError
        For a bad shape or an unknown order.
    """
    i, j, k = parse_order(order)
    R = as_array(R, (3, 3), "R")
    s = 1.0 if (i, j, k) in _CYCLIC else -1.0
    locked_gamma = 0.0
    if reference is not None:
        reference = as_array(reference, (3,), "reference")
        batch = np.broadcast_shapes(R.shape[:-2], reference.shape[:-1])
        R = np.broadcast_to(R, batch + (3, 3))
        reference = np.broadcast_to(reference, batch + (3,))
        locked_gamma = np.radians(reference[..., k]) if degrees else reference[..., k]

    gamma = np.arctan2(s * R[..., i, j], R[..., i, i])
    locked = np.hypot(R[..., i, i], R[..., i, j]) <= GIMBAL_TOLERANCE
    gamma = np.where(locked, locked_gamma, gamma)
    # R @ R_C(gamma)^T == R_A(alpha) @ R_B(beta): read alpha and beta from it.
    N = R @ np.swapaxes(axis_rotation(k, gamma), -1, -2)
    alpha = np.arctan2(-s * N[..., k, j], N[..., j, j])
    beta = np.arctan2(-s * N[..., i, k], N[..., i, i])

    angles = np.empty(R.shape[:-1])
    angles[..., i], angles[..., j], angles[..., k] = alpha, beta, gamma
    if degrees:
        angles = np.degrees(angles)
    if reference is not None:
        angles = _closest_equivalent(angles, (i, j, k), reference, 360.0 if degrees else 2.0 * np.pi)
    return angles


def unroll_euler(angles, order="XYZ", degrees: bool = True) -> np.ndarray:
    """Make a run of euler samples continuous, like Maya's euler filter.

    Each sample after the first is replaced by the equivalent triple (same rotation
    matrix) closest to the previous output sample: the two euler solutions, each angle
    shifted by whole turns, and at gimbal lock the continuum of solutions (the angle
    about C kept from the previous sample).  The result has no 360-degree jumps and no
    180-degree flips between solutions; the rotations are unchanged.

    Parameters
    ----------
    angles : array-like, shape (T, ..., 3)
        Samples along the first axis, packed ``(x, y, z)``.
    order : RotationOrder or str, default "XYZ"
    degrees : bool, default True

    Returns
    -------
    unrolled : ndarray, shape (T, ..., 3)
        The first sample is returned unchanged.
    """
    axes = parse_order(order)
    angles = as_array(angles, (3,), "angles")
    if angles.ndim < 2:
        raise ValueError(f"angles must have shape (T, ..., 3), got {angles.shape}")
    period = 360.0 if degrees else 2.0 * np.pi
    middle = np.radians(angles[..., axes[1]]) if degrees else angles[..., axes[1]]
    locked = np.abs(np.cos(middle)) <= GIMBAL_TOLERANCE
    out = angles.copy()
    for t in range(1, len(angles)):
        direct = _closest_equivalent(angles[t], axes, out[t - 1], period)
        if np.any(locked[t]):
            via_matrix = euler_from_matrix(
                matrix_from_euler(angles[t], order, degrees), order, degrees, reference=out[t - 1]
            )
            direct = np.where(locked[t][..., None], via_matrix, direct)
        out[t] = direct
    return out
