"""Put prims on world-space targets by recovering and authoring their local transforms.

For a target prim at time ``t`` with requested world ``W`` (a matrix, another prim's
world, or an aim frame) and parent world ``P`` (identity under
``!resetXformStack!``)::

    local = W @ inv(P)          (row vectors: world = local @ parent_world)

authored with :func:`usd_xform.edits.author_local` in the requested op form.

Order: a target is solved after every target that moves it or what it refers to
(its ancestors, and the prims a ``match``/``aim`` names and their ancestors), so a
target under another target sees its parent's new place; ties go by path.  Children
of a rewritten prim follow it, or with ``keep_children`` keep their world transforms
(their locals are recomputed against the parent's new place).

Time: a prim written at several times (by one target or several, or as a kept child)
is given all of them (:func:`usd_xform.edits.author_local`'s ``times``), so that each
keeps its value until it is written and no sample stands in for another time.

Every check (unknown or non-Xformable prims, instance proxies, a reference to the
prim itself or one of the descendants that move with it, a singular parent world, a cycle, a prim
targeted twice at one time) raises :class:`usd_xform.errors.TargetError` before
anything is saved.  World matrices are read from usd-core (``UsdGeom.XformCache``)
for the few prims involved, after the edits made so far.
"""

from __future__ import annotations

import heapq
import os
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from pxr import Sdf, Usd, UsdGeom, Vt

from usd_xform.edits import OP_FORMS, AuthorResult, EditMode, EditSession, author_local, author_locals
from usd_xform.errors import TargetError, UsageError
from usd_xform.read import read_op_stack
from usd_xform.rewrite.report import ChildResult, RewriteReport, TargetResult
from usd_xform.rewrite.targets import Target, TargetsSpec, load_targets, parse_targets
from usd_xform.xmath import aim_matrix, local_from_world, matrix_metrics

__all__ = ["rewrite_file", "rewrite_stage"]


@dataclass
class _Job:
    """A validated target: its prim, the prims it refers to, and its times."""

    index: int
    target: Target
    prim: Usd.Prim
    refs: dict[str, Usd.Prim]  # "match" / "at" / "up" -> prim
    times: list[float | None] = field(default_factory=list)
    reset: bool = False

    @property
    def name(self) -> str:
        return f"target {self.index} ({self.prim.GetPath()})"


def rewrite_file(input_path: str | os.PathLike, targets: TargetsSpec | Mapping | str | os.PathLike, *,
                 output: str | os.PathLike | None = None, mode: EditMode | str = "output",
                 ops: str = "preserve", keep_children: bool = False) -> RewriteReport:
    """Rewrite prims of ``input_path`` onto ``targets`` and write the result.

    Parameters
    ----------
    input_path : path-like
        A USD file.
    targets : TargetsSpec, mapping, or path-like
        A validated spec, the parsed targets JSON, or the path of a targets JSON file.
    output : path-like, optional
        Destination for ``output`` and ``overlay`` modes.
    mode : {"output", "overlay", "in_place"}
        See :class:`usd_xform.edits.EditSession`.
    ops : {"preserve", "common", "matrix"}
        Op form, see :func:`usd_xform.edits.author_local`.
    keep_children : bool
        Re-author the Xformable children of each target so that they keep their world
        transforms.

    Returns
    -------
    RewriteReport

    Raises
    ------
    UsageError, InputError, OutputError, TargetError
        Nothing is written when any is raised.

    Notes
    -----
    Only the prims the targets name (targets, match and aim prims, up objects) are
    composed, with their ancestors and descendants (:meth:`EditSession.open`'s
    ``mask``): past reading and writing the layer, which usd-core does whole, the
    cost follows the targets, not the stage.
    """
    spec = _spec(targets)
    if ops not in OP_FORMS:
        raise UsageError(f"unknown op form {ops!r} (expected one of {', '.join(OP_FORMS)})")
    with EditSession.open(input_path, mode, output, mask=_prims_named(spec)) as session:
        results, children = rewrite_stage(session.stage, spec, ops=ops, keep_children=keep_children)
        written = session.save()
    return RewriteReport(
        input=str(session.input_path), output=str(written), mode=session.mode.value, ops=ops,
        keep_children=keep_children, targets=results, children=children,
        max_residual_world_error=max([r.residual_world_error for r in results]
                                     + [c.residual_world_error for c in children]),
    )


