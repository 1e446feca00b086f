"""Running the rules: :func:`check_stage` over an open stage, :func:`check_file` over
one file (with optional fixes), :func:`check_paths` over many files and directories,
in parallel worker processes.
"""

from __future__ import annotations

import operator
import os
import warnings
from collections.abc import Callable, Iterable, Sequence
from contextlib import ExitStack, closing
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from pxr import Tf, Usd

from usd_xform.check.instances import instance_checks
from usd_xform.check.options import CheckOptions, FixOptions
from usd_xform.check.prototypes import group_instances
from usd_xform.check.stacks import STACK_RULES, signature_pass
from usd_xform.check.suppressions import KEY as SUPPRESSIONS_KEY, UNUSED as UNUSED_SUPPRESSION, read_suppressions
from usd_xform.check.rules import CheckContext, FixSafety, Rule, selected_rules
from usd_xform.errors import UsdXformError
from usd_xform.isolation import IsolatedPool, Leftovers, Limits
from usd_xform.read import USD_SUFFIXES, open_stage, read_geom_binds, read_instancers, read_skeletons, read_stage
from usd_xform.read.forked import map_split, usable_jobs
from usd_xform.read.opening import OUT_OF_MEMORY, captured_diagnostics, usd_error_reason
from usd_xform.report.columns import FindingBatch, Findings, batches_of
from usd_xform.report.models import Checked, CheckReport, FileReport

if TYPE_CHECKING:
    import distributed

    from usd_xform.check.cache import ResultCache

__all__ = ["check_file", "check_paths", "check_stage", "collect_files"]

def check_stage(stage: Usd.Stage, file: str, options: CheckOptions | None = None,
                rules: Sequence[Rule] | None = None, jobs: int = 1) -> Findings:
    """Every finding of ``rules`` (default: those ``options`` select) on ``stage``, as
    columns (:class:`~usd_xform.report.columns.Findings`, a sequence of
    :class:`~usd_xform.report.models.Finding`).

    Findings are sorted by prim, joint, time (default first), code, attribute and
    instance (then in the order the rules found them), and carry the layer holding the
    strongest opinion for their attribute.  A prototype's problem is one finding on its
    first instance, not one per instance
    (:func:`usd_xform.check.prototypes.group_instances`).  ``jobs`` processes read
    the prims of a large stage (:func:`usd_xform.read.read_stage`); the findings are
    the same whatever it is.
    """
    return _check_stage(stage, file, options, rules, jobs)[0]


def _check_stage(stage: Usd.Stage, file: str, options: CheckOptions | None, rules: Sequence[Rule] | None,
                 jobs: int) -> tuple[Findings, Checked, Findings]:
    """:func:`check_stage`, what it checked, and the findings suppressed in the asset
    (:mod:`usd_xform.check.suppressions`; sorted as the others)."""
    options = options or CheckOptions()
    if rules is None:
        rules = selected_rules(options)
    # every check reads the sample times and the op-stack shapes (and XF019, XF021, XF022 and
    # XF024 the prims with value clips, the suppressions their prims): in the pass that reads the locals
    codes = [rule.code for rule in rules]
    xforms = read_stage(stage, jobs=jobs, samples=True, extra=signature_pass(stage, codes),
                        clips=not CLIP_RULES.isdisjoint(codes), custom_data=SUPPRESSIONS_KEY)
    ctx = CheckContext(file=file, stage=stage, xforms=xforms, skeletons=read_skeletons(stage, xforms.skeleton_prims),
                       options=options, instancers=read_instancers(stage, xforms.instancer_prims),
                       geom_binds=read_geom_binds(stage, xforms.skel_root_prims), selected=tuple(codes),
                       suppressions=read_suppressions(xforms.custom_data_prims))
    early = [rule for rule in rules if rule.code not in LATE_RULES]
    batches = _fold_instances(stage, [batch for found in _run_rules(ctx, early, jobs) for batch in found], rules)
    batches, suppressed = ctx.suppressions.apply(stage, batches)
    for rule in rules:
        if rule.code in LATE_RULES:  # their findings are matched against the entries naming them only
            late, hidden = ctx.suppressions.apply(stage, _fold_instances(stage, list(batches_of(rule.check(ctx))), rules))
            batches += late
            suppressed += hidden
    _attach_layers(stage, batches + suppressed)
    return _sorted(batches), _checked(ctx), _sorted(suppressed)


