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

and returns a JSON-ready dict ``{"report": ..., "output": ... | None, ...}``.  With
``html=True`` the dict also has ``"html"``: the report as the CLI's ``--format html``
page, rendered from the relabelled report (so it names the input as the client did).
A check of a directory (a job of :mod:`service.executor`) is :func:`list_files`,
then :func:`check_one` per file, then :func:`check_summary`.  This module is
imported only by workers: it is the one place the service reaches usd-core.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from collections.abc import Callable, Sequence
from typing import Any

from pxr import Ar, Sdf, UsdUtils

from service.layer_deps import vet_dependencies
from service.sandbox import PathRefused, is_inside
from usd_xform.check import check_file, collect_files
from usd_xform.check.matrices import finding_matrices
from usd_xform.check.options import CheckOptions, FixOptions
from usd_xform.check.rules import ALL, all_rules, get_rule
from usd_xform.decompose import decompose_stage
from usd_xform.errors import InputError, UsageError, UsdXformError
from usd_xform.mirror.api import MirrorOptions, MirrorReport, measure_file, mirror_file
from usd_xform.mirror.html import render_html as render_mirror_html
from usd_xform.read import open_stage
from usd_xform.report import CheckReport, FileReport, render_sarif
from usd_xform.report.html import render_html as render_check_html
from usd_xform.rewrite import RewriteReport, parse_targets, rewrite_file
from usd_xform.rewrite.html import render_html as render_rewrite_html

_FAIL_RANK = {"info": 0, "warning": 1, "error": 2}
#: Request fields that are the service's, not the library operation's.
_SERVICE_FIELDS = ("timeout", "output")
#: Check options that shape the answer, not the check of one file.
_ANSWER_FIELDS = ("fail_on", "format", "fix")


class RuleNameInvalid(UsdXformError):
    """A ``select``, ``extend_select`` or ``ignore`` entry that names no rule."""

    http_status = 422


def _validate_rule_names(settings: CheckOptions) -> None:
    """Raise :class:`RuleNameInvalid` naming the field of the first unknown rule name
    (before any file is read: a bad name is the request's fault, not the input's)."""
    for field in ("select", "extend_select", "ignore"):
        for name in getattr(settings, field) or ():
            if name.upper() != ALL:
                try:
                    get_rule(name)
                except UsageError as exc:
                    raise RuleNameInvalid(f"{field}: {exc}") from None


def rules() -> list[dict[str, Any]]:
    """Every registered rule's metadata, in code order."""
    return [rule.metadata() for rule in all_rules()]


def operation(job: Callable[..., dict]) -> Callable[..., dict]:
    """Wrap ``job(input_path, label, options, output)`` as an operation job.

    The wrapper vets the input's dependencies (keeping the opened layers alive
    while the job composes and the page is drawn), drops the service-only options,
    relabels the answer and any :class:`usd_xform.errors.UsdXformError` message,
    describes the written layer and, with ``html``, renders the report page.
    """

    @functools.wraps(job)
    def run(input_path: str, label: str, roots: Sequence[str], options: dict, output: dict | None = None,
            html: bool = False) -> dict:
        relabel = functools.partial(_relabel, input_path=input_path, label=label, roots=roots)
        options = {k: v for k, v in options.items() if k not in _SERVICE_FIELDS}
        try:
            if not is_inside(input_path, roots):  # a directory check's file may be a symlink
                raise PathRefused(f"{label}: a symlink leads outside the allowed roots")
            layers = vet_dependencies(input_path, roots, label)
            result = job(input_path, label, options, output)
        except UsdXformError as exc:
            exc.args = (relabel(str(exc)),)
            if isinstance(getattr(exc, "details", None), dict):
                exc.details = relabel(exc.details)
            raise
        written = result.pop("written", False)
        if written and "beside" in output:
            anchor_beside(output["path"], output["beside"])
        answer = relabel(result)
        answer["output"] = _describe(output) if written else None
        if html:  # while the vetted layers are still open
            answer["html"] = _HTML[job.__name__](answer, {label: input_path})
        del layers
        answer.pop("fixed", None)
        return answer

    return run


