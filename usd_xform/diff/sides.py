"""One version of an asset, read for a diff: its world transforms as arrays that pickle.

:func:`read_side` runs where the file is opened (an isolated worker of the CLI, or the
service's worker) and returns a :class:`Side`: no usd-core object, only paths and
float64 ``(..., 4, 4)`` row-vector matrices (``world = local @ parent_world``), so
that the comparison (:mod:`usd_xform.diff.engine`) runs in the calling process on
both versions' arrays.

What is read, with the check's batched readers (:func:`usd_xform.read.read_stage`,
:func:`usd_xform.read.read_skeletons`, :func:`usd_xform.read.read_instancers`):

* every Xformable prim (instance proxies included): path, parent row, reset, local
  and world at the default time, its ``xformOpOrder`` (read in the same pass as the
  locals), and at each evaluated time the worlds of the rows an animation can move
  (:attr:`usd_xform.read.StageXforms.affected`; the other rows keep their default
  world at every time);
* every Skeleton: joints, parent joints, ``bindTransforms`` (world space, as UsdSkel
  defines them), the rest pose in skeleton space and, at each evaluated time of an
  animated skeleton, the posed skeleton-space matrices (the reader's own at the
  animation's sample times, ``UsdSkel.SkeletonQuery.ComputeJointSkelTransforms``
  between them);
* every PointInstancer: per time its instances' keys (``ids`` where authored, else the
  index) and transforms in the instancer's space
  (``ComputeInstanceTransformsAtTime(..., ExcludeProtoXform)``: batched in usd-core).

The evaluated times are the side's own sample times (xform ops, skeleton animations,
instancer arrays), plus the ``extra`` times asked for (the other side's, which this
side's animation may hold or interpolate at), or exactly ``times`` when given.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pxr import Usd, UsdGeom, UsdSkel, Vt

from usd_xform.read import open_stage, read_instancers, read_skeletons, read_stage
from usd_xform.read.opening import captured_diagnostics, token_strings
from usd_xform.xmath import worlds_from_locals

__all__ = ["InstancerSide", "NULL_FILE", "Side", "SkeletonSide", "read_side"]

#: The file git passes for the missing side of an added or deleted file: an empty side.
NULL_FILE = "/dev/null"

_DEFAULT = Usd.TimeCode.Default()


@dataclass
class SkeletonSide:
    """One Skeleton of a side.

    Attributes
    ----------
    path : str
    row : int
        The skeleton prim's row in :attr:`Side.paths` (its world is the joints' parent).
    joints : list of str
    parent : ndarray, shape (J,) int64
        Parent joint, -1 for a root.
    bind : ndarray, shape (J, 4, 4)
        ``bindTransforms`` (world space).
    rest : ndarray, shape (J, 4, 4)
        The rest pose in skeleton space.
    poses : dict of float to ndarray (J, 4, 4)
        Posed skeleton-space matrices per evaluated time (empty without an animation).
    """

    path: str
    row: int
    joints: list[str]
    parent: np.ndarray
    bind: np.ndarray
    rest: np.ndarray
    poses: dict[float, np.ndarray] = field(default_factory=dict)

    def pose(self, time: float) -> np.ndarray:
        """Skeleton-space joint matrices at ``time``: the animation's, else the rest pose."""
        return self.poses.get(time, self.rest)


@dataclass
class InstancerSide:
    """One PointInstancer of a side.

    Attributes
    ----------
    path : str
    row : int
        The instancer prim's row in :attr:`Side.paths`.
    by_id : bool
        ``ids`` is authored: instances are matched by id, else by index.
    animated : bool
        A per-instance array has time samples.
    keys, local : dict of (float or None) to ndarray
        Per time (None: the default time) the instances' keys (K,) int64 and transforms
        in the instancer's space (K, 4, 4).
    """

    path: str
    row: int
    by_id: bool
    animated: bool
    keys: dict[float | None, np.ndarray] = field(default_factory=dict)
    local: dict[float | None, np.ndarray] = field(default_factory=dict)

    def at(self, time: float | None) -> tuple[np.ndarray, np.ndarray]:
        """``(keys, local)`` at ``time`` (the default time's where the arrays are static)."""
        key = time if self.animated and time in self.local else None
        return self.keys.get(key, _NO_KEYS), self.local.get(key, _NO_MATRICES)


