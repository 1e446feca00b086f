"""Geometric fallback pairing: joints that names could not pair, paired by mirrored
position within the hierarchy.

Two joints pair when they are at the same depth, their parents are mirror images of
each other (a pair, the same joint on the plane, or both roots), one lies on each
side of the plane, and one's reflected position lies within ``tolerance`` of the
other's.  Levels are paired top-down, so a chain pairs joint by joint from its root
(HumanIK's ``Fight_LeftFoot`` with ``Fight_s_genrig_RightFoot``, then their toes);
within a level the closest candidates pair first.  Joints within ``tolerance`` of the
plane that names did not pair are *center* joints (their own mirror image), unless
their names carry a side token.
"""

from __future__ import annotations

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
        ``(left, right, position error)``; left is on the side ``left_sign`` names.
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


def pair_by_position(
    parent_index: np.ndarray,
    positions: np.ndarray,
    mates: dict[int, int],
    plane: Plane,
    offset: float,
    tolerance: float,
    left_sign: float = 1.0,
    sided: np.ndarray | None = None,
) -> GeometricResult:
    """Pair the joints that ``mates`` leaves out.

    Parameters
    ----------
    parent_index : array-like, shape (N,)
        -1 for a root.
    positions : array-like, shape (N, 3)
        Joint positions in the mirroring space.
    mates : dict
        Joint index -> partner index for the pairs already found (both directions).
    plane, offset : Plane, float
    tolerance : float
        Absolute distance (same units as ``positions``).
    left_sign : float
        +1 when the left side is the positive side of the plane's normal, else -1.
    sided : array-like of bool, shape (N,), optional
        Joints whose names carry a side token: never center joints, even on the plane.

    Returns
    -------
    GeometricResult
    """
    parent_index = np.asarray(parent_index, dtype=np.int64)
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    n = len(parent_index)
    mate = np.full(n, -2, dtype=np.int64)  # -2: no mate (yet)
    for i, j in mates.items():
        mate[i] = j
    axis = Plane(plane).normal_axis
    side = (positions[:, axis] - offset) * np.sign(left_sign or 1.0)
    free = mate == -2
    on_plane = np.abs(side) <= tolerance
    if sided is not None:
        on_plane &= ~np.asarray(sided, dtype=bool)
    center = np.flatnonzero(free & on_plane)
    mate[center] = center
    mirrored = reflect_points(positions, plane, offset)
    depth = depths(parent_index)
    pairs = []
    for level in np.unique(depth):
        at_level = (depth == level) & (mate == -2)
        lefts = np.flatnonzero(at_level & (side > tolerance))
        rights = np.flatnonzero(at_level & (side < -tolerance))
        if not len(lefts) or not len(rights):
            continue
        dist = np.linalg.norm(mirrored[lefts][:, None, :] - positions[rights][None, :, :], axis=-1)
        pl, pr = parent_index[lefts][:, None], parent_index[rights][None, :]
        parent_mate = np.where(pl >= 0, mate[np.maximum(pl, 0)], -1)
        compatible = ((pl < 0) & (pr < 0)) | ((pl >= 0) & (pr >= 0) & (parent_mate == pr))
        ok = compatible & (dist <= tolerance)
        for flat in np.argsort(np.where(ok, dist, np.inf), axis=None):
            li, ri = np.unravel_index(flat, dist.shape)
            if not ok[li, ri]:
                break
            i, j = int(lefts[li]), int(rights[ri])
            if mate[i] != -2 or mate[j] != -2:
                continue
            mate[i], mate[j] = j, i
            pairs.append((i, j, float(dist[li, ri])))
    unpaired = [int(i) for i in np.flatnonzero(mate == -2)]
    return GeometricResult(pairs=pairs, center=[int(i) for i in center], unpaired=unpaired)