@operation
def check(input_path: str, label: str, options: dict, output: dict | None) -> dict:
    """``usd-xform check`` on one file: the JSON (or SARIF) report, whether it fails,
    and with ``fix`` (and ``output``) the fixed layer."""
    fail_on, report_format, fix = options.pop("fail_on"), options.pop("format"), options.pop("fix")
    fixing = None
    if fix != "none" and output is not None:
        fixing = FixOptions(mode=output["mode"], output=output["path"], unsafe=fix == "unsafe")
    settings = CheckOptions(**options)
    _validate_rule_names(settings)
    file_report = check_file(input_path, settings, fixing)
    if file_report.error is not None:
        raise InputError(f"{input_path}: {file_report.error}")
    return {**_check_answer(CheckReport.of([file_report]), fail_on, report_format), "written": fixing is not None,
            "fixed": [f.model_dump(mode="json") for f in file_report.fixed]}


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
    """One file of a directory check: its :class:`usd_xform.report.FileReport` as a
    dict (an unreadable file is the report's ``error``, not an exception)."""
    settings = _file_check_options(options)
    return check_file(input_path, settings).model_dump(mode="json")


def check_summary(label: str, reports: list[dict], options: dict) -> dict:
    """The answer of a directory check from its files' reports (in file order),
    shaped as :func:`check`'s."""
    report = CheckReport.of([FileReport.model_validate(r) for r in reports])
    return {**_check_answer(report, options["fail_on"], options["format"]), "file": label, "output": None}


def _check_answer(report: CheckReport, fail_on: str, report_format: str) -> dict:
    """``report`` as JSON (or SARIF) and whether a finding reaches ``fail_on``."""
    worst = report.worst()
    failed = fail_on != "never" and worst is not None and worst.rank >= _FAIL_RANK[fail_on]
    if report_format == "sarif":
        body: Any = json.loads(render_sarif(report, all_rules()))
    else:
        body = report.model_dump(mode="json")
    return {"report": body, "failed": failed}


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
        return {"report": measure_file(input_path, settings).model_dump(mode="json")}
    report = mirror_file(input_path, settings, output=output["path"], mode=output["mode"])
    return {"report": report.model_dump(mode="json"), "written": True}


@operation
def rewrite(input_path: str, label: str, options: dict, output: dict) -> dict:
    """``usd-xform rewrite`` on one file: per target old/new local, op form, residual; the layer."""
    spec = parse_targets({"targets": options["targets"], "time": options["time"]}, source="targets")
    report = rewrite_file(
        input_path, spec, output=output["path"], mode=output["mode"], ops=options["ops"], keep_children=options["keep_children"]
    )
    return {"report": report.model_dump(mode="json"), "written": True}


def _check_html(answer: dict, files: dict[str, str]) -> str:
    findings = answer["report"].get("findings")
    if findings is None:  # SARIF was asked for: the route refuses html with it
        raise InputError("format=html needs the JSON report")
    output = answer["output"]["filename"] if answer.get("output") else None
    file = FileReport(file=next(iter(files)), findings=findings, fixed=answer["fixed"], output=output)
    report = CheckReport.of([file])
    return render_check_html(report, all_rules(), matrices=functools.partial(finding_matrices, files=files))


#: Per operation, its ``--format html`` page from the relabelled answer (and, for the
#: check's pictures, the input's real path per label).
_HTML: dict[str, Callable[[dict, dict[str, str]], str]] = {
    "check": _check_html,
    "mirror": lambda answer, files: render_mirror_html(MirrorReport.model_validate(answer["report"])),
    "rewrite": lambda answer, files: render_rewrite_html(RewriteReport.model_validate(answer["report"])),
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
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return {
        "filename": os.path.basename(path),
        "format": os.path.splitext(path)[1][1:].lower(),
        "mode": output["mode"],
        "size": os.path.getsize(path),
        "sha256": digest.hexdigest(),
        "written": path,
    }


def _relabel(value: Any, input_path: str, label: str, roots: Sequence[str]) -> Any:
    """``value`` with the input's path shown as ``label`` and other paths shown
    relative to their root (the upload directory or an asset root)."""
    prefixes = sorted((root.rstrip(os.sep) + os.sep for root in roots), key=len, reverse=True)

    def replace(text: str) -> str:
        text = text.replace(input_path, label)
        for prefix in prefixes:
            text = text.replace(prefix, "")
        return text

    return _map_strings(value, replace)


def _map_strings(value: Any, fn: Callable[[str], str]) -> Any:
    if isinstance(value, str):
        return fn(value)
    if isinstance(value, dict):
        return {fn(k) if isinstance(k, str) else k: _map_strings(v, fn) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_map_strings(v, fn) for v in value]
    return value