_NO_KEYS = np.zeros(0, dtype=np.int64)
_NO_MATRICES = np.zeros((0, 4, 4))


@dataclass
class Side:
    """One version of an asset (see the module docstring).

    Attributes
    ----------
    file : str
    paths : list of str
        Every Xformable, parents before children.
    parent : ndarray, shape (N,) int64
        Nearest Xformable ancestor's row, -1 for none.
    resets : ndarray, shape (N,) bool
        ``!resetXformStack!``: the world is the local.
    world : ndarray, shape (N, 4, 4)
        Worlds at the default time (at the one time asked for with ``times=[T]``).
    orders : list of (str or None)
        Each prim's ``xformOpOrder`` tokens joined by ", " (None where not authored;
        a token holding ", " itself reads as two, which a comparison does not mind).
    own_times : ndarray, shape (T,)
        The side's own sample times (xform ops, skeleton animations, instancer arrays).
    times : ndarray, shape (E,)
        The times evaluated (``timed`` holds their worlds).
    affected : ndarray, shape (B,) int64
        Rows an animation may move (sorted).
    timed : dict of float to ndarray (B, 4, 4)
        The ``affected`` rows' worlds per evaluated time.
    skeletons, instancers : lists of SkeletonSide, InstancerSide
    """

    file: str
    paths: list[str]
    parent: np.ndarray
    resets: np.ndarray
    world: np.ndarray
    orders: list[str | None]
    own_times: np.ndarray
    times: np.ndarray
    affected: np.ndarray
    timed: dict[float, np.ndarray]
    skeletons: list[SkeletonSide]
    instancers: list[InstancerSide]

    @classmethod
    def empty(cls, file: str) -> Side:
        """A side with nothing on it (git's ``/dev/null`` for an added or deleted file)."""
        none = np.zeros(0)
        return cls(file, [], np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool), np.zeros((0, 4, 4)), [], none, none,
                   np.zeros(0, dtype=np.int64), {}, [], [])

    @property
    def animated(self) -> bool:
        """Something on this side has time samples."""
        return bool(len(self.own_times))

    def world_at(self, time: float | None, rows: np.ndarray) -> np.ndarray:
        """Worlds of ``rows`` (K,) at ``time`` (None: the default time), shape (K, 4, 4), a
        new array.  ``time`` must be None or one of :attr:`times`."""
        out = self.world[rows]
        if time is None or not len(self.affected):
            return out
        slot = np.searchsorted(self.affected, rows)
        slot = np.minimum(slot, len(self.affected) - 1)
        hit = self.affected[slot] == rows
        out[hit] = self.timed[time][slot[hit]]
        return out

    def affected_mask(self) -> np.ndarray:
        """:attr:`affected` as a (N,) bool mask."""
        mask = np.zeros(len(self.paths), dtype=bool)
        mask[self.affected] = True
        return mask