#: The rules that run after the others' findings were matched against the stage's
#: suppressions (``unused-suppression`` reads which entries were used).
LATE_RULES = {UNUSED_SUPPRESSION}


#: The rules that read the file's failed arcs (value clips among them).
LAYER_RULES = frozenset({"XF019", "XF024"})
#: The rules that read the prims with value clips: the failed arcs' and the units rules.
CLIP_RULES = LAYER_RULES | {"XF021", "XF022"}

#: The rules that share no intermediate result with the others (they read the op-stack
#: groups and op values, or pair the hierarchy by name): with more than one job they run
#: in a forked child, beside the others.
FORKED_RULES = STACK_RULES | {"XF020"}


def _run_rules(ctx: CheckContext, rules: Sequence[Rule], jobs: int) -> list[list[FindingBatch]]:
    """Per rule of ``rules``, its finding batches.  When ``jobs`` processes read the
    stage (:func:`usd_xform.read.forked.usable_jobs`: a large one), the rules of
    :data:`FORKED_RULES` run in a forked child while this process runs the others: the
    findings are the same (a child that fails has its rules run here; one that takes
    longer than this process is waited for, its rules are other work)."""
    forked = [rule for rule in rules if rule.code in FORKED_RULES]
    here = [rule for rule in rules if rule.code not in FORKED_RULES]
    if usable_jobs(jobs, len(ctx.xforms)) < 2 or not forked or not here:
        return [list(batches_of(rule.check(ctx))) for rule in rules]
    ordered = here + forked

    def run(start: int, stop: int) -> list[list[FindingBatch]]:
        return [list(batches_of(rule.check(ctx))) for rule in ordered[start:stop]]

    found = dict(zip(map(id, ordered), (part for parts in map_split(run, [0, len(here), len(ordered)], stuck=False)
                                         for part in parts)))
    return [found[id(rule)] for rule in rules]


def _fold_instances(stage: Usd.Stage, batches: list[FindingBatch], rules: Sequence[Rule]) -> list[FindingBatch]:
    """``batches`` with the findings inside native instances folded per prototype by
    :func:`~usd_xform.check.prototypes.group_instances` (as findings: only those whose
    prim is below an instance are made into objects; the folded ones come last, which
    the sort undoes: no other finding has their prims)."""
    instances = {str(i.GetPath()) for prototype in stage.GetPrototypes() for i in prototype.GetInstances()}
    if not instances:
        return batches
    below: dict[str, bool] = {"": False}  # path -> whether an instance is one of its ancestors

    def is_below(prim: str) -> bool:
        unknown, path = [], prim
        while path not in below:  # up to the first known ancestor (iterative: paths can be deep)
            unknown.append(path)
            path = path.rpartition("/")[0]
        found = below[path] or path in instances  # for its children
        for path in reversed(unknown):  # the highest first
            below[path] = found
            found = found or path in instances
        return below[prim]

    kept: list[FindingBatch] = []
    members = []
    for batch in batches:
        inside = np.fromiter(map(is_below, batch.prim), dtype=bool, count=len(batch))
        if inside.any():
            members += batch.findings(np.flatnonzero(inside).tolist())
            batch = batch.take(np.flatnonzero(~inside))
        if len(batch):
            kept.append(batch)
    return kept + FindingBatch.of_findings(group_instances(stage, members, rules))


def _ranks(values: list) -> np.ndarray:
    """Each value's rank among the distinct values (strings, in Python's order), by one
    sort of the positions (no hashing: the values are long paths)."""
    n = len(values)
    order = sorted(range(n), key=values.__getitem__)
    ordered = list(map(values.__getitem__, order))
    new = np.fromiter(map(operator.ne, ordered[1:], ordered[:-1]), dtype=bool, count=max(n - 1, 0))
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.concatenate([[0], np.cumsum(new)])
    return rank


