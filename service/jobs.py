"""The operations as run inside a worker process (see :mod:`service.workers`).

Each job takes plain, picklable arguments, the same for every operation:

``input_path``
    The real path of the input: an upload in its request directory or a file under
    the asset roots.
``label``
    How the client named the input; it replaces the request directory in every
    string of the report, so no server path leaks into an answer.
``roots``
    Where the input's dependencies may live (its upload directory, or the asset
    roots); every layer it depends on is vetted before a stage is composed
    (:func:`service.layer_deps.vet_dependencies`).
``options``
    The operation's options as a dict (the validated request model).
``output``
    For operations that produce a layer: ``{"path", "mode", "format"}`` with ``path``
    the real destination, or None.

and returns a JSON-ready dict ``{"report": ..., "output": ... | None, ...}``.  This
module is imported only by workers: it is the one place the service reaches usd-core.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Sequence
from typing import Any

from service.layer_deps import vet_dependencies
from usd_xform.check import check_file
from usd_xform.check.options import CheckOptions as LibraryCheckOptions
from usd_xform.check.options import FixOptions
from usd_xform.check.rules import all_rules
from usd_xform.decompose import decompose_stage
from usd_xform.errors import InputError
from usd_xform.mirror.api import MirrorOptions, measure_file, mirror_file
from usd_xform.read import open_stage
from usd_xform.report import CheckReport, render_sarif
from usd_xform.report.models import FileReport

_FAIL_RANK = {"info": 0, "warning": 1, "error": 2}


def rules() -> list[dict[str, Any]]:
    """Every registered rule's metadata, in code order."""
    return [rule.metadata() for rule in all_rules()]


def check(input_path: str, label: str, roots: Sequence[str], options: dict, output: dict | None = None) -> dict:
    """``usd-xform check`` on one file: the JSON (or SARIF) report, whether it fails,
    and with ``output`` (``fix`` set) the fixed layer."""
    layers = vet_dependencies(input_path, roots, label)
    fail_on, report_format, fix = options.pop("fail_on"), options.pop("format"), options.pop("fix")
    for key in ("timeout", "output"):
        options.pop(key, None)
    fixing = None
    if fix != "none" and output is not None:
        fixing = FixOptions(mode=output["mode"], output=output["path"], unsafe=fix == "unsafe")
    file_report = check_file(input_path, LibraryCheckOptions(**options), fixing)
    del layers
    if file_report.error is not None:
        raise InputError(f"{label}: {file_report.error}")
    report = CheckReport.of([file_report])
    worst = report.worst()
    failed = fail_on != "never" and worst is not None and worst.rank >= _FAIL_RANK[fail_on]
    if report_format == "sarif":
        body: Any = json.loads(render_sarif(report, all_rules()))
    else:
        body = report.model_dump(mode="json")
    result = _relabel({"report": body, "failed": failed}, input_path, label)
    result["output"] = _written(output) if fixing is not None else None
    return result


def decompose(input_path: str, label: str, roots: Sequence[str], options: dict) -> dict:
    """``usd-xform decompose`` on one file: the list of per-prim records."""
    layers = vet_dependencies(input_path, roots, label)
    stage = open_stage(input_path)
    records = decompose_stage(stage, prims=options.get("prims"), time=options.get("time"), order=options.get("order"))
    del stage, layers
    return _relabel({"report": records, "output": None}, input_path, label)


def mirror(input_path: str, label: str, roots: Sequence[str], options: dict, output: dict | None = None) -> dict:
    """``usd-xform mirror`` on one file: the report, and unless ``dry_run`` the mirrored layer."""
    layers = vet_dependencies(input_path, roots, label)
    dry_run = options.pop("dry_run")
    for key in ("timeout", "output"):
        options.pop(key, None)
    settings = MirrorOptions(**{k: v for k, v in options.items() if v is not None})
    if dry_run or output is None:
        report = measure_file(input_path, settings)
    else:
        report = mirror_file(input_path, settings, output=output["path"], mode=output["mode"])
    del layers
    result = _relabel({"report": report.model_dump(mode="json")}, input_path, label)
    result["output"] = None if dry_run or output is None else _written(output)
    return result


def _written(output: dict) -> dict:
    """Size, digest and name of the layer written to ``output["path"]``, for
    :class:`service.models.OutputFile` (``written`` keeps the server-side path)."""
    path, mode = output["path"], output["mode"]
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return {
        "filename": os.path.basename(path),
        "format": os.path.splitext(path)[1][1:].lower(),
        "mode": mode,
        "size": os.path.getsize(path),
        "sha256": digest.hexdigest(),
        "written": path,
    }


def _relabel(value: Any, input_path: str, label: str) -> Any:
    """``value`` with the input's path shown as ``label`` and its directory left out."""
    directory = os.path.dirname(input_path) + os.sep
    replace: Callable[[str], str] = lambda text: text.replace(input_path, label).replace(directory, "")  # noqa: E731
    return _map_strings(value, replace)


def _map_strings(value: Any, fn: Callable[[str], str]) -> Any:
    if isinstance(value, str):
        return fn(value)
    if isinstance(value, dict):
        return {fn(k) if isinstance(k, str) else k: _map_strings(v, fn) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_map_strings(v, fn) for v in value]
    return value