def _prims_named(spec: TargetsSpec) -> list[str]:
    """The prim paths ``spec`` names (targets, match and aim prims, up objects): with
    their ancestors and descendants, all of the stage a rewrite reads or writes."""
    paths = []
    for target in spec.targets:
        paths += [target.prim, target.match]
        if target.aim is not None:
            paths += [target.aim.at if isinstance(target.aim.at, str) else None, target.aim.up.object]
    return [p for p in paths if p is not None]


def _spec(targets) -> TargetsSpec:
    if isinstance(targets, TargetsSpec):
        return targets
    if isinstance(targets, Mapping):
        return parse_targets(dict(targets))
    return load_targets(targets)


def rewrite_stage(stage: Usd.Stage, spec: TargetsSpec | Mapping, *, ops: str = "preserve",
                  keep_children: bool = False) -> tuple[list[TargetResult], list[ChildResult]]:
    """Apply ``spec`` to ``stage`` (edits go to its edit target; nothing is saved).

    The targets are solved level by level (a level: every target whose movers and
    references were all solved in the levels before), each level's locals authored at
    once with :func:`usd_xform.edits.author_locals` (what ``author_local`` writes
    target by target, in the order solved), then its kept children the same way.

    Returns
    -------
    targets : list of TargetResult
        One per target and time, in the order solved.
    children : list of ChildResult
        The children re-authored by ``keep_children``.

    Raises
    ------
    TargetError
        See the module docstring; raised before any edit when the targets do not
        resolve, or during the solve for a singular parent world.
    """
    spec = _spec(spec)
    if ops not in OP_FORMS:
        raise UsageError(f"unknown op form {ops!r} (expected one of {', '.join(OP_FORMS)})")
    graph = _Movers(stage)
    jobs, levels = graph.ordered([_resolve(stage, i, t, spec.time) for i, t in enumerate(spec.targets)])
    _check_duplicates(jobs)
    targeted = {job.prim.GetPath() for job in jobs}
    kept = {job.index: _children_worlds(job, targeted) for job in jobs} if keep_children else {}

    unedited = _Worlds()  # the stage before any edit: the parent check's, and the first level's
    _check_parents(jobs, unedited)
    moved = {job.index for job in jobs if not job.reset and graph.up(job.prim.GetPath()) is not None}
    batch = _batch_times(jobs, kept)

    solved: dict[tuple[int, float | None], tuple] = {}  # (job index, time) -> (row of the level arrays, aim fallback, outcome)
    requested_parts, old_parts = [], []  # per level: requested worlds and old locals (R, 4, 4), rows in solving order
    kept_outcomes: dict[int, list] = {}  # job index -> [(child, time, outcome)]
    for number, level in enumerate(levels):
        worlds = unedited if number == 0 else _Worlds()  # the edits of the levels before are in
        entries = [(job, t) for job in level for t in job.times]
        requested = [_requested_world(stage, job, t, worlds) for job, t in entries]
        parents = worlds.parents([(job.prim, t) for job, t in entries])
        parents[[job.reset for job, _ in entries]] = np.eye(4)
        bad = _singular(parents) & np.array([job.index in moved for job, _ in entries])  # a target above it moved
        if np.any(bad):
            job, t = entries[int(np.argmax(bad))]
            raise TargetError(f"{job.name}: the parent world at time {_time_text(t)} is singular")
        requested_parts.append(np.array([world for world, _ in requested]).reshape(-1, 4, 4))
        local = local_from_world(requested_parts[-1], parents)
        old_parts.append(worlds.locals([(job.prim, t) for job, t in entries]))
        outcomes = _author([(job.prim, t, m) for (job, t), m in zip(entries, local)], ops, batch)
        first = len(solved)
        for r, ((job, t), (_, aim_fallback), outcome) in enumerate(zip(entries, requested, outcomes), first):
            solved[(job.index, t)] = (r, aim_fallback, outcome)
        if keep_children:
            worlds = _Worlds()
            rows = [(child, t, world) for job in level for child, by_time in kept[job.index].items()
                    for t, world in by_time.items()]
            if rows:
                local = local_from_world(np.array([world for _, _, world in rows]),
                                         worlds.parents([(child, t) for child, t, _ in rows]))
                rows = [(child, t, m) for (child, t, _), m in zip(rows, local)]
            outcomes = iter(_author(rows, ops, batch))
            for job in level:
                kept_outcomes[job.index] = [(child, t, next(outcomes))
                                            for child, by_time in kept[job.index].items() for t in by_time]

    worlds = _Worlds()
    rows = [(job.prim, t) for job in jobs for t in job.times]
    new_locals, new_worlds = worlds.locals(rows).tolist(), worlds.worlds(rows)
    order = [solved[(job.index, t)][0] for job in jobs for t in job.times]
    requested = np.concatenate(requested_parts or [np.zeros((0, 4, 4))])[order]
    old_locals = np.concatenate(old_parts or [np.zeros((0, 4, 4))])[order].tolist()
    errors = np.abs(new_worlds - requested).max(axis=(1, 2), initial=0.0).tolist()
    requested = requested.tolist()
    results: list[TargetResult] = []
    children: list[ChildResult] = []
    r = 0
    for job in jobs:
        path = job.prim.GetPath().pathString
        for t in job.times:
            _, aim_fallback, outcome = solved[(job.index, t)]
            results.append(TargetResult.model_construct(  # every field given, of its type
                prim=path, kind=job.target.kind, time=t, requested_world=requested[r],
                old_local=old_locals[r], new_local=new_locals[r], op_form=outcome.op_form,
                ops=list(outcome.ops), fallback=outcome.fallback, float_error=outcome.float_error,
                residual_world_error=errors[r], baked_times=list(outcome.baked_times), aim_fallback=aim_fallback,
                notes=list(outcome.notes)))
            r += 1
        for child, t, outcome in kept_outcomes.get(job.index, []):
            children.append(ChildResult(
                prim=str(child.GetPath()), parent_target=str(job.prim.GetPath()), time=t, op_form=outcome.op_form,
                fallback=outcome.fallback, float_error=outcome.float_error,
                residual_world_error=_error(worlds.world(child, t), kept[job.index][child][t])))
    return results, children


