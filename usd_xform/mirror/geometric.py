"""Geometric fallback pairing: joints that names could not pair, paired by mirrored
position within the hierarchy.

Levels (depths) are paired top-down, so a chain pairs joint by joint from its root
(HumanIK's ``Fight_LeftFoot`` with ``Fight_s_genrig_RightFoot``, then their toes).
A left joint ``i`` and a right joint ``j`` of a level pair when:

- their parents are mirror images: both roots, the same center joint, or the two
  joints of a pair (name or geometric);
- they sit at the same place below those parents: their *places* (the path below
  the parent with side tokens removed, :func:`usd_xform.mirror.naming.placement_key`)
  have the same groups above the leaf, so a ``visuals/`` Scope's prim never pairs
  with a ``collisions/`` Scope's;
- their sides: below a pair the side of the parent (``left_foot``'s children are
  left, wherever they are); below a center joint or at the root the side of the
  plane each is on (more than ``tolerance`` from it);
- ``i``'s reflected position is within ``tolerance`` of ``j``'s;
- a joint with a *twin* (a joint of the other side at the same place with the same
  leaf, side tokens removed: ``visuals`` under both bodies, ``back_leg_geom`` and
  ``rightback_leg_geom``) pairs only with its twin, so that sibling subtrees at the
  same place in space (a rig's coincident ``collisions`` and ``visuals`` copies of a
  body) are never cross-paired.

Within a level the closest candidates pair first (ties: lower indices).  Joints within
``tolerance`` of the plane, not below a pair and without a side token in their names,
are *center* joints (their own mirror image).

Candidates are found with a grid join (cells of ``tolerance``), not by comparing every
left joint with every right one, so a level of 100k joints costs about as much as
sorting it.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from usd_xform.conventions import Plane
from usd_xform.mirror.plane import reflect_points


@dataclass(frozen=True)
class GeometricResult:
    """What the fallback found.

    Attributes
    ----------
    pairs : list of (int, int, float)
        ``(left, right, position error)``; left is on the side ``left_sign`` names
        (or below the left joint of a pair).
    center : list of int
        Unpaired joints on the plane.
    unpaired : list of int
        Joints left without a partner.
    """

    pairs: list
    center: list
    unpaired: list


def depths(parent_index: np.ndarray) -> np.ndarray:
    """Depth of each joint (roots 0) from ``parent_index`` (shape (N,), -1 = root)."""
    parent_index = np.asarray(parent_index, dtype=np.int64)
    depth = np.full(len(parent_index), -1, dtype=np.int64)
    for i in range(len(parent_index)):
        chain = []
        j = i
        while j >= 0 and depth[j] < 0:
            chain.append(j)
            j = parent_index[j]
        base = depth[j] if j >= 0 else -1
        for k in reversed(chain):
            base += 1
            depth[k] = base
    return depth


def _codes(values: Sequence[str]) -> np.ndarray:
    """Each string as a small int (equal strings, equal codes), shape (N,)."""
    table: dict[str, int] = {}
    return np.fromiter((table.setdefault(v, len(table)) for v in values), dtype=np.int64, count=len(values))


#: Odd 64-bit multipliers mixing a grid key (group, cell x, y, z) into one hash.
_MIX = np.array([0x9E3779B97F4A7C15, 0xC2B2AE3D27D4EB4F, 0x165667B19E3779F9, 0x27D4EB2F165667C5], dtype=np.uint64)


def _hash(group: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Hash of (group (K,), cells (K, 3)); equal keys give equal hashes (collisions only
    add candidates, which the caller checks exactly)."""
    keys = np.concatenate([group[:, None], cells], axis=1).astype(np.uint64)
    return np.bitwise_xor.reduce(keys * _MIX, axis=1)


