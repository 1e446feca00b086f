"""Aim transforms at points, like Maya's aimConstraint, batched."""

from __future__ import annotations

import numpy as np

from ._arrays import as_array, parse_signed_axis

#: World-up modes of :func:`aim_matrix`.
WORLD_UP_MODES = ("scene", "vector", "object", "object-rotation", "none")
#: Sine of the angle between up and aim (and relative length of the aim vector)
#: below which up counts as parallel to aim (the aim as zero): the fallback is used.
AIM_PARALLEL_TOLERANCE = 1e-9

_CYCLIC = {(0, 1), (1, 2), (2, 0)}


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normalized vectors (zero vectors stay zero) and their lengths."""
    length = np.linalg.norm(v, axis=-1)
    return v / np.where(length > 0.0, length, 1.0)[..., None], length


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def _least_aligned_axis(a: np.ndarray) -> np.ndarray:
    """The world axis (X, Y, Z; the first on ties) least aligned with each ``a``."""
    return np.eye(3)[np.argmin(np.abs(a), axis=-1)]


def aim_matrix(
    M,
    target,
    aim_axis: str = "+X",
    up_axis: str = "+Y",
    world_up: str = "scene",
    *,
    scene_up: str = "Y",
    up_vector=None,
    up_object=None,
    keep_scale: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Rotate world transforms so that one axis points at a target and another up.

    The new basis rows: row ``aim_axis`` is ``a = normalize(target - position)``
    (negated for a ``-`` axis); row ``up_axis`` is the world-up vector ``w`` made
    orthogonal to ``a`` by Gram-Schmidt, ``normalize(w - (w . a) a)`` (negated for
    ``-``); the third row completes a right-handed frame (a proper rotation).
    Position (row 3) and the last column are kept.

    World-up modes (``world_up``), as Maya's aimConstraint:

    ``scene``
        ``w`` is the stage up axis, ``scene_up`` ``"Y"`` (0, 1, 0) or ``"Z"`` (0, 0, 1).
    ``vector``
        ``w = up_vector`` (world space, shape (..., 3)).
    ``object``
        ``w`` points from the position towards ``up_object`` (a point (..., 3) or
        the position row of matrices (..., 4, 4)).
    ``object-rotation``
        ``w = up_vector @ up_object[:3, :3]``: a vector of the object's space
        (default (0, 1, 0), i.e. the object's Y row) in world space.
    ``none``
        No world up: the current frame is turned by the smallest rotation that takes
        its aim row direction onto ``a``, and its turned up row is ``w``.

    Fallbacks (deterministic, reported in ``fallback``):

    * ``w`` parallel to ``a`` (or zero): ``w`` becomes the world axis least aligned
      with ``a`` (the first of X, Y, Z on ties);
    * in ``none`` mode, an aim exactly opposite the current one: the rotation is the
      half turn about the current up row (so ``w`` is that row);
    * target at the position: ``a`` keeps the current aim row's direction (the
      world axis named by ``aim_axis`` if that row is zero).

    Parameters
    ----------
    M : array-like, shape (..., 4, 4)
        Current world transforms (row vectors).
    target : array-like, shape (..., 3)
        World points to aim at.
    aim_axis, up_axis : str
        ``"+X" "-X" "+Y" "-Y" "+Z" "-Z"``, on different axes.
    world_up : str, default "scene"
        One of :data:`WORLD_UP_MODES`.
    scene_up : str, default "Y"
    up_vector : array-like, shape (..., 3), optional
        Required for ``vector``; for ``object-rotation`` defaults to (0, 1, 0).
    up_object : array-like, shape (..., 3) or (..., 4, 4), optional
        Required for ``object`` (point or matrix) and ``object-rotation`` (matrix).
    keep_scale : bool, default True
        Keep each basis row's length (scale; shear and reflection are dropped), else
        unit rows.

    Returns
    -------
    aimed : ndarray, shape (..., 4, 4)
    fallback : ndarray of bool, shape (...)
        Where a fallback was used.

    Raises
    ------
    ValueError
        For bad axes, an unknown mode, a missing or badly shaped up input.
    """
    M = as_array(M, (4, 4), "M")
    target = as_array(target, (3,), "target")
    ia, sa = parse_signed_axis(aim_axis, "aim_axis")
    iu, su = parse_signed_axis(up_axis, "up_axis")
    if ia == iu:
        raise ValueError(f"aim_axis {aim_axis!r} and up_axis {up_axis!r} must be different axes")
    if world_up not in WORLD_UP_MODES:
        raise ValueError(f"unknown world_up mode {world_up!r} (expected one of {', '.join(WORLD_UP_MODES)})")
    batch = np.broadcast_shapes(M.shape[:-2], target.shape[:-1])
    M = np.broadcast_to(M, batch + (4, 4))
    position = M[..., 3, :3]
    lengths = np.linalg.norm(M[..., :3, :3], axis=-1)
    current_aim, _ = _unit(sa * M[..., ia, :3])
    current_up, _ = _unit(su * M[..., iu, :3])

    a, distance = _unit(target - position)
    scale_of_points = np.maximum(
        1.0, np.maximum(np.linalg.norm(position, axis=-1), np.linalg.norm(target, axis=-1))
    )
    no_aim = distance <= AIM_PARALLEL_TOLERANCE * scale_of_points
    aim_fallback = np.where(np.any(current_aim != 0.0, axis=-1)[..., None], current_aim, sa * np.eye(3)[ia])
    a = np.where(no_aim[..., None], aim_fallback, a)
    fallback = no_aim.copy()

    w = _world_up(world_up, batch, position, scene_up, up_vector, up_object)
    if world_up == "none":
        w, opposite = _turned_up(current_aim, current_up, a)
        fallback |= opposite & ~no_aim

    u, u_length = _unit(w - _dot(w, a)[..., None] * a)
    parallel = u_length <= AIM_PARALLEL_TOLERANCE * np.linalg.norm(w, axis=-1)
    if np.any(parallel):
        e = _least_aligned_axis(a)
        u = np.where(parallel[..., None], _unit(e - _dot(e, a)[..., None] * a)[0], u)
    fallback |= parallel

    rows = np.empty(batch + (3, 3))
    k = 3 - ia - iu
    rows[..., ia, :] = sa * a
    rows[..., iu, :] = su * u
    first, second = (
        (rows[..., ia, :], rows[..., iu, :]) if (ia, iu) in _CYCLIC else (rows[..., iu, :], rows[..., ia, :])
    )
    rows[..., k, :] = np.cross(first, second)
    out = M.copy()
    out[..., :3, :3] = rows * lengths[..., None] if keep_scale else rows
    return out, fallback