def _author(rows: list[tuple[Usd.Prim, float | None, np.ndarray]], ops: str,
            batch: dict[Sdf.Path, list[float]]) -> list[AuthorResult]:
    """Author each ``(prim, time, local)`` of ``rows`` (prims of one level: none moves
    another) as ``author_local(prim, local, time, ops, times=batch[path])`` would, row
    by row; returns the results in the order of ``rows``.  A prim's rows go to
    :func:`usd_xform.edits.author_locals` together, unless they mix the default time
    with time codes (``author_local`` then writes them one by one)."""
    by_prim: dict[Sdf.Path, list[int]] = {}
    for r, (prim, _, _) in enumerate(rows):
        by_prim.setdefault(prim.GetPath(), []).append(r)
    results: list[AuthorResult | None] = [None] * len(rows)
    batched = []
    for path, members in by_prim.items():
        times = [rows[r][1] for r in members]
        if None in times and len(times) > 1:
            for r in members:
                prim, t, local = rows[r]
                results[r] = author_local(prim, local, t, ops, times=batch[path])
        else:
            batched.append(members)
    if batched:
        prims = [rows[members[0]][0] for members in batched]
        times = [[rows[r][1] for r in members if rows[r][1] is not None] for members in batched]
        local = np.array([rows[r][2] for members in batched for r in members]).reshape(-1, 4, 4)
        keep = [batch[prim.GetPath()] for prim in prims]
        for members, outcomes in zip(batched, author_locals(prims, times, local, ops=ops, keep_times=keep)):
            for r, outcome in zip(members, outcomes):
                results[r] = outcome
    return results


# ---------------------------------------------------------------------------------------
# resolving targets
# ---------------------------------------------------------------------------------------