def near_pairs(
    a: np.ndarray, b: np.ndarray, group_a: np.ndarray, group_b: np.ndarray, tolerance: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every ``(ia, ib)`` with ``group_a[ia] == group_b[ib]`` and
    ``|a[ia] - b[ib]| <= tolerance``.

    Parameters
    ----------
    a, b : ndarray, shape (A, 3), (B, 3)
    group_a, group_b : ndarray of int, shape (A,), (B,)
    tolerance : float

    Returns
    -------
    ia, ib : ndarray of int, shape (K,)
    distance : ndarray, shape (K,)
    """
    points = np.concatenate([a, b])
    size = float(tolerance)
    if np.isfinite(size) and size > 0 and len(points):
        with np.errstate(over="ignore", invalid="ignore"):
            cells = np.floor((points - points.min(axis=0)) / size)
        cells = np.clip(np.nan_to_num(cells), -(2.0**62), 2.0**62).astype(np.int64)
    else:  # one cell: every point is a candidate of every other
        cells = np.zeros((len(points), 3), dtype=np.int64)
    cells_a, cells_b = cells[: len(a)], cells[len(a) :]
    key_b = _hash(group_b, cells_b)
    order = np.argsort(key_b, kind="stable")
    sorted_b = key_b[order]
    found_a, found_b = [], []
    for shift in np.stack(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1], indexing="ij"), -1).reshape(-1, 3):
        key_a = _hash(group_a, cells_a + shift)
        lo = np.searchsorted(sorted_b, key_a, side="left")
        count = np.searchsorted(sorted_b, key_a, side="right") - lo
        total = int(count.sum())
        if not total:
            continue
        starts = np.repeat(lo - (np.cumsum(count) - count), count)
        found_a.append(np.repeat(np.arange(len(a)), count))
        found_b.append(order[starts + np.arange(total)])
    if not found_a:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)
    ia, ib = np.concatenate(found_a), np.concatenate(found_b)
    with np.errstate(over="ignore", invalid="ignore"):
        distance = np.linalg.norm(a[ia] - b[ib], axis=-1)
    keep = (group_a[ia] == group_b[ib]) & (distance <= tolerance)
    return ia[keep], ib[keep], distance[keep]


def pair_by_position(
    parent_index: np.ndarray,
    positions: np.ndarray,
    known: Iterable[tuple[int, int]],
    plane: Plane,
    offset: float,
    tolerance: float,
    left_sign: float = 1.0,
    sided: np.ndarray | None = None,
    places: Sequence[str] | None = None,
) -> GeometricResult:
    """Pair the joints that ``known`` leaves out.

    Parameters
    ----------
    parent_index : array-like, shape (N,)
        -1 for a root.
    positions : array-like, shape (N, 3)
        Joint positions in the mirroring space.
    known : iterable of (int, int)
        The ``(left, right)`` pairs already found (by name).
    plane, offset : Plane, float
    tolerance : float
        Absolute distance (same units as ``positions``).
    left_sign : float
        +1 when the left side is the positive side of the plane's normal, else -1.
    sided : array-like of bool, shape (N,), optional
        Joints whose names carry a side token: never center joints, even on the plane.
    places : sequence of str, shape (N,), optional
        Each joint's path below its parent with side tokens removed
        (:func:`usd_xform.mirror.naming.placement_key`); ``None``: every joint at the
        same place (positions and parents alone decide).

    Returns
    -------
    GeometricResult
    """
    parent_index = np.asarray(parent_index, dtype=np.int64)
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    n = len(parent_index)
    mate = np.full(n, -2, dtype=np.int64)  # -2: no mate (yet)
    sign = np.zeros(n, dtype=np.int64)  # +1 the left of a pair, -1 the right
    for i, j in known:
        mate[i], mate[j], sign[i], sign[j] = j, i, 1, -1
    axis = Plane(plane).normal_axis
    side = (positions[:, axis] - offset) * np.sign(left_sign or 1.0)
    sided = np.zeros(n, dtype=bool) if sided is None else np.asarray(sided, dtype=bool)
    places = [""] * n if places is None else list(places)
    place = _codes(places)
    group_place = _codes([p.rpartition("/")[0] for p in places])
    mirrored = reflect_points(positions, plane, offset)
    depth = depths(parent_index)
    pairs, center = [], []
    by_depth = np.argsort(depth, kind="stable")
    bounds = np.flatnonzero(np.diff(depth[by_depth])) + 1
    for rows in np.split(by_depth, bounds) if n else []:
        free = rows[mate[rows] == -2]
        parent = parent_index[free]
        safe = np.maximum(parent, 0)
        parent_mate = np.where(parent >= 0, mate[safe], -1)  # -1: root
        below_pair = (parent >= 0) & (parent_mate >= 0) & (parent_mate != parent)
        off_plane = np.where(side[free] > tolerance, 1, np.where(side[free] < -tolerance, -1, 0))
        is_center = (off_plane == 0) & ~sided[free] & ~below_pair
        mate[free[is_center]] = free[is_center]
        center += free[is_center].tolist()
        joint_side = np.where(below_pair, sign[safe], off_plane)
        # below a pair, a center joint or at the root; not below an unpaired joint
        eligible = ~is_center & (joint_side != 0) & ((parent < 0) | (parent_mate >= 0))
        group = np.where(below_pair & (sign[safe] < 0), parent_mate, parent)  # the left parent of a pair
        lefts = eligible & (joint_side > 0)
        rights = eligible & (joint_side < 0)
        if not lefts.any() or not rights.any():
            continue
        L, R = free[lefts], free[rights]
        width = int(group_place.max()) + 1
        li, ri, dist = near_pairs(
            mirrored[L], positions[R], (group[lefts] + 1) * width + group_place[L],
            (group[rights] + 1) * width + group_place[R], tolerance,
        )
        width = int(place.max()) + 1
        twin_l = (group[lefts] + 1) * width + place[L]
        twin_r = (group[rights] + 1) * width + place[R]
        has_twin_l, has_twin_r = np.isin(twin_l, twin_r), np.isin(twin_r, twin_l)
        ok = (place[L][li] == place[R][ri]) | (~has_twin_l[li] & ~has_twin_r[ri])
        li, ri, dist = li[ok], ri[ok], dist[ok]
        for k in np.lexsort((ri, li, dist)):
            i, j = int(L[li[k]]), int(R[ri[k]])
            if mate[i] != -2 or mate[j] != -2:
                continue
            mate[i], mate[j], sign[i], sign[j] = j, i, 1, -1
            pairs.append((i, j, float(dist[k])))
    unpaired = [int(i) for i in np.flatnonzero(mate == -2)]
    return GeometricResult(pairs=pairs, center=sorted(int(i) for i in center), unpaired=unpaired)