def _optional_ranks(columns: list[list | None], sizes: list[int]) -> np.ndarray:
    """:func:`_ranks` of optional string columns (None, or a None value, sorts as "")."""
    if all(column is None for column in columns):
        return np.zeros(sum(sizes), dtype=np.int64)
    return _ranks([v or "" for column, n in zip(columns, sizes) for v in (column or [""] * n)])


def _sorted(batches: list[FindingBatch]) -> Findings:
    """The findings of ``batches`` by prim, joint, time (default first), code,
    attribute, instance (none last: an instancer's finding counting the left-out
    instances follows theirs), then as found."""
    if not batches:
        return Findings()
    sizes = [len(b) for b in batches]
    where = Findings(batches).where
    prim = _ranks([p for b in batches for p in b.prim])
    joint = _optional_ranks([b.joint for b in batches], sizes)
    attr = _optional_ranks([b.attr for b in batches], sizes)
    time = np.concatenate([b.time for b in batches])
    time[np.isnan(time)] = -np.inf
    codes = sorted({b.code for b in batches})
    code = np.repeat([codes.index(b.code) for b in batches], sizes)
    instance = np.concatenate([np.full(len(b), np.inf) if b.instance is None
                               else np.where(b.instance < 0, np.inf, b.instance) for b in batches])
    order = np.lexsort((np.arange(len(where)), instance, attr, code, time, joint, prim))
    return Findings(batches, where[order])


def _checked(ctx: CheckContext) -> Checked:
    """What the rules of ``ctx`` looked at: every Xformable, joint and instance, and
    the distinct authored time codes (prims, skeleton animations, skinning binds,
    instancer arrays; with ``--time``, that one)."""
    instances = instance_checks(ctx)
    if ctx.options.time is not None:
        times = {float(ctx.options.time)}
    else:
        binds = ctx.geom_binds.time
        times = {*ctx.xforms.times.tolist(), *binds[~np.isnan(binds)].tolist(), *instances.times}
        times.update(t for skel in ctx.skeletons if skel.animation for t in skel.animation.times.tolist())
    return Checked(prims=len(ctx.xforms), joints=sum(len(skel.joints) for skel in ctx.skeletons),
                   instances=instances.instances, time_samples=len(times))


def _attach_layers(stage: Usd.Stage, batches: Iterable[FindingBatch]) -> None:
    """Set the ``layer`` of every finding with an ``attr`` to the identifier of the
    layer with the strongest value opinion for it (looked up once per prim and
    attribute)."""
    layers = [layer for layer in stage.GetUsedLayers() if not layer.anonymous]
    found: dict[tuple[str, str], str | None] = {}

    def layer_of(prim: str, attr: str) -> str | None:
        if len(layers) == 1:  # one file holds every opinion (the session layer is anonymous)
            return layers[0].identifier  # every finding's attr is an authored one
        key = (prim, attr)
        if key not in found:
            found[key] = _strongest_layer(stage, *key)
        return found[key]

    for batch in batches:
        if batch.attr is None:
            continue
        batch.layer = [layer if attr is None else layer_of(prim, attr)
                       for prim, attr, layer in zip(batch.prim, batch.attr, batch.column("layer"))]


def _strongest_layer(stage: Usd.Stage, prim_path: str, attr_name: str) -> str | None:
    prim = stage.GetPrimAtPath(prim_path)
    attr = prim.GetAttribute(attr_name) if prim else None
    if not attr:
        return None
    for spec in attr.GetPropertyStack(Usd.TimeCode.EarliestTime()):
        if spec.HasDefaultValue() or spec.layer.GetNumTimeSamplesForPath(spec.path):
            return spec.layer.identifier
    return None


def _reason(exc: UsdXformError, path: str) -> str:
    message = str(exc)
    return message[len(path) + 2:] if message.startswith(f"{path}: ") else message


