"""The operations as run inside a worker process (see :mod:`service.workers`).

Each operation job is called with the same plain, picklable arguments:

``input_path``
    The real path of the input: an upload in its request directory or a file under
    the asset roots.
``label``
    How the client named the input; it replaces the input's path in every string
    of the answer, errors included, and other paths are shown relative to their
    root, so no server path leaks out.
``roots``
    Where the input's dependencies may live (its upload directory, or the asset
    roots); every layer it depends on is vetted before a stage is composed
    (:func:`service.layer_deps.vet_dependencies`).
``options``
    The operation's options (the validated request model as a dict).
``output``
    For operations that produce a layer: ``{"path", "mode", "format"}`` with ``path``
    the real destination; None otherwise.
``given``
    For a path input, the options its request set (None for an upload): a check takes
    the others from the project config governing the file, looked for upward from it
    but never above the asset root it is in (:func:`configured_options`).

and returns a dict ``{"report": ..., "output": ... | None, "timing": ..., ...}`` whose
``report`` is :class:`service.answers.RawJSON`: rendered here, by the library's
renderers, with the paths already relabelled, so that the server copies it into the
answer as it is.  With ``page="html"`` (or ``"text"``, for check) the dict has that
page instead (``"html"``: the CLI's ``--format html`` page), rendered from the
relabelled report (so it names the input as the client did).
A check of a directory (a job of :mod:`service.executor`) is :func:`list_files`,
then :func:`check_one` per file, then :func:`check_summary`.  This module is
imported only by workers: it is the one place the service reaches usd-core.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from pxr import Ar, Sdf, UsdUtils
from pydantic import BaseModel
from pydantic_core import to_json

from service import answers
from service.answers import JSONFile, RawJSON, Relabel
from service.layer_deps import vet_dependencies
from service.sandbox import PathRefused, is_inside
from service.workers import free_after_reply
from usd_xform import __version__
from usd_xform.check import check_file, collect_files
from usd_xform.check.cache import file_digest
from usd_xform.check.matrices import finding_matrices
from usd_xform.check.options import CheckOptions, FixOptions
from usd_xform.check.rules import ALL, all_rules, get_rule
from usd_xform.decompose import decompose_stage
from usd_xform.diff import DiffOptions, diff_files
from usd_xform.diff.html import render_html as render_diff_html
from usd_xform.errors import InputError, UsageError, UsdXformError
from usd_xform.mirror.api import MirrorOptions, measure_file, mirror_file
from usd_xform.mirror.html import render_html as render_mirror_html
from usd_xform.read import open_stage
from usd_xform.report import CheckReport, FileReport, render_json, render_text, sarif_log
from usd_xform.report.html import render_html as render_check_html
from usd_xform.rewrite import parse_targets, rewrite_file
from usd_xform.rewrite.html import render_html as render_rewrite_html

_FAIL_RANK = {"info": 0, "warning": 1, "error": 2}
#: Request fields that are the service's, not the library operation's.
_SERVICE_FIELDS = ("timeout", "output")
#: Check options that shape the answer, not the check of one file.
_ANSWER_FIELDS = ("fail_on", "format", "fix")


#: The jobs that take a path input's project config.
_CONFIGURED = ("check", "check_one")
#: Request options a project config may set: config dest -> request field.
_CONFIG_FIELDS = {"select": "select", "extend_select": "extend_select", "ignore": "ignore",
                  "shear_tolerance": "shear_tolerance", "time": "time", "max_instance_findings": "max_instance_findings",
                  "fail_on": "fail_on"}


def configured_options(input_path: str, roots: Sequence[str], options: dict, given: Sequence[str]) -> dict:
    """``options`` of a check of the file ``input_path`` under the asset ``roots``, with
    what the request did not set (``given``) taken from the project config governing
    the file (:mod:`usd_xform.config`, looked for upward but not above the root the file
    is in), and that config's ``per-path-ignores`` for the file added to ``ignore``."""
    from usd_xform.config import Discovery

    real = os.path.realpath(input_path)
    inside = [r for r in map(os.path.realpath, roots) if real == r or real.startswith(r.rstrip(os.sep) + os.sep)]
    config = Discovery(stop=max(inside, key=len)).config_for(real) if inside else None
    if config is None:
        return options
    merged = dict(options)
    for dest, field in _CONFIG_FIELDS.items():
        if dest in config.values and field not in given:
            merged[field] = config.values[dest] or None if dest == "max_instance_findings" else config.values[dest]
    merged["ignore"] = list(merged.get("ignore") or []) + [c for c in config.ignores_for(real) if c not in (merged.get("ignore") or [])]
    return merged


