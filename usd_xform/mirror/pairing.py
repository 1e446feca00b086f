"""Pair a rig's left and right joints and find its mirror plane.

Order of work: pairs by name (:mod:`usd_xform.mirror.naming`); the plane, given or
fitted to those pairs (:mod:`usd_xform.mirror.plane`); then the geometric fallback
for the joints names left out (:mod:`usd_xform.mirror.geometric`: within the
hierarchy, each joint at its *place* below its parent, see :func:`_places`), with a
tolerance relative to the rig's size; a fitted plane's offset is then refitted to all
pairs.  A fitted plane is the one most pairs agree on, a chain that moved together
counted once (:func:`usd_xform.mirror.plane.fit_plane`): one bad chain cannot move it.  Without any name pair, ``auto`` tries each plane through the geometric
fallback and keeps the one that pairs the most joints.  Then a left- and a
right-named joint pair when they are the only such unpaired children of mirrored
parents (structure; the pair's sides are its parents').  Last, joints still unpaired
whose leaf names swap into each other pair when their parents are mirror images
(:func:`usd_xform.mirror.naming.pair_by_leaf_name`).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from usd_xform.conventions import Plane
from usd_xform.errors import UsageError
from usd_xform.mirror.causes import parent_pairs
from usd_xform.mirror.geometric import pair_by_position
from usd_xform.mirror.naming import PathSides, SidePattern, pair_by_leaf_name, placement_key, side_of
from usd_xform.mirror.plane import PlaneFit, fit_offset, fit_plane, plane_errors, rig_size

#: Default geometric tolerance, as a fraction of the rig size (bounding-box diagonal).
POSITION_TOLERANCE = 0.01


@dataclass(frozen=True)
class Pair:
    """A left and a right joint (indices), how they were paired, and how far the
    left one's reflected position is from the right one's."""

    left: int
    right: int
    method: str  # "name:<pattern>", "geometric", "structure" or "name:leaf:<pattern>"
    position_error: float


class Pairs(Sequence):
    """The pairs of a :class:`Pairing` as columns, read as a sequence of :class:`Pair`
    (each made on access: a million-prim rig keeps four arrays, not half a million
    objects).

    Attributes
    ----------
    left, right : ndarray of int64, shape (P,)
        Joint indices.
    method : ndarray of object (str), shape (P,)
    position_error : ndarray of float64, shape (P,)
    """

    def __init__(self, left: np.ndarray, right: np.ndarray, method: np.ndarray, position_error: np.ndarray) -> None:
        self.left, self.right, self.method, self.position_error = left, right, method, position_error

    def __len__(self) -> int:
        return len(self.left)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        return Pair(int(self.left[k]), int(self.right[k]), self.method[k], float(self.position_error[k]))

    def __iter__(self) -> Iterator[Pair]:
        columns = (self.left.tolist(), self.right.tolist(), self.method.tolist(), self.position_error.tolist())
        return (Pair(*row) for row in zip(*columns))

    def __eq__(self, other) -> bool:
        return isinstance(other, Sequence) and list(self) == list(other)

    __hash__ = None

    def __repr__(self) -> str:
        return f"Pairs({list(self)!r})"


@dataclass(frozen=True)
class Pairing:
    """The pairs, the plane, and what stayed unpaired.

    Attributes
    ----------
    pairs : Pairs
        A sequence of :class:`Pair`, ordered by the left index.
    center : list of int
        Unpaired joints on the plane (their own mirror image).
    unpaired : list of int
        Joints with no partner, off the plane.
    plane : PlaneFit
        The plane (errors over ``pairs``).
    fitted : bool
        Whether the plane was fitted (``auto``) or given.
    size : float
        Rig size used for the relative tolerance.
    tolerance : float
        Absolute position tolerance used.
    """

    pairs: list
    center: list
    unpaired: list
    plane: PlaneFit
    fitted: bool
    size: float
    tolerance: float


def _pair_by_structure(paths, parent_index, candidates, mate: np.ndarray, is_right: np.ndarray, patterns,
                       sided) -> list[tuple[int, int]]:
    """Pair, top-down, a left-named and a right-named joint when they are the only
    such unpaired children of two mirrored parents (HumanIK's ``Fight_LeftFoot`` and
    ``Fight_s_genrig_RightFoot`` under the paired legs, whatever their positions).
    A pair's sides follow its parents' (``is_right``, shape (N,) bool: the right joints
    of the pairs so far): below a right parent, the left-named child is the right one.
    A joint with a twin at its place below the other parent (``rightback_leg_geom`` and
    ``back_leg_geom``) is left to its twin, never paired with a neighbour.  ``mate``
    (shape (N,) int: each joint's partner, itself for a center joint, -1 for none) and
    ``is_right`` are updated with the new pairs; ``sided`` (shape (N,) bool) marks the
    paths with a side token (only those can have a sided leaf)."""
    free = set(candidates)
    sides = {i: side_of(paths[i].rsplit("/", 1)[-1], patterns) for i in free if sided[i]}
    sides = {i: side for i, side in sides.items() if side is not None and parent_index[i] >= 0}
    found: list[tuple[int, int]] = []
    changed = True
    while changed:
        changed = False
        by_parent: dict[tuple[int, str], list[int]] = {}
        for i, side in sides.items():
            if i in free:
                by_parent.setdefault((int(parent_index[i]), side), []).append(i)
        for (parent, side), lefts in sorted(by_parent.items()):
            partner = int(mate[parent])
            if side != "left" or partner < 0 or partner == parent or len(lefts) != 1:
                continue
            named_right = by_parent.get((partner, "right"), [])
            if (
                len(named_right) == 1
                and lefts[0] in free
                and named_right[0] in free
                and not _twin_elsewhere(paths, parent_index, lefts[0], named_right[0], patterns)
            ):
                i, j = (named_right[0], lefts[0]) if is_right[parent] else (lefts[0], named_right[0])
                found.append((i, j))
                mate[i], mate[j] = j, i
                is_right[j] = True
                free -= {i, j}
                changed = True
    return found


def _plane_by_position(parent_index, positions, offset, tolerance, sided, places, where):
    """Without name pairs: try each plane (through the rig's median along its normal,
    or at ``offset``) and keep the one that pairs the most joints by position."""
    best = None
    for plane in Plane:
        at = float(offset) if offset is not None else float(np.median(positions[:, plane.normal_axis]))
        result = pair_by_position(parent_index, positions, [], plane, at, tolerance, sided=sided, places=places)
        if best is None or len(result.pairs) > len(best[1].pairs):
            best = (PlaneFit(plane, at, np.zeros(0)), result)
    if not best[1].pairs:
        raise UsageError(
            f"{where}: no left/right pairs found by name or position; "
            "give --pair-pattern, or --plane to pair by position"
        )
    return best


def _place(paths, parent_index, i: int, patterns, mask: int = -1) -> str:
    """Where joint ``i`` sits below its parent: its path below the parent's (its whole
    path for a root, or when it does not start with the parent's) with side tokens
    removed (:func:`usd_xform.mirror.naming.placement_key`; ``mask`` as there)."""
    parent = int(parent_index[i])
    above = paths[parent] + "/" if parent >= 0 else ""
    below = paths[i][len(above) :] if above and paths[i].startswith(above) else paths[i]
    return placement_key(below, patterns, mask) if mask else below


def _places(paths, parent_index, masks, patterns, paired: set) -> list[str]:
    """:func:`_place` of every joint not in ``paired`` (``""`` for those in it)."""
    return ["" if i in paired else _place(paths, parent_index, i, patterns, masks[i]) for i in range(len(paths))]


def _twin_elsewhere(paths, parent_index, i: int, j: int, patterns) -> bool:
    """Whether ``i`` has a twin (a joint at its place, :func:`_place`) below ``j``'s
    parent other than ``j``, or ``j`` one below ``i``'s parent."""
    for a, b in ((i, j), (j, i)):
        place = _place(paths, parent_index, a, patterns)
        siblings = np.flatnonzero(parent_index == parent_index[b])
        if any(int(k) != b and _place(paths, parent_index, int(k), patterns) == place for k in siblings):
            return True
    return False


def _columns(pairs: list[tuple[int, int]], method: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(left, right)`` pairs as the columns :func:`find_pairs` gathers."""
    rows = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    return rows[:, 0], rows[:, 1], np.full(len(rows), method, dtype=object)


def find_pairs(
    paths: Sequence[str],
    parent_index: np.ndarray,
    matrices: np.ndarray,
    patterns: Sequence[SidePattern],
    plane: Plane | str = "auto",
    offset: float | None = None,
    position_tolerance: float = POSITION_TOLERANCE,
    geometric: bool = True,
    where: str = "",
) -> Pairing:
    """Pair joints by name, then by mirrored position.

    Parameters
    ----------
    paths : sequence of str
        Joint or prim paths, one per joint.
    parent_index : array-like, shape (N,)
        -1 for roots.
    matrices : array-like, shape (N, 4, 4)
        The joints' matrices in the mirroring space; positions are row 3.
    patterns : sequence of SidePattern
    plane : Plane or "auto"
    offset : float or None
        The plane's offset; ``None`` = 0 for a given plane, fitted for ``auto``.
    position_tolerance : float
        Fraction of the rig size.
    geometric : bool
        Run the geometric fallback.
    where : str
        Names the rig in error messages.

    Raises
    ------
    UsageError
        ``auto`` plane with nothing to fit it to.
    """
    matrices = np.asarray(matrices, dtype=np.float64).reshape(-1, 4, 4)
    positions = matrices[:, 3, :3]
    parent_index = np.asarray(parent_index, dtype=np.int64)
    size = rig_size(positions)
    tolerance = position_tolerance * size
    where = where or "rig"
    sides = PathSides(paths, patterns)
    lefts, rights, by = sides.pair_rows()
    sided = sides.sided()  # a side token under some pattern
    masks = sides.masks() if geometric else None
    del sides  # its arrays are a few per path
    named = len(lefts) > 0
    left, right = positions[lefts], positions[rights]
    fitted = plane is None or str(plane) == "auto"
    if not fitted:
        fit = PlaneFit(Plane(plane), float(offset or 0.0), np.zeros(0))
    elif named:
        fit = fit_plane(left, right, tolerance=tolerance, parents=parent_pairs(parent_index, lefts, rights))[0]
        fit = fit if offset is None else PlaneFit(fit.plane, float(offset), np.zeros(0))
    elif not geometric:
        raise UsageError(f"{where}: --plane auto needs left/right pairs by name; none were found")
    else:
        fit = None
    result, places = None, None
    if geometric:
        known = list(zip(lefts.tolist(), rights.tolist()))
        places = _places(paths, parent_index, masks, patterns, {i for pair in known for i in pair})
    if fit is None:  # no names at all: the plane that pairs the most joints by position
        fit, result = _plane_by_position(parent_index, positions, offset, tolerance, sided, places, where)
    elif geometric:
        sign = -1.0 if named and np.median(left[:, fit.plane.normal_axis] - fit.offset) < 0 else 1.0
        result = pair_by_position(parent_index, positions, known, fit.plane, fit.offset, tolerance, sign, sided, places)
    del left, right, masks, places  # done with: the positions are gathered again below, with the other pairs

    # the pairs as columns (left, right, method), in the order they are found
    columns = [(lefts, rights, np.array([f"name:{p.name}" for p in patterns], dtype=object)[by])]
    if result is not None:
        columns.append(_columns([(i, j) for i, j, _ in result.pairs], "geometric"))
        center, remaining = result.center, result.unpaired
    else:
        free = np.ones(len(paths), dtype=bool)
        free[lefts] = free[rights] = False
        center, remaining = [], np.flatnonzero(free).tolist()
    mate = np.full(len(paths), -1, dtype=np.int64)  # each joint's partner (a center joint: itself)
    mate[center] = center
    paired_left, paired_right = (np.concatenate(c) for c in list(zip(*columns))[:2])
    mate[paired_left], mate[paired_right] = paired_right, paired_left
    is_right = np.zeros(len(paths), dtype=bool)
    is_right[paired_right] = True
    structural = _pair_by_structure(paths, parent_index, remaining, mate, is_right, patterns, sided)
    columns.append(_columns(structural, "structure"))
    remaining = [i for i in remaining if mate[i] < 0]

    def compatible(i: int, j: int) -> bool:
        pi, pj = int(parent_index[i]), int(parent_index[j])
        return (pi < 0 and pj < 0) or (pi >= 0 and mate[pi] == pj)

    leaves = pair_by_leaf_name(paths, remaining, compatible, patterns)
    columns.append((np.array([p.left for p in leaves], dtype=np.int64), np.array([p.right for p in leaves], dtype=np.int64),
                    np.array([f"name:{p.pattern}" for p in leaves], dtype=object)))
    leaf_paired = {i for p in leaves for i in (p.left, p.right)}
    unpaired = [i for i in remaining if i not in leaf_paired]

    lefts, rights, methods = (np.concatenate(c) for c in zip(*columns))
    if fitted and offset is None and len(lefts) > len(by):
        fit = PlaneFit(fit.plane, fit_offset(positions[lefts], positions[rights], fit.plane, tolerance,
                                             parent_pairs(parent_index, lefts, rights)), np.zeros(0))
    errors = plane_errors(positions, positions, fit.plane, fit.offset, rows=(lefts, rights))
    fit = PlaneFit(fit.plane, fit.offset, errors)
    order = np.argsort(lefts, kind="stable")
    pairs = Pairs(lefts[order], rights[order], methods[order], errors[order])
    return Pairing(
        pairs=pairs,
        center=sorted(center),
        unpaired=sorted(unpaired),
        plane=fit,
        fitted=fitted,
        size=size,
        tolerance=tolerance,
    )