def check_file(path: str | os.PathLike, options: CheckOptions | None = None,
               fix: FixOptions | None = None, jobs: int = 1) -> FileReport:
    """Check one file; with ``fix``, apply the fixes and report what remains.

    Never raises for a bad input: an unreadable file gives a report with ``error``
    set (the one-line reason), and so do running out of memory and an unexpected
    failure of a rule.  Prints nothing: usd-core's warnings while reading values and
    numpy's floating-point warnings on poisoned values (the findings name them) are
    dropped.  The input is modified only with ``fix.mode == 'in_place'``, and every
    output is written atomically.  A crash or hang inside usd-core cannot be caught
    here: :func:`check_paths` with ``limits`` reads files in isolated workers.
    ``jobs``: processes reading the prims of the stage (see :func:`check_stage`).
    """
    file = os.fspath(path)
    options = options or CheckOptions()
    try:
        with captured_diagnostics(), np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            rules = selected_rules(options)
            findings, checked, suppressed = _check_stage(open_stage(file), file, options, rules, jobs)
            if fix is None:
                return FileReport(file=file, findings=findings, checked=checked, suppressed=suppressed)
            return _fix(file, findings, rules, fix).model_copy(update={"checked": checked, "suppressed": suppressed})
    except UsdXformError as exc:
        return FileReport(file=file, error=_reason(exc, file))
    except Tf.ErrorException as exc:  # corrupt values, read lazily after the open succeeded
        reason = usd_error_reason(exc, file)
        return FileReport(file=file, error=reason if reason == OUT_OF_MEMORY else f"corrupt data met while reading it: {reason}")
    except MemoryError:
        return FileReport(file=file, error=OUT_OF_MEMORY)
    except Exception as exc:  # a bug met on this input: name it, keep checking the other files
        why = " ".join(f"{type(exc).__name__}: {exc}".split())
        return FileReport(file=file, error=f"internal error while checking ({why}); please report it")


def _fix(file: str, findings: Findings, rules: Sequence[Rule], fix: FixOptions) -> FileReport:
    from usd_xform.edits import EditSession

    allowed = {FixSafety.SAFE, FixSafety.UNSAFE} if fix.unsafe else {FixSafety.SAFE}
    by_code = {r.code: r for r in rules if r.fix in allowed}
    fixable = findings.positions(lambda batch: batch.code in by_code)
    if not len(fixable) and fix.mode == "in_place":
        return FileReport(file=file, findings=findings)
    session = EditSession.open(file, fix.mode, fix.output)
    applied = [(k, f) for k, f in zip(fixable.tolist(), findings.take(fixable)) if by_code[f.code].apply_fix(session.stage, f)]
    output = session.save()
    remaining = np.ones(len(findings), dtype=bool)
    remaining[[k for k, _ in applied]] = False
    return FileReport(file=file, findings=findings.take(np.flatnonzero(remaining)), fixed=[f for _, f in applied],
                      output=str(output))


def collect_files(paths: Iterable[str | os.PathLike]) -> list[str]:
    """The files to check: each path as given, directories walked (sorted, hidden ones skipped) for
    ``.usd/.usda/.usdc/.usdz`` files.  A path that does not exist is kept, so that
    its report says so."""
    files: list[str] = []
    for path in map(os.fspath, paths):
        if os.path.isdir(path):
            for root, dirs, names in os.walk(path):
                dirs[:] = sorted(d for d in dirs if not d.startswith("."))
                files += [os.path.join(root, n) for n in sorted(names) if Path(n).suffix.lower() in USD_SUFFIXES]
        else:
            files.append(path)
    return list(dict.fromkeys(files))


