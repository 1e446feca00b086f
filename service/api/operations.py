"""What every operation route does: run its job in a worker, shape the answer.

Routes stay thin: they declare their options model and call :func:`run_job`; the
OpenAPI request body (JSON with ``path`` or a multipart upload) comes from
:func:`request_body`.
"""

from __future__ import annotations

import base64
import shutil
import tempfile
from pathlib import Path
from typing import Annotated, Any, Literal

from fastapi import Query, Response
from fastapi.responses import FileResponse, HTMLResponse, PlainTextResponse, StreamingResponse
from pydantic import BaseModel
from starlette.background import BackgroundTask

from service.answers import JSONAnswer, answer_json, server_timing, timing
from service.api.deps import StagedInput
from service.core.config import Settings
from service.errors import ErrorBody
from service.jobrunner import REPORT_FILE
from service.models import OutputSpec
from service.sandbox import resolve_output
from service.workers import WorkerPool
from usd_xform.errors import UsageError

#: Error answers every operation may give (documented in the OpenAPI document).
ERROR_RESPONSES: dict[int | str, dict[str, Any]] = {
    status: {"model": ErrorBody, "description": description}
    for status, description in {
        400: "options that do not make sense together",
        401: "missing or invalid bearer token (when USD_XFORM_TOKENS is set)",
        403: "a path, or a dependency of the input, outside the asset roots / the upload",
        404: "no such file under the asset roots",
        413: "upload larger than USD_XFORM_MAX_UPLOAD_BYTES, JSON larger than USD_XFORM_MAX_JSON_BYTES",
        415: "not a USD file, or neither multipart nor JSON",
        422: "unreadable or malformed input, a missing field, a worker that crashed on the input",
        503: "every worker busy and the queue full",
        504: "the request ran past its timeout (its worker was replaced)",
    }.items()
}


#: Media types of downloads (usdz has a registered one; the others are USD's customary ones).
MEDIA_TYPES = {
    "usdz": "model/vnd.usdz+zip",
    "usda": "model/vnd.usda",
    "usdc": "model/vnd.usdc",
    "usd": "model/vnd.usd",
}

#: The ``?download=true`` answer of operations that produce a layer.
DOWNLOAD_RESPONSE: dict[int | str, dict[str, Any]] = {
    200: {
        "description": "the report as JSON, or with `download=true` the resulting layer "
        "(Content-Disposition: attachment)",
        "content": {media: {"schema": {"type": "string", "format": "binary"}} for media in MEDIA_TYPES.values()},
    }
}


#: The ``?format=`` query parameter of check, mirror and rewrite.
ReportFormat = Annotated[
    Literal["json", "html"],
    Query(description="`html`: answer with the report as one self-contained HTML page (text/html) "
                      "instead of JSON; a layer produced must then go to `output.path`"),
]

#: The report pages (``?format=html``, check's ``?format=text``): media type and
#: what the 200 answer's description says of them.
PAGES: dict[str, tuple[str, str]] = {
    "html": ("text/html", "with `format=html` the report page"),
    "text": ("text/plain", "with `format=text` the text report"),
}


def with_pages(responses: dict[int | str, dict[str, Any]], *pages: str) -> dict[int | str, dict[str, Any]]:
    """``responses`` with the report ``pages`` (default html) added to the 200 answer's media types."""
    ok = dict(responses[200])
    for page in pages or ("html",):
        media, note = PAGES[page]
        content = {**ok["content"], media: {"schema": {"type": "string"}}}
        ok = {**ok, "description": f"{ok['description']}; {note}", "content": content}
    return {**responses, 200: ok}