class RuleNameInvalid(UsdXformError):
    """A ``select``, ``extend_select`` or ``ignore`` entry that names no rule."""

    http_status = 422


def _validate_rule_names(settings: CheckOptions) -> None:
    """Raise :class:`RuleNameInvalid` naming the field of the first unknown rule name
    (before any file is read: a bad name is the request's fault, not the input's)."""
    for option in ("select", "extend_select", "ignore"):
        for name in getattr(settings, option) or ():
            if name.upper() != ALL:
                try:
                    get_rule(name)
                except UsageError as exc:
                    raise RuleNameInvalid(f"{option}: {exc}") from None


def rules() -> list[dict[str, Any]]:
    """Every registered rule's metadata, in code order."""
    return [rule.metadata() for rule in all_rules()]


def operation(job: Callable[..., dict]) -> Callable[..., dict]:
    """Wrap ``job(input_path, label, options, output)`` as an operation job (a job of two
    inputs, diff, is also given ``other=`` the second's path: ``other_path`` and
    ``other_label`` are vetted and relabelled as the first).

    The wrapper vets the input's dependencies (keeping the opened layers alive
    while the job composes and the report is rendered), drops the service-only
    options, relabels the answer and any :class:`usd_xform.errors.UsdXformError`
    message, describes the written layer and renders the job's ``report`` (a model,
    see :data:`_RENDER`): as :class:`service.answers.RawJSON` in ``"report"`` (written
    to ``report_file`` when given, :class:`service.answers.JSONFile`), or with ``page``
    (``html``, ``text``) as that page in ``answer[page]``.  ``"timing"`` says
    where the worker's time went (seconds: ``vet``, the job's own name, ``render``,
    ``worker`` the whole call).
    """

    @functools.wraps(job)
    def run(input_path: str, label: str, roots: Sequence[str], options: dict, output: dict | None = None,
            page: str = "json", report_file: str | None = None, given: list[str] | None = None,
            other_path: str | None = None, other_label: str | None = None) -> dict:
        timing: dict[str, float] = {}
        inputs = [(input_path, label)] + ([(other_path, other_label)] if other_path is not None else [])
        relabel = Relabel(input_path, label, roots, inputs[1:])
        options = {k: v for k, v in options.items() if k not in _SERVICE_FIELDS}
        more = {"other": other_path} if other_path is not None else {}
        with answers.timing(timing, "worker"):
            try:
                for path, name in inputs:
                    if not is_inside(path, roots):  # a directory check's file may be a symlink
                        raise PathRefused(f"{name}: a symlink leads outside the allowed roots")
                if given is not None and job.__name__ in _CONFIGURED:
                    options = configured_options(input_path, roots, options, given)
                with answers.timing(timing, "vet"):
                    layers = [layer for path, name in inputs for layer in vet_dependencies(path, roots, name)]
                with answers.timing(timing, job.__name__):
                    result = job(input_path, label, options, output, **more)
            except UsdXformError as exc:
                exc.args = (relabel.text(str(exc)),)
                if isinstance(getattr(exc, "details", None), dict):
                    exc.details = relabel.value(exc.details)
                raise
            written = result.pop("written", False)
            if written and "beside" in output:
                anchor_beside(output["path"], output["beside"])
            report = result.pop("report")
            answer = relabel.value(result)
            answer["output"] = _describe(output) if written else None
            with answers.timing(timing, "render"):  # while the vetted layers are still open
                render = _RENDER[job.__name__]
                if page == "json":
                    answer["report"] = _handed_over(render.json(report, relabel).encode(), report_file)
                else:
                    answer[page] = render.page(page, report, relabel, {label: input_path})
            free_after_reply(layers, report)
        answer["timing"] = timing
        return answer

    return run


def _handed_over(data: bytes, report_file: str | None) -> RawJSON | JSONFile:
    """``data`` as the answer carries it: in the reply, or in ``report_file`` (a file
    of the request's directory, which the server sends from)."""
    if report_file is None:
        return RawJSON(data)
    with open(report_file, "wb") as handle:
        handle.write(data)
    return JSONFile(report_file)


