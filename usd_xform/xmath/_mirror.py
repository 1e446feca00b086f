"""Mirroring world transforms across the YZ, XZ or XY plane, in four conventions.

Notation for a plane through the origin with normal axis ``a`` (X for ``yz``, Y for
``xz``, Z for ``xy``): ``P`` is the 4x4 identity with ``P[a, a] = -1`` (it reflects
the normal axis) and ``F = diag(-P3, 1)`` (for ``yz``: ``P = diag(-1, 1, 1, 1)``,
``F = diag(1, -1, -1, 1)``).  ``M`` is a world matrix (row vectors, basis rows 0-2,
position row 3).  For a plane offset by ``d`` along its normal every convention is
conjugated by the translation ``D`` by ``d`` along the normal:
``mirror_d(M) = mirror_0(M @ inv(D)) @ D`` (move the plane to the origin, mirror, move
back); only the position is affected.

Each convention is an involution (mirroring twice gives ``M`` back).
"""

from __future__ import annotations

import numpy as np

from usd_xform.conventions import MirrorMode, Plane

from ._arrays import as_array


def _plane(plane) -> Plane:
    try:
        return plane if isinstance(plane, Plane) else Plane(str(plane).lower())
    except ValueError:
        raise ValueError(f"unknown mirror plane {plane!r} (expected yz, xz or xy)") from None


def _mode(mode) -> MirrorMode:
    try:
        return mode if isinstance(mode, MirrorMode) else MirrorMode(str(mode).lower())
    except ValueError:
        names = ", ".join(m.value for m in MirrorMode)
        raise ValueError(f"unknown mirror mode {mode!r} (expected one of {names})") from None


def _translation(axis: int, offset: np.ndarray) -> np.ndarray:
    D = np.broadcast_to(np.eye(4), offset.shape + (4, 4)).copy()
    D[..., 3, axis] = offset
    return D


def reflection_matrix(plane="yz", offset=0.0) -> np.ndarray:
    """The reflection across a plane: ``inv(D) @ P @ D`` (module doc).

    ``p @ reflection_matrix(plane, d)`` mirrors the point ``p`` across the plane
    ``x = d`` (``yz``), ``y = d`` (``xz``) or ``z = d`` (``xy``).

    Parameters
    ----------
    plane : Plane or str, default "yz"
    offset : float or array-like, shape (...)
        Distance of the plane from the origin along its normal.

    Returns
    -------
    reflection : ndarray, shape (..., 4, 4)
        Determinant -1.
    """
    axis = _plane(plane).normal_axis
    offset = np.asarray(offset, dtype=np.float64)
    R = np.broadcast_to(np.eye(4), offset.shape + (4, 4)).copy()
    R[..., axis, axis] = -1.0
    R[..., 3, axis] = 2.0 * offset
    return R


def mirror_matrix(M, plane="yz", mode="behavior", offset=0.0) -> np.ndarray:
    """Mirror world transforms across a plane (notation in the module doc).

    Conventions (plane through the origin; the offset conjugates each, module doc):

    ``behavior`` (Maya's default)
        ``F @ P @ M @ P``: each basis row keeps its component along the normal and has
        the other two negated; a proper frame (determinant unchanged); the position
        reflected.  Mirrored limbs then rotate in opposite directions ("behave"
        symmetrically).
    ``orientation``
        The upper 3x3 is unchanged (world orientation kept), the position reflected:
        ``t' = t @ P3``.
    ``symmetric``
        ``P @ M @ P``: the mirrored rotation (each basis row reflected and the row of
        the normal axis negated), a proper frame; the position reflected.
    ``reflection``
        ``M @ P``: the basis rows reflected (``M3 @ P3``), determinant negated (-1 for
        a rotation); the position reflected.

    Parameters
    ----------
    M : array-like, shape (..., 4, 4)
    plane : Plane or str, default "yz"
    mode : MirrorMode or str, default "behavior"
    offset : float or array-like, shape (...), default 0.0
        Distance of the plane from the origin along its normal; broadcasts with ``M``.

    Returns
    -------
    mirrored : ndarray, shape (..., 4, 4)
        The formulas above are exact for affine ``M``; a projective last column is
        carried over unchanged.

    Raises
    ------
    ValueError
        For an unknown plane or mode, or a bad shape.
    """
    M = as_array(M, (4, 4), "M")
    axis = _plane(plane).normal_axis
    mode = _mode(mode)
    offset = np.asarray(offset, dtype=np.float64)
    shifted = np.any(offset != 0.0)
    if shifted:
        M = M @ _translation(axis, -offset)
    out = M.copy()
    if mode is MirrorMode.ORIENTATION:
        out[..., 3, axis] = -out[..., 3, axis]
    else:
        out[..., :, axis] = -out[..., :, axis]  # M @ P
        if mode is MirrorMode.SYMMETRIC:
            out[..., axis, :3] = -out[..., axis, :3]  # P @ (M @ P)
        elif mode is MirrorMode.BEHAVIOR:
            out[..., :3, :3] = -out[..., :3, :3]  # F @ P = diag(-1, -1, -1, 1)
    if shifted:
        out = out @ _translation(axis, offset)
    return out + 0.0  # no negative zeros