def request_body(
    options_model: type[BaseModel] | str, request_model: type[BaseModel], fields: dict[str, Any] | None = None
) -> dict[str, Any]:
    """``openapi_extra`` declaring both ways to send an operation's input: JSON
    (``request_model``) or a form with ``file``, the options as JSON (described by
    ``options_model`` or its name) and the required text ``fields`` given."""
    options = options_model if isinstance(options_model, str) else options_model.__name__
    return {
        "requestBody": {
            "required": True,
            "content": {
                "application/json": {"schema": {"$ref": f"#/components/schemas/{request_model.__name__}"}},
                "multipart/form-data": {
                    "schema": {
                        "type": "object",
                        "required": [*(fields or {}), "file"],
                        "properties": {
                            **(fields or {}),
                            "file": {"type": "string", "format": "binary", "description": "a .usda/.usdc/.usdz/.usd file"},
                            "options": {
                                "type": "string",
                                "description": f"JSON object: {options}",
                                "contentMediaType": "application/json",
                            },
                        },
                    },
                    "encoding": {"options": {"contentType": "application/json"}},
                },
            },
        }
    }


async def run_job(pool: WorkerPool, job: str, staged: StagedInput, **extra: Any) -> dict[str, Any]:
    """Run :mod:`service.jobs`' ``job`` on ``staged`` in a worker; returns the job's dict
    (its report rendered, written to the request directory: :class:`service.answers.JSONFile`).
    The worker's timing goes to ``staged.timing``, with ``handover``: the rest of the
    call (queue, pipe)."""
    report_file = str(staged.workdir / REPORT_FILE)
    with timing(staged.timing, "handover"):
        result = await pool.run(f"service.jobs:{job}", timeout=staged.options.timeout, **staged.job_args(),
                                report_file=report_file, **extra)
    worker = result.pop("timing", {})
    handover = staged.timing.pop("handover") - worker.get("worker", 0.0)
    staged.timing.update({**worker, "handover": handover})
    result["file"] = staged.label
    return result


def json_answer(model: type[BaseModel], result: dict[str, Any], staged: StagedInput) -> Response:
    """``result`` as ``model``'s JSON (its rendered report copied in, see
    :func:`service.answers.answer_json`), with the request's ``Server-Timing``."""
    with timing(staged.timing, "respond"):
        answer = answer_json(model, result)
    return streamed(answer, timing_headers(staged))


def streamed(answer: JSONAnswer, headers: dict[str, str] | None = None) -> StreamingResponse:
    """``answer`` sent as it is read (its report file in blocks), with its length."""
    return StreamingResponse(answer, media_type="application/json",
                             headers={"Content-Length": str(answer.size), **(headers or {})})


def timing_headers(staged: StagedInput) -> dict[str, str]:
    """``Server-Timing``: where the request's time went (upload, vet, the operation,
    render, worker, handover, respond)."""
    return {"Server-Timing": server_timing(staged.timing)}


def plan_output(
    staged: StagedInput, spec: OutputSpec | None, settings: Settings, operation: str, download: bool = False
) -> dict[str, str]:
    """Where a job writes its resulting layer: ``{"path", "mode", "format"}``.

    With ``spec.path`` the destination is under the asset roots (403 outside); else
    the result goes to the request directory to be returned: beside an upload (so
    relative asset paths keep their meaning), or, for a path input, with ``beside``
    set to the input's directory (the job anchors its relative asset paths there, as
    if the result were written next to the input).

    Raises
    ------
    UsageError
        An overlay that would sublayer a temporary upload (or be returned for a path
        input, its sublayer path being relative to where it is written), an output
        path that is the input, a format that contradicts the path's extension, a
        download of a layer written to ``output.path``.
    """
    spec = spec or OutputSpec()
    if spec.path is not None and download:
        raise UsageError("download: the layer is written to output.path; omit one of them")
    if spec.path is not None:
        if staged.uploaded and spec.mode == "overlay":
            raise UsageError("output.path: an overlay of an upload would sublayer a temporary file; omit output.path to get it back")
        dest = resolve_output(spec.path, settings.asset_roots)
        if dest == staged.path:
            raise UsageError(f"output.path: {spec.path} is the input itself")
        suffix = dest.suffix.lower()[1:]
        if spec.format is not None and spec.format.value != suffix:
            raise UsageError(f"output.format {spec.format.value} contradicts the extension of {spec.path}")
        return {"path": str(dest), "mode": spec.mode, "format": suffix}
    if not staged.uploaded and spec.mode == "overlay":
        raise UsageError("output.path: an overlay of a path input must be written under the asset roots (set output.path)")
    fmt = spec.format.value if spec.format is not None else staged.path.suffix.lower()[1:]
    folder = staged.path.parent if staged.uploaded else staged.workdir
    plan = {"path": str(folder / f"{staged.path.stem}.{operation}.{fmt}"), "mode": spec.mode, "format": fmt}
    if not staged.uploaded and fmt != "usdz":
        plan["beside"] = str(staged.path.parent)  # anchor its relative paths as if written next to the input
    return plan


