"""Linear units and up axis: judging and making the corrective of a composition arc.

A layer stack in ``target_mpu`` metres per unit with up axis ``t`` composed into one in
``introducing_mpu`` with up axis ``u`` lands at its real size, up axis up, when the arc's
prim's local matrix ``M`` is ``A @ s U @ Q`` (row vectors, ``p' = p @ M``):

* ``A``: what the referenced asset authors on its own root (its local in its own stage);
* ``s = target_mpu / introducing_mpu`` (a uniform scale) and ``U`` a rotation taking the
  unit vector of ``t`` onto the one of ``u`` (``e_t @ U = e_u``);
* ``Q``: the placement, any rotation about ``u`` and any translation.

Only the 3x3 parts matter: ``X = inv(A3) @ M3`` must have every singular value
``s`` (relative :data:`UNITS_TOLERANCE`) and a positive determinant (the units), and map
``e_t`` onto the direction ``e_u`` (within :data:`UNITS_TOLERANCE`, the up axis).
Batched over any leading shape ``(...)``; pure numpy.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._euler import axis_rotation

#: Relative tolerance of the scale factor and of the up direction of a corrected arc.
UNITS_TOLERANCE = 1e-6

#: The up axes USD allows (``UsdGeom.Tokens.y``, ``z``), by index.
UP_AXES = ("Y", "Z")


def up_vector(axis: str) -> np.ndarray:
    """The unit vector (3,) of ``"X"``, ``"Y"`` or ``"Z"``."""
    v = np.zeros(3)
    v["XYZ".index(axis)] = 1.0
    return v


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation ``R`` (..., 3, 3) with ``a @ R`` along ``b`` (unit vectors
    (..., 3)); half a turn about an axis perpendicular to ``a`` when they are opposite.
    ``Y`` to ``Z`` is a quarter turn about +X (``rotateX`` 90), ``Z`` to ``Y`` about -X."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    a, b = np.broadcast_arrays(a, b)
    axis = np.cross(a, b)
    sin = np.linalg.norm(axis, axis=-1)
    cos = np.einsum("...i,...i->...", a, b)
    opposite = (sin < 1e-12) & (cos < 0)
    if opposite.any():  # any axis perpendicular to a: the coordinate axis least along it
        least = np.argmin(np.abs(a), axis=-1)
        other = np.eye(3)[least]
        perpendicular = np.cross(a, other)
        axis = np.where(opposite[..., None], perpendicular, axis)
        sin = np.where(opposite, np.linalg.norm(axis, axis=-1), sin)
    k = np.where(sin[..., None] > 0, axis / np.where(sin > 0, sin, 1.0)[..., None], 0.0)
    angle = np.arctan2(np.where(opposite, 0.0, sin), cos)
    # Rodrigues for row vectors: R = cos I + sin [k]x^T + (1 - cos) k k^T
    K = np.zeros(k.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = k[..., 2], -k[..., 1], k[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = -k[..., 2], k[..., 1], -k[..., 0]
    c, s = np.cos(angle)[..., None, None], np.sin(angle)[..., None, None]
    return c * np.eye(3) + s * K + (1 - c) * k[..., :, None] * k[..., None, :]


def up_axis_rotation(from_axis: str, to_axis: str) -> np.ndarray:
    """The corrective rotation (3, 3) of an asset with up axis ``from_axis`` in a stage
    with ``to_axis``: ``rotateX`` +90 for Y into Z, -90 for Z into Y, identity when equal."""
    if from_axis == to_axis:
        return np.eye(3)
    if {from_axis, to_axis} == {"Y", "Z"}:
        return axis_rotation(0, np.radians(90.0 if from_axis == "Y" else -90.0))
    return rotation_between(up_vector(from_axis), up_vector(to_axis))


class Judgement(NamedTuple):
    """What :func:`judge_arcs` found, per arc (...,).

    ``scale`` the uniform scale the arc applies (cube root of ``det X``; NaN when
    singular), ``uniform`` whether every singular value of ``X`` is within the tolerance
    of ``factor``, ``up`` (..., 3) the direction the target's up axis points to (NaN
    when singular), ``upright`` whether it is the introducing up axis.
    """

    scale: np.ndarray
    uniform: np.ndarray
    up: np.ndarray
    upright: np.ndarray


def _without_asset(local3: np.ndarray, asset3: np.ndarray) -> np.ndarray:
    """``inv(asset3) @ local3`` (NaN where the asset's root is singular)."""
    det = np.linalg.det(asset3)
    safe = np.where((np.abs(det) > 1e-300)[..., None, None], asset3, np.eye(3))
    X = np.linalg.solve(safe, local3)
    return np.where((np.abs(det) > 1e-300)[..., None, None], X, np.nan)


def judge_arcs(local3, asset3, factor, up_from, up_to, tolerance: float = UNITS_TOLERANCE) -> Judgement:
    """Judge arcs (see the module docstring): ``local3`` the arc prims' composed locals
    (..., 3, 3), ``asset3`` the targets' own root locals (..., 3, 3), ``factor`` (...,)
    ``target_mpu / introducing_mpu``, ``up_from`` / ``up_to`` (..., 3) the target's and
    the introducing up vectors."""
    X = _without_asset(np.asarray(local3, dtype=np.float64), np.asarray(asset3, dtype=np.float64))
    factor = np.asarray(factor, dtype=np.float64)
    finite = np.isfinite(X).all(axis=(-2, -1))
    Xs = np.where(finite[..., None, None], X, 0.0)
    det = np.linalg.det(Xs)
    sv = np.linalg.svd(Xs, compute_uv=False)
    uniform = finite & (det > 0) & (np.abs(sv / factor[..., None] - 1.0) <= tolerance).all(axis=-1)
    scale = np.where(finite & (det != 0), np.cbrt(det), np.nan)
    v = np.einsum("...i,...ij->...j", np.asarray(up_from, dtype=np.float64), Xs)
    length = np.linalg.norm(v, axis=-1)
    up = np.where((finite & (length > 0))[..., None], v / np.where(length > 0, length, 1.0)[..., None], np.nan)
    upright = np.linalg.norm(up - np.asarray(up_to, dtype=np.float64), axis=-1) <= tolerance
    return Judgement(scale, uniform, up, upright)


def arc_corrective(local3, asset3, factor, up_from, up_to, units=True, up=True) -> np.ndarray:
    """The corrective ``C`` (..., 3, 3) to put innermost on the arc prims (``C @ local3``)
    so that :func:`judge_arcs` finds them corrected, placement kept: with
    ``W = inv(A3) @ local3``, ``C = A3 @ (factor / cbrt(det W)) V @ inv(A3)``, ``V`` the
    smallest rotation taking ``up_from`` to where ``W`` must receive it (``up_to @ inv(W)``).
    Where ``units`` (bool, (...,)) is False the scale is kept (no scale in ``C``), where
    ``up`` is False the orientation (``V`` = identity): an arc between stacks of the same
    units keeps its placement's scale, one between stacks of the same up axis its tilt.
    A non-uniform ``W`` (sheared or unevenly scaled placement) cannot be corrected by
    any ``C``: the result is then judged uncorrected.  NaN where ``A3`` or ``W`` is singular."""
    local3 = np.asarray(local3, dtype=np.float64)
    asset3 = np.asarray(asset3, dtype=np.float64)
    W = _without_asset(local3, asset3)
    finite = np.isfinite(W).all(axis=(-2, -1))
    Ws = np.where(finite[..., None, None], W, np.eye(3))
    det = np.linalg.det(Ws)
    ok = finite & (det > 0)
    Ws = np.where(ok[..., None, None], Ws, np.eye(3))
    target = np.einsum("...i,...ij->...j", np.asarray(up_to, dtype=np.float64), np.linalg.inv(Ws))
    target = target / np.linalg.norm(target, axis=-1)[..., None]
    V = rotation_between(np.broadcast_to(np.asarray(up_from, dtype=np.float64), target.shape), target)
    V = np.where(np.asarray(up, dtype=bool)[..., None, None], V, np.eye(3))
    scale = np.where(np.asarray(units, dtype=bool), np.asarray(factor, dtype=np.float64) / np.cbrt(np.where(ok, det, 1.0)), 1.0)
    K = scale[..., None, None] * V
    A = np.where(ok[..., None, None], asset3, np.eye(3))
    C = A @ K @ np.linalg.inv(A)
    return np.where(ok[..., None, None], C, np.nan)


__all__ = ["Judgement", "UNITS_TOLERANCE", "UP_AXES", "arc_corrective", "judge_arcs", "rotation_between",
           "up_axis_rotation", "up_vector"]
