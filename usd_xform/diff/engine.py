"""``usd-xform diff``: match two :class:`usd_xform.diff.sides.Side` s and list what moved.

Prims are matched by path, joints by skeleton path and joint token, instances by
PointInstancer path and ``ids`` (where both versions author them; else the index):
one dict over the paths (none when both versions have the same paths, the usual
publish), ``np.intersect1d`` over instance keys.  Matched rows are aligned in the new
version's order (parents first), and every comparison is one batch over them
(:func:`usd_xform.diff.compare.own_changes`).

Times: the default time and every sample time of either version (``time``: that one
time only).  At the default time every matched prim is compared; at a sample time
only the prims an animation of either version can move (the others' worlds are their
default ones).  Joints: the bind transforms and the rest pose once, the animated pose
at each sample time of either version's animation.  Instances: at the default time
and, where either version's arrays are animated, at each sample time.  A version
whose animation lacks a sample time of the other is read again with those times
(its animation holds or interpolates there: usd-core evaluates it).

Added and removed prims (joints) are listed at their topmost one, with the number
below it as ``descendants``; instances one by one.  ``restacked`` lists the matched
prims whose ``xformOpOrder`` changed, whether or not they moved.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from usd_xform.conventions import DIFF_ANGLE_TOLERANCE, DIFF_POSITION_TOLERANCE, DIFF_SCALE_TOLERANCE
from usd_xform.diff.compare import KINDS, MOVEMENTS, OwnChanges, Tolerances, nearest_marked, own_changes
from usd_xform.diff.report import Change, Compared, Delta, DiffReport, Restacked
from usd_xform.diff.report import Tolerances as ReportTolerances
from usd_xform.diff.sides import Side, read_side
from usd_xform.errors import UsageError
from usd_xform.isolation import IsolatedPool, Limits

__all__ = ["ANGLE_TOLERANCE", "DiffOptions", "POSITION_TOLERANCE", "SCALE_TOLERANCE", "diff_files", "diff_sides",
           "read_sides", "scene_size"]

#: Default tolerances (:mod:`usd_xform.conventions`): position relative to the scene size, degrees, relative scale.
POSITION_TOLERANCE = DIFF_POSITION_TOLERANCE
ANGLE_TOLERANCE = DIFF_ANGLE_TOLERANCE
SCALE_TOLERANCE = DIFF_SCALE_TOLERANCE

_POSES = {None: 0, "bind": 1, "rest": 2, "animation": 3}


@dataclass(frozen=True)
class DiffOptions:
    """The ``usd-xform diff`` options.

    Attributes
    ----------
    time : float or None
        Compare at this time only (default: the default time and every sample time).
    position_tolerance : float or None
        Stage units; None: :data:`POSITION_TOLERANCE` times :func:`scene_size`.
    angle_tolerance : float
        Degrees.
    scale_tolerance : float
        Relative, for the scale factors and the shear terms.
    """

    time: float | None = None
    position_tolerance: float | None = None
    angle_tolerance: float = ANGLE_TOLERANCE
    scale_tolerance: float = SCALE_TOLERANCE

    def __post_init__(self) -> None:
        for name in ("position_tolerance", "angle_tolerance", "scale_tolerance"):
            value = getattr(self, name)
            if value is not None and not value >= 0:
                raise UsageError(f"--{name.replace('_', '-')} must be >= 0, got {value:g}")


def scene_size(*worlds: np.ndarray) -> float:
    """The largest extent (max - min along X, Y or Z) of the world translations of
    ``worlds`` (each (N, 4, 4)), non-finite ones left out; 1.0 when that is 0."""
    points = np.concatenate([w[:, 3, :3] for w in worlds] + [np.zeros((0, 3))])
    points = points[np.isfinite(points).all(axis=1)]
    size = float((points.max(axis=0) - points.min(axis=0)).max()) if len(points) else 0.0
    return size if size > 0 else 1.0


def read_sides(old: str, new: str, time: float | None = None, limits: Limits | None = None,
               isolated: bool = True) -> tuple[Side, Side]:
    """Both versions read (:func:`usd_xform.diff.sides.read_side`), in two isolated
    workers at once when ``isolated`` (a file usd-core hangs or crashes on fails with a
    one-line error naming it), then again where a version's animation lacks a sample
    time of the other."""
    times = None if time is None else [time]
    sides = _read([(old, times, []), (new, times, [])], limits, isolated)
    if time is None:
        union = np.union1d(sides[0].own_times, sides[1].own_times).tolist()
        again = [k for k, side in enumerate(sides) if side.animated and len(np.setdiff1d(union, side.times))]
        for k, side in zip(again, _read([(sides[k].file, None, union) for k in again], limits, isolated)):
            sides[k] = side
    return sides[0], sides[1]


def _read(jobs: list[tuple], limits: Limits | None, isolated: bool) -> list[Side]:
    if not isolated:
        return [read_side(*job) for job in jobs]
    if not jobs:
        return []
    with IsolatedPool(len(jobs), limits) as pool:
        outcomes = dict(pool.imap(read_side, jobs))
    return [outcomes[k].result(jobs[k][0]) for k in range(len(jobs))]


def diff_files(old: str, new: str, options: DiffOptions = DiffOptions(), limits: Limits | None = None,
               isolated: bool = True, labels: tuple[str, str] | None = None) -> DiffReport:
    """What moved from ``old`` to ``new`` (either may be ``/dev/null``: nothing).

    ``labels`` name the versions in the report (default: the paths)."""
    sides = read_sides(old, new, options.time, limits, isolated)
    return diff_sides(*sides, options, labels=labels)


def diff_sides(old: Side, new: Side, options: DiffOptions = DiffOptions(),
               labels: tuple[str, str] | None = None) -> DiffReport:
    """The report of two read versions (module docstring)."""
    size = scene_size(old.world, new.world)
    relative = options.position_tolerance is None
    tol = Tolerances(POSITION_TOLERANCE * size if relative else options.position_tolerance,
                     options.angle_tolerance, options.scale_tolerance)
    base = options.time
    later = [] if base is not None else np.union1d(old.own_times, new.own_times).tolist()
    found = _Found()
    prims = _match(old.paths, new.paths)
    _prim_changes(old, new, prims, base, later, tol, found)
    joints = _skeleton_changes(old, new, base, tol, found)
    instances = _instancer_changes(old, new, base, tol, found)
    restacked = _restacked(old, new, prims, found.moved_prims)
    found.changes.sort(key=lambda c: (c.prim, _POSES[c.pose], c.joint or "", -1 if c.instance is None else c.instance,
                                      -np.inf if c.time is None else c.time))
    old_label, new_label = labels or (old.file, new.file)
    return DiffReport(
        old=old_label, new=new_label, changed=bool(found.changes),
        tolerances=ReportTolerances(position=tol.position, position_relative=relative, scene_size=size,
                                    angle=tol.angle, scale=tol.scale),
        compared=Compared(prims=len(new.paths) + len(old.paths) - len(prims.old), joints=joints, instances=instances,
                          times=[base, *later]),
        changes=found.changes, restacked=restacked,
    )


@dataclass
class _Matched:
    """Aligned rows: ``old[i]`` and ``new[i]`` are the same key; sorted by ``new``."""

    old: np.ndarray
    new: np.ndarray
    old_count: int
    new_count: int

    def added(self) -> np.ndarray:
        mask = np.ones(self.new_count, dtype=bool)
        mask[self.new] = False
        return mask

    def removed(self) -> np.ndarray:
        mask = np.ones(self.old_count, dtype=bool)
        mask[self.old] = False
        return mask

    def new_to_aligned(self) -> np.ndarray:
        pos = np.full(self.new_count, -1, dtype=np.int64)
        pos[self.new] = np.arange(len(self.new))
        return pos

    def old_to_new(self) -> np.ndarray:
        pos = np.full(self.old_count, -1, dtype=np.int64)
        pos[self.old] = self.new
        return pos


def _match(old_keys: Sequence, new_keys: Sequence) -> _Matched:
    """Rows of equal keys (strings: one dict over ``old_keys``; int arrays: intersect1d)."""
    if isinstance(old_keys, np.ndarray):
        _, o, n = np.intersect1d(old_keys, new_keys, assume_unique=False, return_indices=True)
        order = np.argsort(n, kind="stable")
        return _Matched(o[order].astype(np.int64), n[order].astype(np.int64), len(old_keys), len(new_keys))
    if old_keys == new_keys:
        rows = np.arange(len(new_keys))
        return _Matched(rows, rows, len(old_keys), len(new_keys))
    index = dict(zip(old_keys, range(len(old_keys))))
    where = np.fromiter((index.get(k, -1) for k in new_keys), dtype=np.int64, count=len(new_keys))
    new = np.flatnonzero(where >= 0)
    return _Matched(where[new], new, len(old_keys), len(new_keys))


@dataclass
class _Tree:
    """The parent structure of aligned rows: ``tree`` (the parent among them, -1: none
    there) and ``same_parent`` (the same parent, or none, on both sides)."""

    tree: np.ndarray
    same_parent: np.ndarray


def _aligned_tree(m: _Matched, old_parent: np.ndarray, new_parent: np.ndarray,
                  old_reset: np.ndarray | None = None, new_reset: np.ndarray | None = None) -> _Tree:
    op, np_ = old_parent[m.old], new_parent[m.new]
    o2n = m.old_to_new()
    mapped = np.where(op >= 0, o2n[np.maximum(op, 0)], -1)
    same = (mapped == np_) & ((op >= 0) == (np_ >= 0))
    tree = np.where(np_ >= 0, m.new_to_aligned()[np.maximum(np_, 0)], -1)
    if old_reset is not None:
        same &= old_reset[m.old] == new_reset[m.new]
        tree = np.where(new_reset[m.new], -1, tree)
    return _Tree(tree, same)


def _subset(tree: _Tree, rows: np.ndarray) -> _Tree:
    """``tree`` restricted to the aligned ``rows`` (sorted)."""
    pos = np.full(len(tree.tree), -1, dtype=np.int64)
    pos[rows] = np.arange(len(rows))
    parent = tree.tree[rows]
    return _Tree(np.where(parent >= 0, pos[np.maximum(parent, 0)], -1), tree.same_parent[rows])


@dataclass
class _Found:
    """The changes found so far, and the prims among them that moved of their own."""

    changes: list[Change] = field(default_factory=list)
    moved_prims: set[str] = field(default_factory=set)

    def add_own(self, own: OwnChanges, old: np.ndarray, new: np.ndarray, where: Callable[[int], dict],
                time: float | None) -> None:
        """One change per row of ``own`` (rows of ``old`` / ``new`` worlds), placed by ``where(row)``
        (which may name the row's ``time`` too)."""
        d = own.deltas
        for k, row in enumerate(own.rows.tolist()):
            kinds = [name for name, hit in zip(MOVEMENTS, own.kinds[k].tolist()) if hit]
            delta = Delta(translation=d.translation[k].tolist(), rotation_angle=float(d.angle[k]),
                          rotation_axis=d.axis[k].tolist(), scale=d.scale[k].tolist(), shear=d.shear[k].tolist())
            self.changes.append(Change(**{"time": time, **where(row)}, kinds=kinds, descendants=int(own.descendants[k]),
                                       delta=delta, old=old[row].tolist(), new=new[row].tolist()))

    def add_appeared(self, kind: str, rows: np.ndarray, counts: np.ndarray, worlds: np.ndarray,
                     where: Callable[[int], dict], time: float | None = None) -> None:
        """An ``added`` / ``removed`` change per row (``worlds``: their matrices on their side)."""
        assert kind in KINDS
        side = "new" if kind == "added" else "old"
        for row, count, world in zip(rows.tolist(), counts.tolist(), worlds):
            self.changes.append(Change(**where(row), time=time, kinds=[kind], descendants=count,
                                       **{side: world.tolist()}))


def _parent_worlds(side: Side, rows: np.ndarray, time: float | None) -> np.ndarray:
    """Worlds of the parents of prim ``rows`` of ``side`` (identity at a root or a reset)."""
    parent = side.parent[rows]
    out = np.broadcast_to(np.eye(4), (len(rows), 4, 4)).copy()
    has = (parent >= 0) & ~side.resets[rows]
    out[has] = side.world_at(time, parent[has])
    return out


def _topmost(parent: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Of the rows in ``mask`` (a forest ``parent``, parents first): those whose parent is
    not in ``mask``, and how many rows of ``mask`` are below each."""
    up = np.where(parent >= 0, mask[np.maximum(parent, 0)] & (parent >= 0), False)
    top = mask & ~up
    owner = nearest_marked(parent, top)[mask & ~top]
    rows = np.flatnonzero(top)
    return rows, np.bincount(owner, minlength=len(mask))[rows]


def _prim_changes(old: Side, new: Side, m: _Matched, base: float | None, later: list[float], tol: Tolerances,
                  found: _Found) -> None:
    tree = _aligned_tree(m, old.parent, new.parent, old.resets, new.resets)
    moving = old.affected_mask()[m.old] | new.affected_mask()[m.new]
    for time in [base, *later]:
        rows = np.arange(len(m.new)) if time is base else np.flatnonzero(moving)
        if not len(rows):
            continue
        sub = tree if time is base else _subset(tree, rows)
        o, n = m.old[rows], m.new[rows]
        old_w, new_w = old.world_at(time, o), new.world_at(time, n)
        own = own_changes(old_w, new_w, lambda r: _parent_worlds(old, o[r], time), lambda r: _parent_worlds(new, n[r], time),
                          sub.same_parent, sub.tree, tol)
        found.add_own(own, old_w, new_w, lambda r: {"prim": new.paths[n[r]]}, time)
        found.moved_prims.update(new.paths[n[r]] for r in own.rows.tolist())
    for kind, side, mask in (("added", new, m.added()), ("removed", old, m.removed())):
        rows, counts = _topmost(side.parent, mask)
        found.add_appeared(kind, rows, counts, side.world_at(base, rows), lambda r, side=side: {"prim": side.paths[r]})


def _skeleton_changes(old: Side, new: Side, base: float | None, tol: Tolerances, found: _Found) -> int:
    """Joint changes of the skeletons of both versions (matched by path); returns the joints compared."""
    olds = {s.path: s for s in old.skeletons}
    total = 0
    for sn in new.skeletons:
        so = olds.pop(sn.path, None)
        if so is None:
            total += len(sn.joints)
            continue
        m = _match(so.joints, sn.joints)
        total += len(sn.joints) + len(so.joints) - len(m.old)
        tree = _aligned_tree(m, so.parent, sn.parent)
        place = (lambda s: lambda r: {"prim": s.path, "joint": s.joints[m.new[r]]})(sn)
        eye = np.eye(4)
        poses = [("bind", None, so.bind[None], sn.bind[None], eye[None], eye[None]),
                 ("rest", base, so.rest[None], sn.rest[None], old.world_at(base, [so.row]), new.world_at(base, [sn.row]))]
        times = sorted(set(so.poses) | set(sn.poses))
        if times:
            poses.append(("animation", times, np.stack([so.pose(t) for t in times]), np.stack([sn.pose(t) for t in times]),
                          np.concatenate([old.world_at(t, [so.row]) for t in times]),
                          np.concatenate([new.world_at(t, [sn.row]) for t in times])))
        for pose, time, skel_old, skel_new, outer_old, outer_new in poses:
            frames = _JointFrames(m, tree, skel_old, skel_new, outer_old, outer_new, so.parent, sn.parent)
            own = own_changes(frames.old, frames.new, frames.old_parents, frames.new_parents, frames.same_parent,
                              frames.tree, tol)
            at = (lambda r, time=time: {"time": time[r // len(m.old)]}) if isinstance(time, list) else (
                lambda r, time=time: {"time": time})
            found.add_own(own, frames.old, frames.new,
                          lambda r, pose=pose, at=at: {**place(r % len(m.old)), **at(r), "pose": pose}, None)
        for kind, s, mask in (("added", sn, m.added()), ("removed", so, m.removed())):
            rows, counts = _topmost(s.parent, mask)
            found.add_appeared(kind, rows, counts, s.rest[rows], lambda r, s=s: {"prim": s.path, "joint": s.joints[r]})
    return total + sum(len(s.joints) for s in olds.values())


class _JointFrames:
    """The aligned joints of a skeleton in T poses at once, as one batch of T * M rows
    (row ``k * M + i``: pose ``k``, aligned joint ``i``): worlds ``skel @ outer`` (the
    skeleton-space matrices (T, J, 4, 4) times the skeleton's worlds (T, 4, 4)), the
    parent joints' worlds (``outer`` itself for a root) and the tree over the batch."""

    def __init__(self, m: _Matched, tree: _Tree, skel_old: np.ndarray, skel_new: np.ndarray, outer_old: np.ndarray,
                 outer_new: np.ndarray, parent_old: np.ndarray, parent_new: np.ndarray) -> None:
        count, poses = len(m.old), len(skel_old)
        self._m, self._sides = m, ((skel_old, outer_old, parent_old, m.old), (skel_new, outer_new, parent_new, m.new))
        self.old = (skel_old[:, m.old] @ outer_old[:, None]).reshape(-1, 4, 4)
        self.new = (skel_new[:, m.new] @ outer_new[:, None]).reshape(-1, 4, 4)
        offset = (np.arange(poses) * count)[:, None]
        self.tree = np.where(tree.tree >= 0, tree.tree + offset, -1).reshape(-1)
        self.same_parent = np.tile(tree.same_parent, poses)

    def _parents(self, side: int, rows: np.ndarray) -> np.ndarray:
        skel, outer, parent, joints = self._sides[side]
        pose, joint = np.divmod(rows, max(len(self._m.old), 1))
        up = parent[joints[joint]]
        out = outer[pose].copy()
        has = up >= 0
        out[has] = skel[pose[has], up[has]] @ outer[pose[has]]
        return out

    def old_parents(self, rows: np.ndarray) -> np.ndarray:
        return self._parents(0, rows)

    def new_parents(self, rows: np.ndarray) -> np.ndarray:
        return self._parents(1, rows)


def _instancer_changes(old: Side, new: Side, base: float | None, tol: Tolerances, found: _Found) -> int:
    """Instance changes of the PointInstancers of both versions (matched by path);
    returns the instances compared at the first time."""
    olds = {i.path: i for i in old.instancers}
    total = 0
    for inn in new.instancers:
        ino = olds.pop(inn.path, None)
        if ino is None:
            total += len(inn.at(base)[0])
            continue
        times = sorted(t for t in set(ino.local) | set(inn.local) if t is not None and t != base)
        for time in [base, *times]:
            (ko, lo), (kn, ln) = ino.at(time), inn.at(time)
            if not (ino.by_id and inn.by_id):
                ko, kn = np.arange(len(ko)), np.arange(len(kn))
            m = _match(ko, kn)
            if time is base:
                total += len(kn) + len(ko) - len(m.old)
            wo, wn = old.world_at(time, [ino.row])[0], new.world_at(time, [inn.row])[0]
            old_w, new_w = lo[m.old] @ wo, ln[m.new] @ wn
            count = len(m.old)
            own = own_changes(old_w, new_w, lambda r, w=wo: np.broadcast_to(w, (len(r), 4, 4)),
                              lambda r, w=wn: np.broadcast_to(w, (len(r), 4, 4)), np.ones(count, dtype=bool),
                              np.full(count, -1, dtype=np.int64), tol)
            found.add_own(own, old_w, new_w, lambda r, kn=kn, m=m: {"prim": inn.path, "instance": int(kn[m.new[r]])}, time)
            for kind, keys, local, world, mask in (("added", kn, ln, wn, m.added()), ("removed", ko, lo, wo, m.removed())):
                rows = np.flatnonzero(mask)
                found.add_appeared(kind, rows, np.zeros(len(rows), dtype=np.int64), local[rows] @ world,
                                   lambda r, keys=keys: {"prim": inn.path, "instance": int(keys[r])}, time)
    return total + sum(len(i.at(base)[0]) for i in olds.values())


def _restacked(old: Side, new: Side, m: _Matched, moved: set[str]) -> list[Restacked]:
    old_orders = np.asarray(old.orders, dtype=object)[m.old] if len(m.old) else np.zeros(0, dtype=object)
    new_orders = np.asarray(new.orders, dtype=object)[m.new] if len(m.new) else np.zeros(0, dtype=object)
    rows = np.flatnonzero(old_orders != new_orders)
    out = []
    for k in rows.tolist():
        prim = new.paths[m.new[k]]
        a, b = old_orders[k], new_orders[k]
        out.append(Restacked(prim=prim, old_ops=a.split(", ") if a is not None else None,
                             new_ops=b.split(", ") if b is not None else None, moved=prim in moved))
    return out