@operation
def check(input_path: str, label: str, options: dict, output: dict | None) -> dict:
    """``usd-xform check`` on one file: the report (a :class:`_CheckAnswer`), whether it
    fails, and with ``fix`` (and ``output``) the fixed layer."""
    fail_on, report_format, fix = options.pop("fail_on"), options.pop("format"), options.pop("fix")
    fixing = None
    if fix != "none" and output is not None:
        fixing = FixOptions(mode=output["mode"], output=output["path"], unsafe=fix == "unsafe")
    settings = CheckOptions(**options)
    _validate_rule_names(settings)
    file_report = check_file(input_path, settings, fixing, jobs=_cores())
    if file_report.error is not None:
        raise InputError(f"{input_path}: {file_report.error}")
    report = CheckReport.of([file_report])
    return {"report": _CheckAnswer(report, report_format == "sarif"), "failed": _failed(report, fail_on),
            "written": fixing is not None}


def list_files(directory: str, options: dict) -> list[str]:
    """The USD files below ``directory`` that a directory check visits (as
    ``usd-xform check DIR`` does: sorted, hidden directories skipped).

    Raises
    ------
    RuleNameInvalid
        ``options`` select or ignore an unknown rule (before anything is listed).
    """
    _validate_rule_names(_file_check_options(options))
    return collect_files([directory])


def _file_check_options(options: dict) -> CheckOptions:
    """The check options of a directory check's request (its answer's fields left out)."""
    return CheckOptions(**{k: v for k, v in options.items() if k not in _ANSWER_FIELDS})


@operation
def check_one(input_path: str, label: str, options: dict, output: dict | None) -> dict:
    """One file of a directory check: its :class:`usd_xform.report.FileReport` (an
    unreadable file is the report's ``error``, not an exception), as JSON in ``"report"``."""
    return {"report": check_file(input_path, _file_check_options(options), jobs=_cores())}


def check_summary(label: str, reports: list[RawJSON | dict], options: dict) -> dict:
    """The answer of a directory check from its files' reports (in file order: the
    ``"report"`` of :func:`check_one`, or a ``{"file", "error"}`` dict for a file whose
    call failed), shaped as :func:`check`'s."""
    report = CheckReport.of([
        FileReport.model_validate_json(r.data) if isinstance(r, RawJSON) else FileReport.model_validate(r)
        for r in reports
    ])
    body = _CheckAnswer(report, options["format"] == "sarif").json(Relabel(None))
    failed = _failed(report, options["fail_on"])
    return {"report": RawJSON(body.encode()), "failed": failed, "file": label, "output": None}


def _cores() -> int:
    """Processes a check may read a large stage with (``check_file``'s ``jobs``): the
    cores this worker may use; a stage too small to split is read in the worker alone."""
    return len(os.sched_getaffinity(0))


def _failed(report: CheckReport, fail_on: str) -> bool:
    """Whether a finding of ``report`` reaches ``fail_on``."""
    worst = report.worst()
    return fail_on != "never" and worst is not None and worst.rank >= _FAIL_RANK[fail_on]


@dataclass(frozen=True)
class _CheckAnswer:
    """A check's report and whether it is answered as SARIF."""

    report: CheckReport
    sarif: bool

    def json(self, relabel: Relabel) -> str:
        """The report as the library renders it, on one line, relabelled: ``render_json``,
        or the SARIF log of ``render_sarif`` (every rule listed), drawn from the relabelled
        report (its artifact URIs are made of the file names)."""
        if self.sarif:
            return to_json(sarif_log(_relabelled(self, relabel), all_rules(), __version__)).decode()
        return relabel.json(render_json(self.report, indent=None).removesuffix("\n"))


@operation
def decompose(input_path: str, label: str, options: dict, output: dict | None) -> dict:
    """``usd-xform decompose`` on one file: the list of per-prim records."""
    stage = open_stage(input_path)
    return {"report": decompose_stage(stage, prims=options["prims"], time=options["time"], order=options["order"])}


@operation
def mirror(input_path: str, label: str, options: dict, output: dict | None) -> dict:
    """``usd-xform mirror`` on one file: the report, and unless ``dry_run`` the mirrored layer."""
    dry_run = options.pop("dry_run")
    settings = MirrorOptions(**{k: v for k, v in options.items() if v is not None})
    if dry_run or output is None:
        return {"report": measure_file(input_path, settings)}
    return {"report": mirror_file(input_path, settings, output=output["path"], mode=output["mode"]), "written": True}