def _resolve(stage: Usd.Stage, index: int, target: Target, default_time) -> _Job:
    prim = _prim_at(stage, target.prim, f"target {index}")
    name = f"target {index} ({target.prim})"
    if not prim.IsA(UsdGeom.Xformable):
        raise TargetError(f"{name}: not an Xformable prim ({prim.GetTypeName() or 'untyped'})")
    if prim.IsInstanceProxy():
        raise TargetError(f"{name}: is an instance proxy (inside an instance) and cannot be edited")
    refs: dict[str, Usd.Prim] = {}
    if target.match is not None:
        refs["match"] = _prim_at(stage, target.match, f"{name}: match")
    elif target.aim is not None:
        if isinstance(target.aim.at, str):
            refs["at"] = _prim_at(stage, target.aim.at, f"{name}: aim at")
        if target.aim.up.object is not None and target.aim.up.mode in ("object", "object-rotation"):
            refs["up"] = _prim_at(stage, target.aim.up.object, f"{name}: up object")
    for role, ref in refs.items():
        if prim.GetPath() in _movers_of(ref, include_self=True):
            what = "the prim itself" if ref.GetPath() == prim.GetPath() else "a descendant of the prim"
            label = {"match": "match target", "at": "aim target", "up": "up object"}[role]
            raise TargetError(f"{name}: {label} {ref.GetPath()} is {what}, which moves with it")
    job = _Job(index, target, prim, refs, reset=_resets(prim))
    job.times = _times(target.time_spec(default_time), [prim, *refs.values()])
    return job


def _prim_at(stage: Usd.Stage, path: str, what: str) -> Usd.Prim:
    sdf_path = Sdf.Path(path) if Sdf.Path.IsValidPathString(path) else None
    if sdf_path is None or not (sdf_path.IsAbsolutePath() and sdf_path.IsPrimPath()):
        raise TargetError(f"{what}: {path!r} is not an absolute prim path")
    prim = stage.GetPrimAtPath(sdf_path)
    if not prim or not prim.IsActive():
        raise TargetError(f"{what}: no prim at {path}" + (" (inactive)" if prim else ""))
    return prim


def _times(spec, prims: list[Usd.Prim]) -> list[float | None]:
    if spec is None:
        return [None]
    if isinstance(spec, list):
        return sorted(set(float(t) for t in spec))
    if spec != "all":
        return [float(spec)]
    times: set[float] = set()
    stage = prims[0].GetStage()
    for path in {p for prim in prims for p in _movers_of(prim, include_self=True)}:
        mover = stage.GetPrimAtPath(path)
        if mover.IsA(UsdGeom.Xformable):
            times.update(float(t) for t in read_op_stack(mover).sample_times())
    return sorted(times) or [None]


class _Movers:
    """Which targets move which prims, on one stage: for a prim, the nearest targeted
    prim among its movers (:func:`_movers_of`), memoized, so that ordering N targets
    walks each ancestor once."""

    def __init__(self, stage: Usd.Stage) -> None:
        self.stage = stage
        self.by_path: dict[Sdf.Path, list[_Job]] = {}
        self._up: dict[Sdf.Path, Sdf.Path | None] = {}
        self._resets: dict[Sdf.Path, bool] = {}  # path -> whether it resets the xform stack (the jobs' known)

    def up(self, path: Sdf.Path) -> Sdf.Path | None:
        """The nearest targeted prim among the movers of ``path`` (itself excluded), or None.

        The chain of untargeted prims from ``path`` up to the nearest targeted ancestor
        (or one already answered) is walked by path first; only when a targeted prim
        is above it are the chain's prims read for a ``!resetXformStack!`` (a prim
        that resets is moved by none of its ancestors, nor are the prims below it)."""
        chain = []
        found = None
        while path not in self._up:
            chain.append(path)
            parent = path.GetParentPath()
            if parent.isEmpty or parent == Sdf.Path.absoluteRootPath:
                break
            if parent in self.by_path:
                found = parent
                break
            path = parent
        else:
            found = self._up[path]
        for p in reversed(chain):  # top down: below a reset, nothing above moves it
            if found is not None:
                resets = self._resets.get(p)
                if resets is None:
                    resets = _resets(self.stage.GetPrimAtPath(p))
                if resets:
                    found = None
            self._up[p] = found
        return self._up[chain[0]] if chain else found

    def nearest(self, prim: Usd.Prim, include_self: bool) -> list[_Job]:
        """The jobs on the nearest targeted prim among ``prim``'s movers (``prim``
        itself first when ``include_self``): every job that moves it is one of them or
        comes before them."""
        path = prim.GetPath()
        if not (include_self and path in self.by_path):
            path = self.up(path)
        return self.by_path.get(path, []) if path is not None else []

    def ordered(self, jobs: list[_Job]) -> tuple[list[_Job], list[list[_Job]]]:
        """Jobs in an order where each comes after the jobs that move it or its
        references (a topological sort; ties by path, then by position in the
        request), and the same jobs by level (a level's jobs depend only on those of
        the levels before it)."""
        for job in jobs:
            self.by_path.setdefault(job.prim.GetPath(), []).append(job)
            self._resets[job.prim.GetPath()] = job.reset
        dependents: dict[int, list[_Job]] = {job.index: [] for job in jobs}
        depends: dict[int, list[_Job]] = {}
        pending: dict[int, int] = {}
        for job in jobs:
            movers = {m.index: m for m in self.nearest(job.prim, include_self=False)}
            for ref in job.refs.values():
                movers.update({m.index: m for m in self.nearest(ref, include_self=True)})
            movers.pop(job.index, None)
            pending[job.index] = len(movers)
            depends[job.index] = list(movers.values())
            for mover in movers.values():
                dependents[mover.index].append(job)
        ready = [(j.prim.GetPath().pathString, j.index, j) for j in jobs if pending[j.index] == 0]
        heapq.heapify(ready)
        done: list[_Job] = []
        level: dict[int, int] = {}
        while ready:
            _, _, job = heapq.heappop(ready)
            done.append(job)
            level[job.index] = 1 + max((level[m.index] for m in depends[job.index]), default=-1)
            for dependent in dependents[job.index]:
                pending[dependent.index] -= 1
                if pending[dependent.index] == 0:
                    heapq.heappush(ready, (dependent.prim.GetPath().pathString, dependent.index, dependent))
        if len(done) < len(jobs):
            names = ", ".join(j.name for j in jobs if pending[j.index] > 0)
            raise TargetError(f"targets depend on each other in a cycle: {names}")
        levels: list[list[_Job]] = [[] for _ in range(1 + max(level.values(), default=-1))]
        for job in done:
            levels[level[job.index]].append(job)
        return done, levels