def read_side(file: str, times: list[float] | None = None, extra: list[float] = ()) -> Side:
    """Read ``file`` for a diff (see the module docstring).

    Parameters
    ----------
    file : str
        A USD file, or :data:`NULL_FILE` for an empty side.
    times : list of float, optional
        Evaluate exactly these times (``--time T``); the worlds of :attr:`Side.world` are
        then at ``times[0]``.  Default: the default time and the side's own sample times.
    extra : list of float
        More times to evaluate (the other side's sample times).

    Raises
    ------
    InputError
        The file is missing, not USD, or does not open.
    """
    if file == NULL_FILE:
        return Side.empty(file)
    stage = open_stage(file)
    xforms = read_stage(stage, samples=True, extra=_op_orders)
    orders = [order for part in xforms.extra_parts for order in part]
    skeletons = read_skeletons(stage, xforms.skeleton_prims)
    instancers = read_instancers(stage, xforms.instancer_prims)
    own = np.unique(np.concatenate([
        xforms.times, *(s.animation.times for s in skeletons if s.animation is not None),
        *(t for inst in instancers for t in inst.array_times.values()), np.zeros(0)]))
    evaluated = np.asarray(sorted(set(times)), dtype=np.float64) if times is not None else np.union1d(own, extra)
    affected = np.arange(len(xforms)) if times is not None else xforms.affected
    timed = {t: xforms.world_of(affected, t) for t in evaluated.tolist()}
    world = xforms.world(None) if times is None else timed[evaluated[0]]
    wanted = {s.path for s in skeletons} | {i.path for i in instancers}
    rows = {path: i for i, path in enumerate(xforms.paths) if path in wanted} if wanted else {}
    return Side(
        file=file, paths=xforms.paths, parent=xforms.parent_index, resets=xforms.resets, world=np.asarray(world),
        orders=orders, own_times=own, times=evaluated, affected=affected, timed=timed,
        skeletons=[_skeleton_side(stage, s, rows[s.path], evaluated) for s in skeletons],
        instancers=[_instancer_side(i, rows[i.path], evaluated, times is not None) for i in instancers],
    )


def _op_orders(prims: list[Usd.Prim], start: int, stop: int) -> list[str | None]:
    """The ``xformOpOrder`` of ``prims[start:stop]`` as text (an ``extra`` pass of
    :func:`usd_xform.read.read_stage`, in the process reading the range)."""
    orders = []
    with captured_diagnostics():
        for prim in prims[start:stop]:
            value = prim.GetAttribute("xformOpOrder").Get()
            try:
                orders.append(str(value)[1:-1] if isinstance(value, Vt.TokenArray) else None)  # "[a, b]": one call
            except UnicodeDecodeError:  # a corrupt file's token that is not UTF-8
                orders.append(", ".join(token_strings(value)))
    return orders


def _skeleton_side(stage: Usd.Stage, skeleton, row: int, times: np.ndarray) -> SkeletonSide:
    anim = skeleton.animation
    poses: dict[float, np.ndarray] = {}
    if anim is not None and len(anim.times):
        sampled = set(anim.times.tolist())
        query = None
        for t in times.tolist():
            if t in sampled:
                poses[t] = skeleton.joint_skel_transforms(t)
                continue
            if query is None:
                query = UsdSkel.Cache().GetSkelQuery(UsdSkel.Skeleton(skeleton.prim))
            poses[t] = np.asarray(query.ComputeJointSkelTransforms(Usd.TimeCode(t)), dtype=np.float64).reshape(-1, 4, 4)
    return SkeletonSide(
        path=skeleton.path, row=row, joints=list(skeleton.joints), parent=np.asarray(skeleton.parent_index),
        bind=np.asarray(skeleton.bind, dtype=np.float64), rest=worlds_from_locals(skeleton.rest, skeleton.parent_index),
        poses=poses,
    )


def _instancer_side(inst, row: int, times: np.ndarray, exact: bool) -> InstancerSide:
    animated = any(len(t) for t in inst.array_times.values())
    instancer = UsdGeom.PointInstancer(inst.prim)
    by_id = "ids" in inst.array_times
    side = InstancerSide(path=inst.path, row=row, by_id=by_id, animated=animated or exact)
    codes: list[float | None] = [] if exact else [None]
    if animated or exact:
        codes += times.tolist()
    with captured_diagnostics():
        for t in codes:
            code = _DEFAULT if t is None else Usd.TimeCode(t)
            local = np.asarray(instancer.ComputeInstanceTransformsAtTime(
                code, code, UsdGeom.PointInstancer.ExcludeProtoXform), dtype=np.float64).reshape(-1, 4, 4)
            ids = instancer.GetIdsAttr().Get(code) if by_id else None
            keys = np.asarray(ids, dtype=np.int64) if ids is not None and len(ids) == len(local) else np.arange(len(local))
            side.keys[t], side.local[t] = keys, local
    return side