def refuse_download(download: bool) -> None:
    """400 for ``?download=true`` on a request that produces no layer."""
    if download:
        raise UsageError("download: this request produces no layer (check needs fix; mirror without dry_run)")


def refuse_page_without_path(page: str | None, writes: bool, spec: OutputSpec | None, download: bool) -> None:
    """400 for ``?format=html`` (or ``text``) where the answer would have to carry the layer too."""
    if page is None:
        return
    if download:
        raise UsageError(f"format={page} answers with the report page; download=true answers with the layer: ask one")
    if writes and (spec is None or spec.path is None):
        raise UsageError(f"format={page}: the page cannot carry the resulting layer; set output.path "
                         "(written under the asset roots) or ask format=json")


#: The answer classes of the report pages (``?format=html``, check's ``?format=text``).
PAGE_RESPONSES: dict[str, type[Response]] = {"html": HTMLResponse, "text": PlainTextResponse}


async def run_layer_job(
    pool: WorkerPool, job: str, staged: StagedInput, settings: Settings, download: bool, *, writes: bool, label: str,
    model: type[BaseModel], report_format: str = "json",
) -> Response:
    """Run an operation that produces a layer when ``writes`` (named ``<stem>.<label>.<fmt>``)
    and answer with :func:`respond` (``model``'s JSON); without ``writes``, ``download`` is
    refused.  With ``report_format`` ``html`` (or ``text``) the answer is that report page
    (rendered in the worker, :func:`service.jobs.operation`)."""
    spec = getattr(staged.options, "output", None)  # diff's options have none: it writes no layer
    page = None if report_format == "json" else report_format
    refuse_page_without_path(page, writes, spec, download)
    if writes:
        output = plan_output(staged, spec, settings, label, download)
    else:
        refuse_download(download)
        output = None
    result = await run_job(pool, job, staged, output=output, page=report_format)
    if page is not None:
        failed = result.get("failed")
        headers = timing_headers(staged)
        if failed is not None:
            headers["X-Usd-Xform-Failed"] = str(bool(failed)).lower()
        return PAGE_RESPONSES[page](result[page], headers=headers)
    return respond(result, staged, spec, download, model)


def respond(
    result: dict[str, Any], staged: StagedInput, spec: OutputSpec | None, download: bool, model: type[BaseModel]
) -> Response:
    """The answer of a job: ``model``'s JSON (the layer inline as base64, or the path it
    was written to) or, with ``download``, the layer itself as an attachment."""
    output = result.get("output")
    if output is not None:
        written = Path(output.pop("written"))
        if spec is not None and spec.path is not None:
            output["path"] = spec.path
        elif download:
            folder = Path(tempfile.mkdtemp(prefix="usd-xform-download-", dir=staged.workdir.parent))
            kept = Path(shutil.move(written, folder / output["filename"]))
            return layer_download(kept, output, BackgroundTask(shutil.rmtree, folder, ignore_errors=True))
        else:
            with timing(staged.timing, "respond"):
                with_layer_inline(result, written)
    return json_answer(model, result, staged)


def layer_download(path: Path, output: dict[str, Any], background: BackgroundTask | None = None) -> FileResponse:
    """The layer at ``path`` as the whole answer (an attachment), described by ``output``."""
    return FileResponse(
        path,
        media_type=MEDIA_TYPES.get(output["format"], "application/octet-stream"),
        filename=output["filename"],
        headers={"X-Usd-Xform-Sha256": output["sha256"]},
        background=background,
    )


def with_layer_inline(result: dict[str, Any], path: Path) -> dict[str, Any]:
    """``result`` with the layer at ``path`` inline as ``output.content_base64``."""
    result["output"]["content_base64"] = base64.b64encode(path.read_bytes()).decode("ascii")
    return result