def _world_up(mode: str, batch, position, scene_up: str, up_vector, up_object) -> np.ndarray:
    """The world-up vector ``w`` (..., 3) of the modes that have one."""
    if mode == "scene":
        axis = str(scene_up).upper()
        if axis not in ("Y", "Z"):
            raise ValueError(f"scene_up must be 'Y' or 'Z', got {scene_up!r}")
        return np.broadcast_to(np.eye(3)["XYZ".index(axis)], batch + (3,))
    if mode == "vector":
        if up_vector is None:
            raise ValueError("world_up 'vector' needs up_vector")
        return np.broadcast_to(as_array(up_vector, (3,), "up_vector"), batch + (3,))
    if mode == "object":
        if up_object is None:
            raise ValueError("world_up 'object' needs up_object (a point or a matrix)")
        obj = np.asarray(up_object, dtype=np.float64)
        point = (
            as_array(obj, (4, 4), "up_object")[..., 3, :3]
            if obj.shape[-2:] == (4, 4)
            else as_array(obj, (3,), "up_object")
        )
        return np.broadcast_to(point - position, batch + (3,))
    if mode == "object-rotation":
        if up_object is None:
            raise ValueError("world_up 'object-rotation' needs up_object (a matrix)")
        obj = as_array(up_object, (4, 4), "up_object")
        vector = np.array([0.0, 1.0, 0.0]) if up_vector is None else as_array(up_vector, (3,), "up_vector")
        return np.broadcast_to(np.einsum("...i,...ij->...j", vector, obj[..., :3, :3]), batch + (3,))
    return np.zeros(batch + (3,))


def _turned_up(c: np.ndarray, up: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``up`` turned by the smallest rotation taking unit ``c`` onto unit ``a``
    (Rodrigues: ``u + v x u + v x (v x u) / (1 + c . a)`` with ``v = c x a``); where
    ``a == -c`` the half turn about ``up`` itself, which leaves ``up`` as it is."""
    v = np.cross(c, a)
    cos = _dot(c, a)
    opposite = 1.0 + cos <= AIM_PARALLEL_TOLERANCE
    vu = np.cross(v, up)
    turned = up + vu + np.cross(v, vu) / np.where(opposite, 1.0, 1.0 + cos)[..., None]
    return np.where(opposite[..., None], up, turned), opposite