def _resets(prim: Usd.Prim) -> bool:
    """Whether ``prim`` is an Xformable whose xformOpOrder holds ``!resetXformStack!``
    (usd-core's test of the order first, one call: most prims do not reset, and then
    need no type check)."""
    return bool(prim) and UsdGeom.Xformable(prim).GetResetXformStack() and prim.IsA(UsdGeom.Xformable)


def _movers_of(prim: Usd.Prim, include_self: bool) -> list[Sdf.Path]:
    """Paths of the prims whose transform moves ``prim``: its ancestors up to the first
    ``!resetXformStack!`` (and ``prim`` itself when ``include_self``)."""
    paths = [prim.GetPath()] if include_self else []
    while prim and not prim.IsPseudoRoot():
        if prim.IsA(UsdGeom.Xformable) and UsdGeom.Xformable(prim).GetResetXformStack():
            break
        prim = prim.GetParent()
        paths.append(prim.GetPath())
    return paths


def _check_duplicates(jobs: list[_Job]) -> None:
    seen: dict[tuple[str, float | None], _Job] = {}
    for job in jobs:
        for t in job.times:
            key = (job.prim.GetPath().pathString, t)
            if key in seen:
                raise TargetError(f"{job.name}: the prim is already targeted at time {_time_text(t)} "
                                  f"by target {seen[key].index}")
            seen[key] = job


# ---------------------------------------------------------------------------------------
# worlds
# ---------------------------------------------------------------------------------------


def _time_code(t: float | None) -> Usd.TimeCode:
    return Usd.TimeCode.Default() if t is None else Usd.TimeCode(t)


def _time_text(t: float | None) -> str:
    return "default" if t is None else f"{t:g}"