@operation
def rewrite(input_path: str, label: str, options: dict, output: dict) -> dict:
    """``usd-xform rewrite`` on one file: per target old/new local, op form, residual; the layer."""
    spec = parse_targets({"targets": options["targets"], "time": options["time"]}, source="targets")
    report = rewrite_file(
        input_path, spec, output=output["path"], mode=output["mode"], ops=options["ops"], keep_children=options["keep_children"]
    )
    return {"report": report, "written": True}


@operation
def diff(input_path: str, label: str, options: dict, output: dict | None, other: str) -> dict:
    """``usd-xform diff`` of ``input_path`` (the old version) and ``other`` (the new): the
    report (read in this worker, both versions one after the other), and ``failed``:
    something changed (the command's exit code 1)."""
    report = diff_files(input_path, other, DiffOptions(**options), isolated=False)
    return {"report": report, "failed": report.changed}


@dataclass(frozen=True)
class _Renderer:
    """How an operation's report is answered: ``json(report, relabel)``, its JSON text
    relabelled; and ``pages[page](report, files)``, a page drawn from the report
    relabelled (the input's real path per label in ``files``, for the check's pictures)."""

    json: Callable[[Any, Relabel], str]
    pages: dict[str, Callable[[Any, dict[str, str]], str]] = field(default_factory=dict)

    def page(self, page: str, report: Any, relabel: Relabel, files: dict[str, str]) -> str:
        if page not in self.pages:
            raise InputError(f"format={page}: this operation has no {page} report")
        return self.pages[page](_relabelled(report, relabel), files)


def _relabelled(report: Any, relabel: Relabel) -> Any:
    """``report`` (a model, or a check's :class:`_CheckAnswer`) with its paths relabelled."""
    if not relabel:
        return report.report if isinstance(report, _CheckAnswer) else report
    if isinstance(report, _CheckAnswer):
        return CheckReport.of([_relabelled(file, relabel) for file in report.report.files])
    return type(report).model_validate_json(relabel.json(report.model_dump_json()))


def _check_page(report: CheckReport, files: dict[str, str]) -> str:
    return render_check_html(report, all_rules(), matrices=functools.partial(finding_matrices, files=files))


def _model_json(report: BaseModel, relabel: Relabel) -> str:
    return relabel.json(report.model_dump_json())


#: Per operation job, how its report is answered.
_RENDER: dict[str, _Renderer] = {
    "check": _Renderer(_CheckAnswer.json, {"html": _check_page, "text": lambda report, files: render_text(report)}),
    "check_one": _Renderer(_model_json),
    "decompose": _Renderer(lambda records, relabel: relabel.json(to_json(records).decode())),
    "mirror": _Renderer(_model_json, {"html": lambda report, files: render_mirror_html(report)}),
    "rewrite": _Renderer(_model_json, {"html": lambda report, files: render_rewrite_html(report)}),
    "diff": _Renderer(_model_json, {"html": lambda report, files: render_diff_html(report)}),
}


def anchor_beside(path: str, directory: str) -> None:
    """Rewrite the relative asset paths of the layer at ``path`` so that they resolve
    from ``directory`` to what they resolve to from ``path``'s own directory."""
    layer = Sdf.Layer.FindOrOpen(path)
    here = os.path.dirname(path)

    def remap(asset: str) -> str:
        outer, inner = Ar.SplitPackageRelativePathOuter(asset)
        if not outer.startswith(("./", "../")):
            return asset  # absolute, a search path or a URI: the same from anywhere
        moved = os.path.relpath(os.path.normpath(os.path.join(here, outer)), directory).replace(os.sep, "/")
        moved = moved if moved.startswith("../") else "./" + moved
        return Ar.JoinPackageRelativePath(moved, inner) if inner else moved

    UsdUtils.ModifyAssetPaths(layer, remap)
    layer.Save()


def _describe(output: dict) -> dict:
    """Size, digest and name of the layer written to ``output["path"]``, for
    :class:`service.models.OutputFile` (``written`` keeps the server-side path)."""
    path = output["path"]
    return {
        "filename": os.path.basename(path),
        "format": os.path.splitext(path)[1][1:].lower(),
        "mode": output["mode"],
        "size": os.path.getsize(path),
        "sha256": file_digest(path),
        "written": path,
    }
