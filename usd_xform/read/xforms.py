"""Every Xformable of a stage as numpy arrays: parents, resets, locals and worlds.

:func:`read_stage` walks the stage once (instance proxies included, parents before
children) and reads each prim's local matrix at the default time with one usd-core
call; worlds are then numpy (:func:`usd_xform.xmath.worlds_from_locals`).  What most
passes do not need is read on demand and kept: the prims whose ops carry time samples
(found once, on the first ``sample_times`` or ``local(time)``; only they are re-read at
other times), op stacks (:attr:`StageXforms.stacks`) and raw op values
(:meth:`StageXforms.op_values`).

Row ``i`` of every array is prim ``paths[i]``; ``parent_index[i] < i`` always.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from functools import partial
from itertools import compress
from operator import attrgetter, methodcaller
from typing import Any, NamedTuple, TypeVar, overload

import numpy as np
from pxr import Gf, Tf, Usd, UsdGeom, UsdSkel, Vt

from usd_xform.read.forked import map_ranges
from usd_xform.read.opening import captured_diagnostics
from usd_xform.read.opstack import OpInfo, OpStack, StackIssue, evaluate_stack, read_op_stack, sample_info
from usd_xform.xmath import worlds_from_locals

__all__ = ["OpValue", "OpValues", "StageXforms", "read_stage"]

T = TypeVar("T")

#: How many times' locals (and worlds) of the animated prims (and their descendants) a
#: StageXforms keeps besides the default time's, and how many bytes of them at most
#: (the newest is always kept).
_CACHED_TIMES = 64
_CACHED_BYTES = 256 << 20
#: Prims read per batch (bounds the Gf objects and XformCache queries alive at once).
_CHUNK = 4096

_IDENTITY = Gf.Matrix4d(1.0)
_NO_TIMES = np.zeros(0)
_NO_TIMES.flags.writeable = False


class OpValue(NamedTuple):
    """One authored value of one op: see :meth:`StageXforms.iter_op_values`."""

    prim_index: int
    op_index: int
    op: OpInfo
    time: float | None
    value: np.ndarray


@dataclass(frozen=True)
class OpValues:
    """Every authored value of one op type over a stage, one row per (op, time).

    Rows are ordered by prim, then op position, then time (the default value, if
    authored, first), so one op's samples are contiguous and in time order.

    Attributes
    ----------
    op_type : str
        ``orient``, ``transform``, ``rotateXYZ``, ...
    prim_index : ndarray, shape (K,) int64
        Row of the prim in :class:`StageXforms`.
    op_index : ndarray, shape (K,) int64
        Position of the op in ``stacks[prim_index].ops``.
    time : ndarray, shape (K,) float64
        The sample's time code; NaN for the default value.
    values : ndarray, shape (K,) + value shape, float64
        As authored, converted to float64: (K,) single-axis ops, (K, 3) vectors and
        euler angles (degrees, packed x, y, z), (K, 4) quaternions ``(w, x, y, z)``
        (not normalized), (K, 4, 4) matrices.
    """

    op_type: str
    prim_index: np.ndarray
    op_index: np.ndarray
    time: np.ndarray
    values: np.ndarray

    def __len__(self) -> int:
        return len(self.prim_index)


class _Stacks(Sequence):
    """``stacks[i]``: the OpStack of prim ``i``, read on first access and kept."""

    def __init__(self, prims: list[Usd.Prim]):
        self._prims = prims
        self._stacks: list[OpStack | None] = [None] * len(prims)

    def __len__(self) -> int:
        return len(self._prims)

    @overload
    def __getitem__(self, i: int) -> OpStack: ...
    @overload
    def __getitem__(self, i: slice) -> list[OpStack]: ...
    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        stack = self._stacks[i]
        if stack is None:
            stack = self._stacks[i] = read_op_stack(self._prims[i])
        return stack


@dataclass(eq=False)
class StageXforms:
    """The Xformables of a stage (see :func:`read_stage`).

    Attributes
    ----------
    stage : Usd.Stage
    prims : list of Usd.Prim
        Every Xformable (instance proxies included), parents before children.
    paths : list of str
        Their paths.
    parent_index : ndarray, shape (N,) int64
        Row of the nearest Xformable ancestor; -1 for none.  Non-Xformable prims in
        between (Scope, untyped) are transparent, as in ``UsdGeom.XformCache``.
    resets : ndarray, shape (N,) bool
        ``!resetXformStack!``: the prim's world is its local.
    stacks : Sequence of OpStack
        ``stacks[i]`` is prim ``i``'s op stack, read on first access.
    skeleton_prims : list of Usd.Prim
        The ``UsdSkel.Skeleton`` prims among ``prims`` (for
        :func:`usd_xform.read.read_skeletons`), in stage order.
    instancer_prims : list of Usd.Prim
        The ``UsdGeom.PointInstancer`` prims among ``prims`` (for
        :func:`usd_xform.read.read_instancers`), in stage order.
    skel_root_prims : list of Usd.Prim
        The ``UsdSkel.Root`` prims among ``prims`` (for
        :func:`usd_xform.read.read_geom_binds`), in stage order.
    shape_rows : ndarray, shape (S,) int64
        The rows of the gprims whose shape has a symmetry (:data:`SYMMETRIC_SHAPES`:
        what :mod:`usd_xform.mirror.shapes` reads), ascending.
    jobs : int
        Processes the per-prim passes use (:meth:`map_ranges`).
    extra_parts : list or None
        What ``read_stage(extra=...)`` returned per range, in row order.
    clip_prims : list of Usd.Prim or None
        With ``read_stage(clips=True)``: every prim of the stage (not only Xformables;
        instance proxies included) that authors value clips, in stage order.
    custom_data_prims : list of Usd.Prim or None
        With ``read_stage(custom_data=KEY)``: every prim of the stage (not only
        Xformables; instance proxies included) whose composed customData has the key
        path ``KEY``, in stage order.
    """

    stage: Usd.Stage
    prims: list[Usd.Prim]
    paths: list[str]
    parent_index: np.ndarray
    resets: np.ndarray
    stacks: Sequence[OpStack]
    skeleton_prims: list[Usd.Prim]
    _default_local: np.ndarray = field(repr=False)
    _failed: np.ndarray = field(repr=False)
    instancer_prims: list[Usd.Prim] = field(default_factory=list)
    skel_root_prims: list[Usd.Prim] = field(default_factory=list)
    shape_rows: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    jobs: int = 1
    extra_parts: list | None = None
    clip_prims: list[Usd.Prim] | None = None
    custom_data_prims: list[Usd.Prim] | None = None
    _sample_times: list[np.ndarray] | None = field(default=None, repr=False)
    _default_authored: np.ndarray | None = field(default=None, repr=False)
    _animated: np.ndarray | None = field(default=None, repr=False)
    _times: np.ndarray | None = field(default=None, repr=False)
    _locals: OrderedDict = field(default_factory=OrderedDict, repr=False)
    _worlds: OrderedDict = field(default_factory=OrderedDict, repr=False)
    _index: dict[str, int] | None = field(default=None, repr=False)
    _op_values: dict[str, OpValues] | None = field(default=None, repr=False)
    _animated_cache: UsdGeom.XformCache | None = field(default=None, repr=False)
    _affected: np.ndarray | None = field(default=None, repr=False)
    _default_world: np.ndarray | None = field(default=None, repr=False)

    @property
    def sample_times(self) -> list[np.ndarray]:
        """Per prim, the sorted union of its ops' authored time samples, each shape
        (T_i,) float64; empty for a static prim.  Found on first access (one
        ``UsdGeom.Xformable.GetTimeSamples`` per prim, value clips included; skipped
        entirely when no layer of the stage holds any time sample).  Ops animated
        only by a spline (``Ts``, usd-core >= 25.5) on a stage without any time
        sample are not found: their prims are read as static."""
        if self._sample_times is None:
            self._discover_samples()
        return self._sample_times

    @property
    def default_authored(self) -> np.ndarray:
        """Shape (N,) bool.  False where an op has time samples but no default value:
        usd-core evaluates that op as identity at the default time, so the default-time
        local is a matrix nobody authored and should not be reported or rewritten."""
        if self._default_authored is None:
            self._discover_samples()
        return self._default_authored

    def _discover_samples(self) -> None:
        found = _Samples.joined([])
        if _stage_has_time_samples(self.stage):
            failed, prims = self._failed, self.prims
            found = _Samples.joined(self.map_ranges(
                lambda start, stop: _samples_of(prims, failed[start:stop].tolist(), start, stop)))
        self._set_samples(found)

    def _set_samples(self, found: _Samples) -> None:
        """Keep the sample times :func:`_samples_of` found (rows in order)."""
        n = len(self.prims)
        times = [_NO_TIMES] * n
        authored = np.ones(n, dtype=bool)
        own = np.split(found.times, np.cumsum(found.counts)[:-1]) if len(found.rows) else []
        for i, row_times in zip(found.rows.tolist(), own):
            times[i] = row_times
        authored[found.rows] = found.default
        self._sample_times, self._default_authored = times, authored
        self._animated = found.rows
        self._times = np.unique(found.times)
        self._animated.flags.writeable = self._times.flags.writeable = False

    def map_ranges(self, read: Callable[[int, int], T]) -> list[T]:
        """``read(start, stop)`` over ranges of the rows, split over :attr:`jobs`
        processes (:func:`usd_xform.read.forked.map_ranges`); results in row order."""
        return map_ranges(read, len(self.prims), self.jobs)

    def __len__(self) -> int:
        return len(self.paths)

    def index(self, path: str) -> int:
        """Row of the prim at ``path``; raises KeyError if it is not an Xformable here."""
        if self._index is None:  # built on first use
            self._index = dict(zip(self.paths, range(len(self.paths))))
        return self._index[path]

    @property
    def animated(self) -> np.ndarray:
        """Rows of the prims with time samples, shape (A,) int64."""
        if self._animated is None:
            self._discover_samples()
        return self._animated

    @property
    def times(self) -> np.ndarray:
        """Sorted union of every prim's sample times, shape (T,) float64."""
        if self._times is None:
            self._discover_samples()
        return self._times

    @property
    def stack_issues(self) -> list[StackIssue]:
        """Every malformed xformOpOrder entry of the stage, in prim order (reads all stacks)."""
        return [issue for stack in self.stacks for issue in stack.issues]

    def local(self, time: float | None = None) -> np.ndarray:
        """Local matrices at ``time`` (None = default), shape (N, 4, 4) float64, read-only.

        Only the prims with time samples are re-read for a time other than the default;
        the others keep their default-time matrix (which is their value at every time).
        Only those rows are kept per time: each call for another time builds a new array.
        """
        if time is None:
            return self._default_local
        return _with_rows(self._default_local, self.animated, self._animated_locals(float(time)))

    def local_of(self, rows: np.ndarray, time: float | None = None) -> np.ndarray:
        """``local(time)[rows]`` without building the whole (N, 4, 4) array: shape
        (len(rows), 4, 4), a new array."""
        if time is None or not len(self.animated):
            return self._default_local[rows]
        return _rows_of(self._default_local, rows, self.animated, self._animated_locals(float(time)))

    def _animated_locals(self, time: float) -> np.ndarray:
        """Locals of the :attr:`animated` rows at ``time``, shape (A, 4, 4) (kept)."""
        cached = self._locals.get(time)
        if cached is None:
            rows = self.animated
            cached = self._read_animated(rows, time) if len(rows) else np.zeros((0, 4, 4))
            _remember(self._locals, time, cached)
        else:
            self._locals.move_to_end(time)
        return cached

    @property
    def affected(self) -> np.ndarray:
        """Rows whose world may differ from the default time's at another time: the
        :attr:`animated` prims and their descendants up to a reset, sorted (A,) int64."""
        return self._affected_rows()

    def _affected_rows(self) -> np.ndarray:
        """Rows of the animated prims and their descendants up to a reset, sorted."""
        if self._affected is None:
            affected = np.zeros(len(self), dtype=bool)
            affected[self.animated] = True
            for i, parent in enumerate(self.parent_index.tolist()):  # parents come first
                if parent >= 0 and not self.resets[i] and affected[parent]:
                    affected[i] = True
            self._affected = np.flatnonzero(affected)
        return self._affected

    def _affected_worlds(self, time: float) -> np.ndarray:
        """Worlds of the :meth:`_affected_rows` at ``time``, shape (B, 4, 4) (kept): the
        default-time worlds of their static ancestors times their locals at ``time``."""
        cached = self._worlds.get(time)
        if cached is not None:
            self._worlds.move_to_end(time)
            return cached
        base = self.world(None)
        rows = self._affected_rows()
        position = np.full(len(self), -1, dtype=np.int64)
        position[rows] = np.arange(len(rows))
        parent = self.parent_index[rows]
        sub_parent = np.where(parent >= 0, position[parent], -1)
        local = self._default_local[rows]  # a copy
        local[position[self.animated]] = self._animated_locals(time)
        static_parent = (parent >= 0) & (sub_parent < 0) & ~self.resets[rows]
        with np.errstate(invalid="ignore", over="ignore"):  # NaN/Inf locals propagate, silently
            local[static_parent] = local[static_parent] @ base[parent[static_parent]]
        cached = worlds_from_locals(local, sub_parent, self.resets[rows])
        _remember(self._worlds, time, cached)
        return cached

    def _read_animated(self, rows: np.ndarray, time: float) -> np.ndarray:
        """usd-core's local matrices of prims ``rows`` at ``time``, shape (len(rows), 4, 4).

        One XformCache serves every time (its per-prim queries survive ``SetTime``).
        Where usd-core refuses (an op attribute of an unknown op type raises a Tf
        error), the stack is evaluated in numpy from the ops usd-core would use.
        """
        if self._animated_cache is None:
            self._animated_cache = UsdGeom.XformCache()
        cache = self._animated_cache
        cache.SetTime(Usd.TimeCode(time))
        matrices = []
        fallback = []
        with captured_diagnostics():
            for k, i in enumerate(rows.tolist()):
                if not self._failed[i]:
                    try:
                        matrices.append(cache.GetLocalTransformation(self.prims[i])[0])
                        continue
                    except Tf.ErrorException:
                        pass
                matrices.append(_IDENTITY)
                fallback.append((k, i))
        local = np.asarray(Vt.Matrix4dArray(matrices)).reshape(len(rows), 4, 4).copy()
        for k, i in fallback:
            local[k] = evaluate_stack(self.stacks[i], time)
        return local

    def world(self, time: float | None = None) -> np.ndarray:
        """World matrices at ``time`` (None = default), shape (N, 4, 4) float64, read-only:
        ``world[i] = local[i] @ world[parent_index[i]]``, or ``local[i]`` at a reset or root.
        For another time than the default, only the animated prims and their descendants
        are recomputed (and kept); each call builds a new array."""
        if self._default_world is None:
            self._default_world = worlds_from_locals(self._default_local, self.parent_index, self.resets)
            self._default_world.flags.writeable = False
        if time is None or not len(self.animated):
            return self._default_world
        return _with_rows(self._default_world, self._affected_rows(), self._affected_worlds(float(time)))

    def world_of(self, rows: np.ndarray, time: float | None = None) -> np.ndarray:
        """``world(time)[rows]`` without building the whole (N, 4, 4) array: shape
        (len(rows), 4, 4), a new array."""
        base = self.world(None)
        if time is None or not len(self.animated):
            return base[rows]
        return _rows_of(base, rows, self._affected_rows(), self._affected_worlds(float(time)))

    def iter_op_values(self, samples: bool = True) -> Iterator[OpValue]:
        """Every authored op value: for each prim, each op, its default value (if
        authored; ``time`` None) and then, with ``samples``, each time sample in order.

        Values are float64 arrays as in :class:`OpValues`.
        """
        for i in range(len(self.prims)):
            for k, op in enumerate(self.stacks[i].ops):
                default = op.value(None)
                if default is not None:
                    yield OpValue(i, k, op, None, default)
                if samples:
                    for t in op.time_samples():
                        value = op.value(t)
                        if value is not None:
                            yield OpValue(i, k, op, t, value)

    def op_values(self, op_type: str) -> OpValues:
        """All authored values (default and samples) of ops of one type, batched.

        Parameters
        ----------
        op_type : str
            A USD op type name (``orient``, ``transform``, ``rotateZXY``, ...).

        Returns
        -------
        OpValues
            Possibly empty (K = 0, values of shape (0,)).  The first call reads every
            op of the stage once for all types; later calls are free.
        """
        if self._op_values is None:
            self._op_values = _gather(self.iter_op_values())
        found = self._op_values.get(op_type)
        if found is None:
            empty = np.zeros(0, dtype=np.int64)
            found = OpValues(op_type, empty, empty, np.zeros(0), np.zeros(0))
        return found