def check_paths(paths: Iterable[str | os.PathLike], options: CheckOptions | None = None, *,
                fix: FixOptions | None = None, jobs: int = 1,
                progress: Callable[[int, int, str], None] | None = None,
                limits: Limits | None = None, client: distributed.Client | None = None,
                default_memory: bool = False, options_of: Callable[[str], CheckOptions] | None = None,
                cache: ResultCache | None = None) -> CheckReport:
    """Check files and directories (see :func:`collect_files`).

    Parameters
    ----------
    paths : iterable of path-like
    options : CheckOptions, optional
    fix : FixOptions, optional
    jobs : int, default 1
        Files checked at once, each in a worker process; a single file's prims are
        read by that many processes instead (:func:`check_stage`).
    progress : callable, optional
        ``progress(done, total, file)`` after each file.
    limits : Limits, optional
        Read each file in an isolated worker process (:mod:`usd_xform.isolation`)
        under these limits, so that a hang, a memory blow-up or a crash inside
        usd-core becomes that file's one-line ``error`` and the other files are still
        checked.  Files are always isolated with ``jobs > 1``; with ``jobs == 1`` and
        no ``limits`` they are checked in this process.
    client : distributed.Client, optional
        Check the files on this Dask cluster instead (:func:`usd_xform.cluster.map_isolated`:
        in batches, each file in an isolated worker on a Dask worker under ``limits``,
        the files of a lost worker run again); ``jobs`` is then unused.  The report is
        the same as a local run's.
    default_memory : bool
        With a ``client`` and no ``limits.memory_mb``: each file gets its Dask
        worker's memory limit shared among its threads (instead of no limit).
    options_of : callable, optional
        ``options_of(file)``: each file's own options (a project config's,
        :mod:`usd_xform.config`); default ``options`` for every file.
    cache : ResultCache, optional
        Take the reports of unchanged files from this result cache and store the
        others' there (:mod:`usd_xform.check.cache`; not with ``fix``): only the
        files whose entry is missing or stale are checked, on the workers or the
        cluster, which write their entries.

    Returns
    -------
    CheckReport
        One :class:`FileReport` per file, in the order of ``paths`` (directories
        walked in sorted order), whatever order the workers finish in.
    """
    options = options or CheckOptions()
    selected_rules(options)  # unknown names fail before any work
    files = collect_files(paths)
    options_of = options_of or (lambda file: options)
    from usd_xform.check.cache import check_and_store

    caching = cache is not None and fix is None
    reports: list[FileReport | None] = cache.lookups(files, options_of) if caching else [None] * len(files)
    todo = [i for i, report in enumerate(reports) if report is None]
    done = len(files) - len(todo)
    if progress and done:
        progress(done, len(files), files[max(i for i, report in enumerate(reports) if report is not None)])
    per_file = jobs if len(files) == 1 and client is None else 1
    calls = [(files[i], options_of(files[i]), fix, per_file, cache.entry(files[i], options_of(files[i])) if caching else None)
             for i in todo]
    if client is None and limits is None and (jobs == 1 or len(todo) < 2):
        for i, call in zip(todo, calls):
            reports[i] = check_and_store(*call)
            done += 1
            if progress:
                progress(done, len(files), files[i])
        return CheckReport.of(reports)
    limits = limits or Limits()
    written = {files[i]: fix.output or files[i] for i in todo} if fix is not None else {}
    leftovers = Leftovers(written.values()) if client is None else None  # (the cluster's workers remove theirs)
    failed: list[str] = []
    with ExitStack() as stack:
        if client is not None:
            from usd_xform.cluster import map_isolated

            outcomes = stack.enter_context(closing(map_isolated(
                client, check_and_store, calls, limits, weights=[_size(files[i]) for i in todo],
                writes=[written.get(files[i]) for i in todo], default_memory=default_memory, name="usd-xform-check")))
        else:
            outcomes = stack.enter_context(IsolatedPool(max(1, min(jobs, len(todo))), limits)).imap(check_and_store, calls)
        for k, outcome in outcomes:
            i = todo[k]
            if outcome.exception is not None:  # check_file reports every failure: only a bug gets here
                raise outcome.exception
            if outcome.error is not None and files[i] in written:
                failed.append(written[files[i]])
            reports[i] = outcome.value if outcome.ok else FileReport(file=files[i], error=outcome.error)
            if reports[i].error == OUT_OF_MEMORY and limits.memory_mb:
                reports[i].error += f" (the {limits.memory_mb} MB limit per file)"
            done += 1
            if progress:
                progress(done, len(files), files[i])
    if leftovers is not None:  # every job has ended: what is left beside the failed files is theirs
        for destination in failed:
            leftovers.remove(destination)
    return CheckReport.of(reports)


def _size(file: str) -> int:
    try:
        return os.path.getsize(file)
    except OSError:
        return 0