class _Worlds:
    """usd-core's matrices of the stage as it is now, one ``XformCache`` per time
    (make a new one after edits)."""

    def __init__(self) -> None:
        self._caches: dict[float | None, UsdGeom.XformCache] = {}

    def _cache(self, t: float | None) -> UsdGeom.XformCache:
        cache = self._caches.get(t)
        if cache is None:
            cache = self._caches[t] = UsdGeom.XformCache(_time_code(t))
        return cache

    def world(self, prim: Usd.Prim, t: float | None) -> np.ndarray:
        return self.worlds([(prim, t)])[0]

    def parent(self, prim: Usd.Prim, t: float | None) -> np.ndarray:
        return self.parents([(prim, t)])[0]

    def worlds(self, rows: list[tuple[Usd.Prim, float | None]]) -> np.ndarray:
        """The worlds of the ``(prim, time)`` rows, shape (R, 4, 4)."""
        return _matrices([self._cache(t).GetLocalToWorldTransform(prim) for prim, t in rows])

    def parents(self, rows: list[tuple[Usd.Prim, float | None]]) -> np.ndarray:
        """The parent worlds of the ``(prim, time)`` rows, shape (R, 4, 4)."""
        return _matrices([self._cache(t).GetParentToWorldTransform(prim) for prim, t in rows])

    def locals(self, rows: list[tuple[Usd.Prim, float | None]]) -> np.ndarray:
        """The locals of the ``(prim, time)`` rows, shape (R, 4, 4)."""
        return _matrices([self._cache(t).GetLocalTransformation(prim)[0] for prim, t in rows])


def _matrices(values: list) -> np.ndarray:
    """Gf.Matrix4d values as one float64 array (R, 4, 4), converted by one Vt array."""
    return np.array(Vt.Matrix4dArray(values), dtype=np.float64).reshape(-1, 4, 4)


def _singular(M: np.ndarray) -> np.ndarray:
    """Which of the matrices (N, 4, 4) are singular or non-finite, shape (N,)."""
    metrics = matrix_metrics(M)
    return metrics.singular | metrics.non_finite


def _check_parents(jobs: list[_Job], worlds: _Worlds) -> None:
    """Refuse, before any edit, a target whose parent world is singular at one of its
    times (``worlds``: of the stage before any edit)."""
    checks = [(job, t) for job in jobs if not job.reset for t in job.times]
    if not checks:
        return
    singular = _singular(worlds.parents([(job.prim, t) for job, t in checks]))
    for (job, t), bad in zip(checks, singular):
        if bad:
            raise TargetError(f"{job.name}: the parent world at time {_time_text(t)} is singular")


def _error(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)))


def _requested_world(stage: Usd.Stage, job: _Job, t: float | None, worlds: _Worlds) -> tuple[np.ndarray, bool]:
    """The world matrix ``job`` asks for at ``t`` (after the edits so far), and whether
    an aim used its fallback."""
    target = job.target
    if target.world is not None:
        return np.array(target.world, dtype=np.float64), False
    if target.match is not None:
        return worlds.world(job.refs["match"], t), False
    aim = target.aim
    point = worlds.world(job.refs["at"], t)[3, :3] if "at" in job.refs else np.array(aim.at, dtype=np.float64)
    up_object = worlds.world(job.refs["up"], t) if "up" in job.refs else None
    scene_up = "Z" if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z else "Y"
    up_vector = None if aim.up.vector is None else np.array(aim.up.vector, dtype=np.float64)
    aimed, fallback = aim_matrix(worlds.world(job.prim, t), point, aim.aim_axis, aim.up_axis, aim.up.mode,
                                 scene_up=scene_up, up_vector=up_vector, up_object=up_object)
    return aimed, bool(fallback)


def _children_worlds(job: _Job, targeted: set[Sdf.Path]) -> dict[Usd.Prim, dict[float | None, np.ndarray]]:
    """World matrices, before any edit, of the nearest Xformable descendants of the
    job's prim that follow it (not targets themselves, no ``!resetXformStack!``)."""
    found: dict[Usd.Prim, dict[float | None, np.ndarray]] = {}
    worlds = _Worlds()
    pending = list(job.prim.GetChildren())
    while pending:
        child = pending.pop(0)
        if not child.IsA(UsdGeom.Xformable):
            pending.extend(child.GetChildren())
            continue
        if child.GetPath() in targeted or _resets(child):
            continue
        found[child] = {t: worlds.world(child, t) for t in job.times}
    return found


def _batch_times(jobs: list[_Job], kept) -> dict[Sdf.Path, list[float]]:
    """Per prim written (targets and kept children), every time it is written at, over
    all its targets: what :func:`author_local` keeps until written."""
    batch: dict[Sdf.Path, set[float]] = {}
    for job in jobs:
        written = [(job.prim, job.times)] + [(child, list(w)) for child, w in kept.get(job.index, {}).items()]
        for prim, times in written:
            batch.setdefault(prim.GetPath(), set()).update(t for t in times if t is not None)
    return {path: sorted(times) for path, times in batch.items()}