def _remember(cache: OrderedDict, key: float, value: np.ndarray) -> None:
    """Keep ``value`` for ``key``; forget the least recently used times beyond the
    :data:`_CACHED_TIMES` / :data:`_CACHED_BYTES` budget (the newest is always kept)."""
    cache[key] = value
    held = sum(v.nbytes for v in cache.values())
    while len(cache) > 1 and (len(cache) > _CACHED_TIMES or held > _CACHED_BYTES):
        held -= cache.popitem(last=False)[1].nbytes


def _with_rows(base: np.ndarray, rows: np.ndarray, values: np.ndarray) -> np.ndarray:
    """A read-only copy of ``base`` with ``values`` in ``rows``."""
    out = base.copy()
    out[rows] = values
    out.flags.writeable = False
    return out


def _rows_of(base: np.ndarray, rows: np.ndarray, changed: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``base[rows]`` with, where a row is among the sorted ``changed`` rows, its row of
    ``values`` (``values[k]`` belongs to ``changed[k]``) instead."""
    out = base[rows]
    if len(changed) and len(rows):
        position = np.minimum(np.searchsorted(changed, rows), len(changed) - 1)
        hit = changed[position] == rows
        out[hit] = values[position[hit]]
    return out


def _gather(values: Iterator[OpValue]) -> dict[str, OpValues]:
    rows: dict[str, list[OpValue]] = {}
    for row in values:
        rows.setdefault(row.op.op_type, []).append(row)
    return {
        op_type: OpValues(
            op_type,
            np.array([r.prim_index for r in found], dtype=np.int64),
            np.array([r.op_index for r in found], dtype=np.int64),
            np.array([np.nan if r.time is None else r.time for r in found], dtype=np.float64),
            np.stack([r.value for r in found]),
        )
        for op_type, found in rows.items()
    }


def _stage_has_time_samples(stage: Usd.Stage) -> bool:
    return any(layer.ListAllTimeSamples() for layer in stage.GetUsedLayers())


#: The schemas :func:`_xformables` sorts prims by: Xformable first, then the kinds
#: among Xformables that have their own readers.
_SCHEMAS = (UsdGeom.Xformable, UsdSkel.Skeleton, UsdGeom.PointInstancer, UsdSkel.Root)

#: The gprim types whose shape has a symmetry (a rotation that draws the same shape),
#: whose rows :func:`_xformables` keeps (:attr:`StageXforms.shape_rows`).
SYMMETRIC_SHAPES = frozenset({"Sphere", "Capsule", "Capsule_1", "Cylinder", "Cylinder_1", "Cone", "Cube"})

#: Type name -> per schema of :data:`_SCHEMAS`, whether the type is one, then whether it
#: is one of :data:`SYMMETRIC_SHAPES`; None: ask each prim (a type unknown to the schema
#: registry may still be one through the layer's ``fallbackPrimTypes``).
_KINDS: dict[str, tuple[bool, ...] | None] = {"": (False,) * (len(_SCHEMAS) + 1)}


def _kind_of(type_name: str) -> tuple[bool, ...] | None:
    kind = _KINDS.get(type_name, _KINDS)
    if kind is _KINDS:
        schema = Usd.SchemaRegistry.GetTypeFromName(type_name)
        kind = _KINDS[type_name] = None if schema.isUnknown else (
            *(schema.IsA(s) for s in _SCHEMAS), type_name in SYMMETRIC_SHAPES)
    return kind


@dataclass
class _Traversal:
    """The Xformables of a stage in traversal order, and the Skeletons, PointInstancers
    and SkelRoots among them, and the rows of the symmetric shapes; with ``others``, the
    other prims (the pseudo-root included), each with how many Xformables come before it
    (``other_after``)."""

    xformables: list[Usd.Prim] = field(default_factory=list)
    skeletons: list[Usd.Prim] = field(default_factory=list)
    instancers: list[Usd.Prim] = field(default_factory=list)
    skel_roots: list[Usd.Prim] = field(default_factory=list)
    shape_rows: list[int] = field(default_factory=list)
    others: list[Usd.Prim] = field(default_factory=list)
    other_after: list[int] = field(default_factory=list)


def _xformables(stage: Usd.Stage, others: bool = False) -> _Traversal:
    """One pass over ``stage`` (instance proxies included): one usd-core call per prim
    (its type name), as ``Usd.Prim.IsA`` decides from it.  ``others``: keep the other
    prims too."""
    found = _Traversal()
    kinds = (found.skeletons, found.instancers, found.skel_roots)
    xformables = found.xformables
    known = _KINDS.get
    for prim in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()):
        type_name = prim.GetTypeName()
        kind = known(type_name, _KINDS)  # (a function call per prim costs as much as the lookup)
        if kind is _KINDS:
            kind = _kind_of(type_name)
        if kind is None:
            kind = (*(prim.IsA(s) for s in _SCHEMAS), False)
        if kind[0]:
            xformables.append(prim)
            if kind[1] or kind[2] or kind[3]:
                for into, flag in zip(kinds, kind[1:4]):
                    if flag:
                        into.append(prim)
            elif kind[4]:
                found.shape_rows.append(len(xformables) - 1)
        elif others:
            found.others.append(prim)
            found.other_after.append(len(xformables))
    return found


class _Samples(NamedTuple):
    """The time-sampled rows of a range, as arrays: ``rows`` (A,) int64 in order, their
    sample times concatenated ``times`` (sum of ``counts``,) float64 with ``counts``
    (A,) int64 per row, and ``default`` (A,) bool (every animated op also has a default
    value)."""

    rows: np.ndarray
    counts: np.ndarray
    times: np.ndarray
    default: np.ndarray

    @staticmethod
    def joined(parts: Sequence[_Samples]) -> _Samples:
        return _Samples(*(np.concatenate([np.zeros(0, dtype=dtype), *(p[k] for p in parts)])
                          for k, dtype in enumerate((np.int64, np.int64, np.float64, bool))))


def _samples_of(prims: list[Usd.Prim], refused: Sequence[bool], start: int, stop: int) -> _Samples:
    """The rows ``start:stop`` whose ops have time samples (or spline knots);
    ``refused[i - start]`` is True where usd-core refused the stack of row ``i``, whose
    ops are then read as :func:`read_op_stack` finds them.  One
    ``UsdGeom.Xformable.GetTimeSamples`` per other prim."""
    rows, counts, times, default = [], [], [], []
    xformable = UsdGeom.Xformable
    with captured_diagnostics():
        asked = range(start, stop) if not any(refused) else [i for i in range(start, stop) if not refused[i - start]]
        sampled = compress(asked, map(xformable.GetTimeSamples, map(xformable, map(prims.__getitem__, asked))))
        for i in sorted([*sampled, *(i for i in range(start, stop) if refused[i - start])]):
            if refused[i - start]:  # usd-core refused the stack: the ops it would use
                attributes = [op.attribute for op in read_op_stack(prims[i]).ops]
            else:
                attributes = [op.GetAttr() for op in xformable(prims[i]).GetOrderedXformOps()]
            own, authored = sample_info(attributes)
            if len(own):
                rows.append(i)
                counts.append(len(own))
                times.append(own)
                default.append(authored)
    return _Samples(np.array(rows, dtype=np.int64), np.array(counts, dtype=np.int64),
                    np.concatenate([np.zeros(0), *times]), np.array(default, dtype=bool))


def read_stage(stage: Usd.Stage, times=None, jobs: int = 1, samples: bool = False,
               extra: Callable[[list[Usd.Prim], int, int], Any] | None = None, clips: bool = False,
               custom_data: str | None = None) -> StageXforms:
    """Read every Xformable of ``stage``: hierarchy, resets, sample times and locals.

    Parameters
    ----------
    stage : Usd.Stage
    times : iterable of float, optional
        Times whose locals to read now (they are otherwise read on the first
        ``local(time)``/``world(time)``).
    jobs : int, default 1
        Processes that read the prims (this one included; see
        :mod:`usd_xform.read.forked`), for this and the later per-prim passes.
    samples : bool, default False
        Find the prims' sample times now, in the same pass over the prims as their
        locals (they are otherwise found on first use of ``sample_times``).
    extra : callable, optional
        ``extra(prims, start, stop)``, run on every range of the same pass (in the
        process reading that range); its results, in row order, are
        :attr:`StageXforms.extra_parts`.  It must only read, and return what pickles cheaply.
    clips : bool, default False
        Find, in the same pass, every prim of the stage (Xformable or not, instance
        proxies included) that authors value clips: :attr:`StageXforms.clip_prims`.
    custom_data : str, optional
        A customData key path: find, in the same pass, every prim of the stage
        (Xformable or not, instance proxies included) whose composed customData has it
        (one ``HasCustomDataKey`` per prim): :attr:`StageXforms.custom_data_prims`.

    Returns
    -------
    StageXforms
        Agrees with ``UsdGeom.Xformable.GetLocalTransformation`` and
        ``UsdGeom.XformCache.GetLocalToWorldTransform`` at every time.
    """
    probes = [_has_clips] if clips else []
    if custom_data is not None:
        probes.append(methodcaller("HasCustomDataKey", custom_data))
    traversal = _xformables(stage, others=bool(probes))
    prims = traversal.xformables
    samples = samples and _stage_has_time_samples(stage)
    read = partial(_read_locals, prims, traversal.others if probes else None, samples, extra, probes)
    parts = map_ranges(read, len(prims), jobs)
    paths = [path for part in parts for path in part.paths]
    local, resets, failed = (np.concatenate([getattr(part, k) for part in parts]) for k in ("local", "resets", "failed"))
    stacks = _Stacks(prims)
    for i in np.flatnonzero(failed).tolist():  # usd-core refused: numpy from the ops it would use
        resets[i] = stacks[i].reset
        local[i] = evaluate_stack(stacks[i], None)
    local.flags.writeable = False
    xforms = StageXforms(
        stage=stage,
        prims=prims,
        paths=paths,
        parent_index=_parents(paths),
        resets=resets,
        stacks=stacks,
        skeleton_prims=traversal.skeletons,
        instancer_prims=traversal.instancers,
        skel_root_prims=traversal.skel_roots,
        shape_rows=np.array(traversal.shape_rows, dtype=np.int64),
        jobs=jobs,
        _default_local=local,
        _failed=failed,
        extra_parts=None if extra is None else [part.extra for part in parts],
        clip_prims=_probed_prims(traversal, [part.probed[0] for part in parts]) if clips else None,
        custom_data_prims=None if custom_data is None else _probed_prims(traversal, [part.probed[-1] for part in parts]),
    )
    if samples:
        xforms._set_samples(_Samples.joined([part.samples for part in parts]))
    for time in times or ():
        xforms.local(time)
    return xforms


def _parents(paths: list[str]) -> np.ndarray:
    """Per path (in depth-first order), the row of its nearest ancestor among ``paths``;
    -1 for none.  One walk: the ancestors among ``paths`` of the previous path are a chain,
    whose head holds those of the next one."""
    parents = np.empty(len(paths), dtype=np.int64)
    open_ancestors: list[tuple[str, int]] = []  # (path + "/", row), the outermost first
    for i, path in enumerate(paths):
        while open_ancestors and not path.startswith(open_ancestors[-1][0]):
            open_ancestors.pop()
        parents[i] = open_ancestors[-1][1] if open_ancestors else -1
        open_ancestors.append((path + "/", i))
    return parents


def _probed_prims(traversal: _Traversal, parts: list[tuple[list[int], list[int]]]) -> list[Usd.Prim]:
    """The prims one probe of :func:`_read_locals` accepted, in traversal order."""
    rows = [i for part in parts for i in part[0]]
    others = [k for part in parts for k in part[1]]
    keyed = [((i, 1, 0), traversal.xformables[i]) for i in rows]
    keyed += [((traversal.other_after[k], 0, k), traversal.others[k]) for k in others]
    return [prim for _, prim in sorted(keyed, key=lambda item: item[0])]


_path_string = attrgetter("pathString")
_has_clips = methodcaller("HasAuthoredMetadata", "clips")


class _Part(NamedTuple):
    """What :func:`_read_locals` reads of a range of K rows."""

    paths: list[str]
    local: np.ndarray  # (K, 4, 4) float64; identity where failed
    resets: np.ndarray  # (K,) bool
    failed: np.ndarray  # (K,) bool: usd-core refused the stack
    samples: _Samples | None
    extra: Any
    probed: list[tuple[list[int], list[int]]]  # per probe: the rows, and indices into the others, it accepts


def _read_locals(prims: list[Usd.Prim], others: list[Usd.Prim] | None, samples: bool, extra: Callable | None,
                 probes: Sequence[Callable[[Usd.Prim], bool]], start: int, stop: int) -> _Part:
    """Of ``prims[start:stop]``: paths, default-time locals, resets, where usd-core
    refused the stack; with ``samples`` the :func:`_samples_of` rows; ``extra(prims,
    start, stop)`` (None without it); per probe of ``probes``, the rows and the
    ``others`` (their share ``len(others) * start // len(prims)`` up to the same of
    ``stop``) it accepts."""
    n = stop - start
    local = np.empty((n, 4, 4))
    resets = np.zeros(n, dtype=bool)
    failed = np.zeros(n, dtype=bool)
    paths = list(map(_path_string, map(Usd.Prim.GetPath, prims[start:stop])))
    cache = UsdGeom.XformCache()
    with captured_diagnostics():
        for offset in range(0, n, _CHUNK):
            chunk = slice(offset, min(n, offset + _CHUNK))
            results = []
            for prim in prims[start + chunk.start:start + chunk.stop]:
                try:
                    results.append(cache.GetLocalTransformation(prim))  # (Gf.Matrix4d, resets)
                except Tf.ErrorException:
                    results.append(None)
            cache.Clear()  # its per-prim queries are not needed again: bounded memory
            failed[chunk] = [r is None for r in results]
            resets[chunk] = [r is not None and r[1] for r in results]
            matrices = Vt.Matrix4dArray([_IDENTITY if r is None else r[0] for r in results])
            local[chunk] = np.asarray(matrices).reshape(-1, 4, 4)
    found = _samples_of(prims, failed.tolist(), start, stop) if samples else None
    probed = []
    if probes:
        total = len(prims)
        share = range(len(others) * start // total, len(others) * stop // total) if total else range(len(others))
        probed = [(list(compress(range(start, stop), map(probe, prims[start:stop]))),
                   list(compress(share, map(probe, others[share.start:share.stop])))) for probe in probes]
    return _Part(paths, local, resets, failed, found, None if extra is None else extra(prims, start, stop), probed)
