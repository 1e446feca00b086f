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
anything is saved.  World matrices are usd-core's (``UsdGeom.XformCache``), bit for
bit, after the edits made so far: the locals of the targets, the prims they refer to
and the prims between them and a targeted ancestor are read once before any edit and
again after their own edits, and composed as ``XformCache`` composes them
(:class:`_Graph`).
"""

from __future__ import annotations

import heapq
import os
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from pxr import Sdf, Usd, UsdGeom, Vt

from usd_xform.edits import OP_FORMS, AuthorResult, EditMode, EditSession, author_local, author_locals
from usd_xform.edits.session import prim_paths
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
    path: str  # the prim's path
    refs: dict[str, Usd.Prim]  # "match" / "at" / "up" -> prim
    times: list[float | None] = field(default_factory=list)
    reset: bool = False  # whether the prim resets the xform stack: read by _Graph, with its local

    @property
    def name(self) -> str:
        return f"target {self.index} ({self.path})"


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
    paths = _named_paths(spec)
    with EditSession.open(input_path, mode, output, mask=[p for p in paths.values() if p is not None]) as session:
        results, children = _rewrite(session.stage, spec, ops, keep_children, paths)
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


def _named_paths(spec: TargetsSpec) -> dict[str, Sdf.Path | None]:
    """The prim paths ``spec`` names, parsed once (None: not an absolute prim path)."""
    texts = _prims_named(spec)
    return dict(zip(texts, prim_paths(texts)))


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
    return _rewrite(stage, spec, ops, keep_children, _named_paths(spec))


def _rewrite(stage: Usd.Stage, spec: TargetsSpec, ops: str, keep_children: bool,
             paths: dict[str, Sdf.Path | None]) -> tuple[list[TargetResult], list[ChildResult]]:
    """:func:`rewrite_stage` of a validated ``spec`` whose prim paths are ``paths``
    (:func:`_named_paths`)."""
    jobs = [_resolve(stage, i, t, spec.time, paths) for i, t in enumerate(spec.targets)]
    worlds = _Graph(jobs)  # read before any edit, kept up to date by refresh()
    jobs, levels, moved = worlds.ordered(jobs)
    _check_duplicates(jobs)
    targeted = {job.prim.GetPath() for job in jobs}
    kept = {job.index: _children_worlds(job, targeted) for job in jobs} if keep_children else {}
    _check_parents(jobs, worlds)
    batch = _batch_times(jobs, kept)

    solved: dict[tuple[int, float | None], tuple] = {}  # (job index, time) -> (row of the level arrays, aim fallback, outcome)
    requested_parts, old_parts = [], []  # per level: requested worlds and old locals (R, 4, 4), rows in solving order
    kept_outcomes: dict[int, list] = {}  # job index -> [(child, time, outcome)]
    for level in levels:  # ``worlds``: with the edits of the levels before
        entries = [(job, t) for job in level for t in job.times]
        requested = [_requested_world(stage, job, t, worlds) for job, t in entries]
        parents = worlds.parents([(job.prim, t) for job, t in entries])
        parents[[job.reset for job, _ in entries]] = np.eye(4)
        bad = _singular(parents) & np.array([job.index in moved for job, _ in entries])  # a target above it moved
        if np.any(bad):
            job, t = entries[int(np.argmax(bad))]
            raise TargetError(f"{job.name}: the parent world at time {_time_text(t)} is singular")
        requested_parts.append(np.array([world for world, _ in requested], dtype=np.float64).reshape(-1, 4, 4))
        local = local_from_world(requested_parts[-1], parents)
        old_parts.append(worlds.locals([(job.prim, t) for job, t in entries]))
        outcomes = _author([(job.prim, t, m) for (job, t), m in zip(entries, local)], ops, batch)
        first = len(solved)
        for r, ((job, t), (_, aim_fallback), outcome) in enumerate(zip(entries, requested, outcomes), first):
            solved[(job.index, t)] = (r, aim_fallback, outcome)
        written = [job.prim for job in level]
        if keep_children:
            rows = [(child, t, world) for job in level for child, by_time in kept[job.index].items()
                    for t, world in by_time.items()]
            if rows:
                local = local_from_world(np.array([world for _, _, world in rows]),
                                         _Worlds().parents([(child, t) for child, t, _ in rows]))
                rows = [(child, t, m) for (child, t, _), m in zip(rows, local)]
            outcomes = iter(_author(rows, ops, batch))
            for job in level:
                kept_outcomes[job.index] = [(child, t, next(outcomes))
                                            for child, by_time in kept[job.index].items() for t in by_time]
                written += list(kept[job.index])
        worlds.refresh(written)

    rows = [(job.prim, t) for job in jobs for t in job.times]
    new_locals, new_worlds = worlds.locals(rows).tolist(), worlds.worlds(rows)
    order = [solved[(job.index, t)][0] for job in jobs for t in job.times]
    requested = np.concatenate(requested_parts or [np.zeros((0, 4, 4))])[order]
    old_locals = np.concatenate(old_parts or [np.zeros((0, 4, 4))])[order].tolist()
    errors = np.abs(new_worlds - requested).max(axis=(1, 2), initial=0.0).tolist()
    requested = requested.tolist()
    results: list[TargetResult] = []
    children: list[ChildResult] = []
    children_worlds = _Worlds()
    r = 0
    for job in jobs:
        path = job.path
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
                prim=str(child.GetPath()), parent_target=job.path, time=t, op_form=outcome.op_form,
                fallback=outcome.fallback, float_error=outcome.float_error,
                residual_world_error=_error(children_worlds.world(child, t), kept[job.index][child][t])))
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


def _resolve(stage: Usd.Stage, index: int, target: Target, default_time, paths: dict[str, Sdf.Path | None]) -> _Job:
    prim = _prim_at(stage, target.prim, paths[target.prim], f"target {index}")
    name = f"target {index} ({target.prim})"
    if not prim.IsA(UsdGeom.Xformable):
        raise TargetError(f"{name}: not an Xformable prim ({prim.GetTypeName() or 'untyped'})")
    if prim.IsInstanceProxy():
        raise TargetError(f"{name}: is an instance proxy (inside an instance) and cannot be edited")
    refs: dict[str, Usd.Prim] = {}
    if target.match is not None:
        refs["match"] = _prim_at(stage, target.match, paths[target.match], f"{name}: match")
    elif target.aim is not None:
        if isinstance(target.aim.at, str):
            refs["at"] = _prim_at(stage, target.aim.at, paths[target.aim.at], f"{name}: aim at")
        if target.aim.up.object is not None and target.aim.up.mode in ("object", "object-rotation"):
            refs["up"] = _prim_at(stage, target.aim.up.object, paths[target.aim.up.object], f"{name}: up object")
    for role, ref in refs.items():
        if prim.GetPath() in _movers_of(ref, include_self=True):
            what = "the prim itself" if ref.GetPath() == prim.GetPath() else "a descendant of the prim"
            label = {"match": "match target", "at": "aim target", "up": "up object"}[role]
            raise TargetError(f"{name}: {label} {ref.GetPath()} is {what}, which moves with it")
    job = _Job(index, target, prim, prim.GetPath().pathString, refs)
    job.times = _times(target.time_spec(default_time), [prim, *refs.values()])
    return job


def _prim_at(stage: Usd.Stage, path: str, sdf_path: Sdf.Path | None, what: str) -> Usd.Prim:
    """The active prim at ``path`` (``sdf_path``: parsed, None when not an absolute prim path)."""
    if sdf_path is None:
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


class _Graph:
    """Which targets move which prims, and the worlds of the prims the solve reads, as
    usd-core composes them, kept up to date through the edits.

    Rows: every target prim and every prim a target refers to and, below a targeted
    prim, the prims between it and them (parents before children).  A row with a
    targeted ancestor (a *chain* row) takes its world from its parent row; the others
    (*tops*) from usd-core's parent world (``XformCache.GetParentToWorldTransform``),
    read once: nothing above a top is ever edited (the edits are targets and their
    children).  At every time a target is solved at, the rows it needs (a
    :class:`_Frame`) are read before any edit, locals and ``!resetXformStack!`` by
    ``XformCache.GetLocalTransformation``, and their worlds composed as ``XformCache``
    composes them, so that they are its matrices bit for bit; :meth:`refresh` reads
    the edited rows again and recomposes the worlds below them.  The nearest targeted
    prim among a row's movers (its ancestors up to a reset) follows from the rows: one
    read of each prim under a target orders the targets and gives their worlds."""

    def __init__(self, jobs: list[_Job]) -> None:
        self.by_prim: dict[Usd.Prim, list[_Job]] = {}
        for job in jobs:
            self.by_prim.setdefault(job.prim, []).append(job)
        needed: dict[str, tuple[Usd.Prim, set]] = {}  # path -> (prim, the times its world or local is read at)
        for job in jobs:
            for prim, path in ((job.prim, job.path), *((ref, ref.GetPath().pathString) for ref in job.refs.values())):
                entry = needed.get(path)
                if entry is None:
                    needed[path] = (prim, set(job.times))
                else:
                    entry[1].update(job.times)
        self.index: dict[Usd.Prim, int] = {}
        self.prims: list[Usd.Prim] = []
        self.parent: list[int] = []  # per row, its parent row; -1 for a top
        self.depth: list[int] = []
        rows: dict[str, int] = {}  # path -> row
        targeted = {job.path for job in jobs}
        outer: list[str] = []  # the targeted ancestors of the path at hand, outermost first, each with "/" added
        for path in sorted(needed, key=_depth_first):  # ancestors first
            while outer and not path.startswith(outer[-1]):
                outer.pop()
            prim = needed[path][0]
            up = -1
            if outer:  # under a targeted prim: the prims between become rows, top down
                chain, cut = [], path.rfind("/")
                while path[:cut] not in rows:  # up to the nearest row (the targeted prim at the latest)
                    chain.append(path[:cut])
                    cut = path.rfind("/", 0, cut)
                up = rows[path[:cut]]
                ancestors = [prim.GetParent()]
                while len(ancestors) < len(chain):
                    ancestors.append(ancestors[-1].GetParent())
                for prefix, ancestor in zip(reversed(chain), reversed(ancestors)):
                    up = rows[prefix] = self._add(ancestor, up)
            rows[path] = self._add(prim, up)
            if path in targeted:
                outer.append(path + "/")
        self.resets = np.zeros(len(self.prims), dtype=bool)  # filled by the frames: every row is read at a time
        rows_at: dict[float | None, list[int]] = {}
        for path, (_, times) in needed.items():
            for t in times:
                rows_at.setdefault(t, []).append(rows[path])
        self.frames = {t: _Frame(self, at, t) for t, at in rows_at.items()}
        for job in jobs:
            job.reset = bool(self.resets[self.index[job.prim]])

    def _add(self, prim: Usd.Prim, up: int) -> int:
        self.index[prim] = row = len(self.prims)
        self.prims.append(prim)
        self.parent.append(up)
        self.depth.append(0 if up < 0 else self.depth[up] + 1)
        return row

    def _mover_rows(self) -> list[int]:
        """Per row, the row of the nearest targeted prim among its movers, -1 for none."""
        mover: list[int] = []
        targeted = [prim in self.by_prim for prim in self.prims]
        for up, reset in zip(self.parent, self.resets.tolist()):
            mover.append(-1 if up < 0 or reset else up if targeted[up] else mover[up])
        return mover

    def ordered(self, jobs: list[_Job]) -> tuple[list[_Job], list[list[_Job]], set[int]]:
        """Jobs in an order where each comes after the jobs that move it or its
        references (a topological sort; ties by path, then by position in the
        request), the same jobs by level (a level's jobs depend only on those of
        the levels before it), and the indices of the jobs a targeted prim moves."""
        mover = self._mover_rows()

        def nearest(prim: Usd.Prim, include_self: bool) -> list[_Job]:
            if include_self and prim in self.by_prim:
                return self.by_prim[prim]
            row = mover[self.index[prim]]
            return self.by_prim[self.prims[row]] if row >= 0 else []

        dependents: dict[int, list[_Job]] = {job.index: [] for job in jobs}
        depends: dict[int, list[_Job]] = {}
        pending: dict[int, int] = {}
        moved = set()
        for job in jobs:
            movers = {m.index: m for m in nearest(job.prim, include_self=False)}
            if movers:
                moved.add(job.index)
            for ref in job.refs.values():
                movers.update({m.index: m for m in nearest(ref, include_self=True)})
            movers.pop(job.index, None)
            pending[job.index] = len(movers)
            depends[job.index] = list(movers.values())
            for m in movers.values():
                dependents[m.index].append(job)
        ready = [(j.path, j.index, j) for j in jobs if pending[j.index] == 0]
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
                    heapq.heappush(ready, (dependent.path, dependent.index, dependent))
        if len(done) < len(jobs):
            names = ", ".join(j.name for j in jobs if pending[j.index] > 0)
            raise TargetError(f"targets depend on each other in a cycle: {names}")
        levels: list[list[_Job]] = [[] for _ in range(1 + max(level.values(), default=-1))]
        for job in done:
            levels[level[job.index]].append(job)
        return done, levels, moved

    def refresh(self, prims: list[Usd.Prim]) -> None:
        """After edits of ``prims``: read their rows again, recompose the worlds below."""
        rows = [self.index[prim] for prim in prims if prim in self.index]
        if rows:
            for frame in self.frames.values():
                frame.refresh(rows)

    def _at(self, rows: list[tuple[Usd.Prim, float | None]], read) -> np.ndarray:
        """``read(frame, positions)`` for the ``(prim, time)`` rows, shape (R, 4, 4)."""
        at = np.array([self.index[prim] for prim, _ in rows], dtype=np.int64)
        times = [t for _, t in rows]
        distinct = dict.fromkeys(times)
        out = np.empty((len(rows), 4, 4))
        for t in distinct:
            into = np.arange(len(rows)) if len(distinct) == 1 else np.array([k for k, u in enumerate(times) if u == t])
            frame = self.frames[t]
            out[into] = read(frame, frame.position[at[into]])
        return out

    def world(self, prim: Usd.Prim, t: float | None) -> np.ndarray:
        return self.worlds([(prim, t)])[0]

    def worlds(self, rows: list[tuple[Usd.Prim, float | None]]) -> np.ndarray:
        """The worlds of the ``(prim, time)`` rows now, shape (R, 4, 4)."""
        return self._at(rows, lambda frame, at: frame.world[at])

    def parents(self, rows: list[tuple[Usd.Prim, float | None]]) -> np.ndarray:
        """The parent worlds (``XformCache.GetParentToWorldTransform``) of the rows now, shape (R, 4, 4)."""
        return self._at(rows, _Frame.parent_worlds)

    def locals(self, rows: list[tuple[Usd.Prim, float | None]]) -> np.ndarray:
        """The locals of the rows now, shape (R, 4, 4)."""
        return self._at(rows, lambda frame, at: frame.local[at])


def _depth_first(path: str) -> str:
    """A sort key of prim path strings that puts every prim right before its descendants."""
    return path.replace("/", "\0")


class _Frame:
    """The rows of a :class:`_Graph` read at one time: those of the prims read there
    and their parent rows.  Arrays by position (``position[row]``, -1 for a row not
    here): ``local`` and ``world`` (F, 4, 4); ``anchor`` (F, 4, 4), a top's parent
    world (identity elsewhere); ``parent`` (F,), the parent row's position, -1 for a top."""

    def __init__(self, graph: _Graph, rows: list[int], t: float | None) -> None:
        self.time = t
        self.prims = graph.prims
        here = [False] * len(graph.prims)
        for row in rows:
            here[row] = True
        for row in range(len(here) - 1, -1, -1):  # children come after their parents
            up = graph.parent[row]
            if here[row] and up >= 0:
                here[up] = True
        self.rows = np.flatnonzero(here)
        self.position = np.full(len(here), -1, dtype=np.int64)
        self.position[self.rows] = np.arange(len(self.rows))
        up = np.array(graph.parent, dtype=np.int64)[self.rows]
        self.parent = np.where(up >= 0, self.position[up], -1)
        depth = np.array(graph.depth, dtype=np.int64)[self.rows]
        order = np.argsort(depth, kind="stable")
        self.levels = np.split(order, np.searchsorted(depth[order], np.arange(1, depth.max(initial=0) + 1)))
        cache = UsdGeom.XformCache(_time_code(t))
        self.local, self.reset = self._read(cache, self.rows.tolist())
        graph.resets[self.rows] = self.reset
        self.anchor = np.tile(np.eye(4), (len(self.rows), 1, 1))
        tops = np.flatnonzero(self.parent < 0)
        self.anchor[tops] = _matrices([cache.GetParentToWorldTransform(self.prims[r]) for r in self.rows[tops].tolist()])
        self.world = np.empty_like(self.local)
        self._compose(None)

    def _read(self, cache: UsdGeom.XformCache, rows: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """Locals (R, 4, 4) and resets (R,) of graph rows ``rows`` from ``cache``."""
        read = list(map(cache.GetLocalTransformation, map(self.prims.__getitem__, rows)))
        return _matrices([m for m, _ in read]), np.array([reset for _, reset in read], dtype=bool)

    def refresh(self, rows: list[int]) -> None:
        """Read graph rows ``rows`` (those here) again with a new XformCache, and
        recompose their worlds and the worlds below them."""
        at = self.position[rows]
        at = at[at >= 0]
        if not len(at):
            return
        self.local[at] = self._read(UsdGeom.XformCache(_time_code(self.time)), self.rows[at].tolist())[0]
        dirty = np.zeros(len(self.rows), dtype=bool)
        dirty[at] = True
        self._compose(dirty)

    def _compose(self, dirty: np.ndarray | None) -> None:
        """``world = local * parent world`` (Gf's product, as XformCache composes it;
        a top's parent world is its anchor; a reset's world is its local), level by
        level, at every position or only at the ``dirty`` ones and those below them."""
        for level in self.levels:
            up = self.parent[level]
            if dirty is not None:
                dirty[level] |= (up >= 0) & dirty[np.maximum(up, 0)]
                level, up = level[dirty[level]], up[dirty[level]]
                if not len(level):
                    continue
            base = self.anchor[level]
            inner = up >= 0
            base[inner] = self.world[up[inner]]
            local = self.local[level]
            world = np.array(Vt.Matrix4dArray.FromNumpy(local) * Vt.Matrix4dArray.FromNumpy(base)).reshape(-1, 4, 4)
            world[self.reset[level]] = local[self.reset[level]]
            self.world[level] = world

    def parent_worlds(self, at: np.ndarray) -> np.ndarray:
        """The parent worlds of positions ``at``, shape (len(at), 4, 4)."""
        up = self.parent[at]
        out = self.anchor[at]
        inner = up >= 0
        out[inner] = self.world[up[inner]]
        return out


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
            key = (job.path, t)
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


def _check_parents(jobs: list[_Job], worlds: _Graph) -> None:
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


def _requested_world(stage: Usd.Stage, job: _Job, t: float | None, worlds: _Graph) -> tuple[np.ndarray | list, bool]:
    """The world matrix ``job`` asks for at ``t`` (after the edits so far; a ``world``
    target's as given, rows of floats, converted with the level's), and whether an aim
    used its fallback."""
    target = job.target
    if target.world is not None:
        return target.world, False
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
