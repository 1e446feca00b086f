"""Dependencies of the routes, as ``Annotated`` aliases (``SettingsDep``, ``PoolDep``, ...).

:func:`staged_input` turns a request body (a multipart upload or a JSON body naming
a path under the asset roots) into a :class:`StagedInput`: a file a worker may open,
the roots its dependencies may live in, and the validated options.  Each request
gets its own directory (uploads, results), removed after the answer.
:func:`stage_job` does the same for ``POST /v1/jobs`` (the operation named in the
body, the directory the job's own, under the state dir).
"""

from __future__ import annotations

import hmac
import shutil
import tempfile
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

from fastapi import Depends, Request
from pydantic import BaseModel, ValidationError

from service.answers import timing
from service.core.config import Settings
from service.errors import RequestInvalid, Unauthorized, UnsupportedMediaType, UploadTooLarge, validation_message
from service.jobrunner import OUTPUT_DIR, UPLOAD_DIR, JobRunner
from service.jobstore import JobStore, owner_of
from service.models import JOB_OPTIONS, JobRequest, PathInput
from service.sandbox import resolve_input
from service.uploads import receive_upload
from service.workers import WorkerPool
from usd_xform.errors import UsageError

def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_pool(request: Request) -> WorkerPool:
    return request.app.state.pool


def get_runner(request: Request) -> JobRunner:
    return request.app.state.runner


def get_store(request: Request) -> JobStore:
    return request.app.state.runner.store


SettingsDep = Annotated[Settings, Depends(get_settings)]
PoolDep = Annotated[WorkerPool, Depends(get_pool)]
RunnerDep = Annotated[JobRunner, Depends(get_runner)]
StoreDep = Annotated[JobStore, Depends(get_store)]


def require_token(request: Request, settings: SettingsDep) -> None:
    """401 unless the request carries ``Authorization: Bearer <one of USD_XFORM_TOKENS>``
    (no check when no tokens are configured)."""
    if not settings.tokens:
        return
    token = _bearer(request)
    if not token:
        raise Unauthorized("missing bearer token (Authorization: Bearer <token>)")
    if not any(hmac.compare_digest(token.encode(), known.encode()) for known in settings.tokens):
        raise Unauthorized("invalid bearer token")


def _bearer(request: Request) -> str:
    scheme, _, token = request.headers.get("authorization", "").partition(" ")
    return token.strip() if scheme.lower() == "bearer" else ""


def get_owner(request: Request, settings: SettingsDep) -> str:
    """Whose jobs a request sees: the hash of its (checked) token; everyone's the
    same (``""``) when no tokens are configured."""
    return owner_of(_bearer(request)) if settings.tokens else ""


OwnerDep = Annotated[str, Depends(get_owner)]


@dataclass
class StagedInput:
    """An input ready for a worker, and the request's working directory."""

    path: Path
    label: str
    roots: list[str]
    workdir: Path
    options: Any
    uploaded: bool
    #: Seconds per part of the request (``upload``, then the worker's parts): ``Server-Timing``.
    timing: dict[str, float] = field(default_factory=dict)
    #: A second input (a diff's new version; ``path`` is the old one): its path and label.
    other: tuple[Path, str] | None = None

    def job_args(self) -> dict[str, Any]:
        """The arguments every job of :mod:`service.jobs` takes (and the second input's);
        ``given`` (a path input's: the options the request set, which win over the project
        config) is None for an upload."""
        args = {
            "input_path": str(self.path),
            "label": self.label,
            "roots": self.roots,
            "options": self.options.model_dump(mode="json"),
            "given": None if self.uploaded else sorted(self.options.model_fields_set),
        }
        if self.other is not None:
            args["other_path"], args["other_label"] = str(self.other[0]), self.other[1]
        return args


def staged_input(options_model: type[BaseModel], request_model: type[BaseModel]) -> Callable:
    """A dependency reading ``options_model`` from an upload or ``request_model`` from JSON."""

    async def dependency(request: Request, settings: SettingsDep) -> AsyncIterator[StagedInput]:
        workdir = Path(tempfile.mkdtemp(prefix="usd-xform-", dir=settings.tmp_dir))
        try:
            yield await _stage(request, settings, workdir, options_model, request_model)
        finally:
            shutil.rmtree(workdir, ignore_errors=True)

    return dependency


#: The file fields of a form with two inputs (a diff: the old and the new version).
PAIR_FIELDS = ("old", "new")


def staged_pair(options_model: type[BaseModel], request_model: type[BaseModel]) -> Callable:
    """A dependency reading two inputs (:data:`PAIR_FIELDS`) and ``options_model`` from a
    form, or ``request_model`` (with ``old`` and ``new`` paths under the asset roots) from JSON."""

    async def dependency(request: Request, settings: SettingsDep) -> AsyncIterator[StagedInput]:
        workdir = Path(tempfile.mkdtemp(prefix="usd-xform-", dir=settings.tmp_dir))
        try:
            if _is_multipart(request):
                parts: dict[str, float] = {}
                with timing(parts, "upload"):
                    upload, upload_dir = await _receive(request, settings, workdir, ("options",), PAIR_FIELDS)
                yield _uploaded_pair(upload, upload_dir, workdir, _validate(options_model, upload.options or "{}", "options"),
                                     parts)
            else:
                parsed = _validate(request_model, await _read_body(request, settings.max_json_bytes) or b"{}", "body")
                yield _path_pair(parsed.old, parsed.new, settings, workdir,
                                 options_model.model_validate(parsed.model_dump(exclude=set(PAIR_FIELDS))))
        finally:
            shutil.rmtree(workdir, ignore_errors=True)

    return dependency


def _uploaded_pair(upload, upload_dir: Path, workdir: Path, options: Any, parts: dict | None = None) -> StagedInput:
    (old, old_name), new = upload.files["old"], upload.files["new"]
    return StagedInput(old, old_name, [str(upload_dir)], workdir, options, uploaded=True, timing=parts or {}, other=new)


def _path_pair(old: str, new: str, settings: Settings, workdir: Path, options: Any) -> StagedInput:
    staged = _path_input(resolve_input(old, settings.asset_roots), old, settings, workdir, options)
    staged.other = (resolve_input(new, settings.asset_roots), new)
    return staged


async def _stage(
    request: Request,
    settings: Settings,
    workdir: Path,
    options_model: type[BaseModel],
    request_model: type[BaseModel],
) -> StagedInput:
    if _is_multipart(request):
        parts: dict[str, float] = {}
        with timing(parts, "upload"):
            upload, upload_dir = await _receive(request, settings, workdir, ("options",))
        options = _validate(options_model, upload.options or "{}", "options")
        return StagedInput(upload.path, upload.filename, [str(upload_dir)], workdir, options, uploaded=True,
                           timing=parts)
    parsed = _validate(request_model, await _read_body(request, settings.max_json_bytes) or b"{}", "body")
    path = resolve_input(parsed.path, settings.asset_roots)
    options = options_model.model_validate(parsed.model_dump(exclude=set(PathInput.model_fields)))
    return _path_input(path, parsed.path, settings, workdir, options)


@dataclass
class StagedJob:
    """The input of a job and the operation to run on it (``directory``: a check of
    every USD file below ``staged.path``)."""

    operation: str
    staged: StagedInput
    directory: bool


#: The file fields of a job's form: ``file``, or a diff's :data:`PAIR_FIELDS`.
_JOB_FILES = ("file", *PAIR_FIELDS)


async def stage_job(request: Request, settings: Settings, directory: Path) -> StagedJob:
    """The input of ``POST /v1/jobs``: an upload (fields ``operation``, ``file``,
    ``options``) kept in ``directory/in``, or a JSON :class:`JobRequest` naming a
    file or, for ``check``, a directory under the asset roots.  The job's working
    directory (where a path input's resulting layer goes) is ``directory/out``."""
    workdir = directory / OUTPUT_DIR
    if _is_multipart(request):
        upload, upload_dir = await _receive(request, settings, directory, ("operation", "options"), _JOB_FILES, required=())
        operation = _job_operation(upload.fields.get("operation"))
        wanted = PAIR_FIELDS if operation == "diff" else ("file",)
        if set(upload.files) != set(wanted):
            raise RequestInvalid(f"a {operation} job's form sends its input in {' and '.join(map(repr, wanted))}")
        options = _validate(JOB_OPTIONS[operation], upload.options or "{}", "options")
        if operation == "diff":
            return StagedJob(operation, _uploaded_pair(upload, upload_dir, workdir, options), directory=False)
        staged = StagedInput(upload.path, upload.filename, [str(upload_dir)], workdir, options, uploaded=True)
        return StagedJob(operation, staged, directory=False)
    parsed: JobRequest = _validate(JobRequest, await _read_body(request, settings.max_json_bytes) or b"{}", "body")
    options = _validate(JOB_OPTIONS[parsed.operation], parsed.options, "options")
    if parsed.operation == "diff":
        return StagedJob(parsed.operation, _path_pair(parsed.old, parsed.new, settings, workdir, options), directory=False)
    path = resolve_input(parsed.path, settings.asset_roots, directories=True)
    whole_directory = path.is_dir()
    if whole_directory and parsed.operation != "check":
        raise UsageError(f"path: {parsed.path} is a directory; only a check job takes a directory")
    if whole_directory and (options.fix != "none" or options.output is not None):
        raise UsageError(f"options.fix: a check of a directory ({parsed.path}) does not fix; send its files one by one")
    return StagedJob(parsed.operation, _path_input(path, parsed.path, settings, workdir, options), whole_directory)


def _job_operation(value: str | None) -> str:
    if value is None:
        raise RequestInvalid(f"the form has no 'operation' field (one of {', '.join(JOB_OPTIONS)})")
    if value.strip() not in JOB_OPTIONS:
        raise RequestInvalid(f"operation: unknown operation '{value}' (expected one of {', '.join(JOB_OPTIONS)})")
    return value.strip()


def _is_multipart(request: Request) -> bool:
    """True for a form, False for JSON; 415 for anything else."""
    content_type = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if content_type not in ("multipart/form-data", "application/json"):
        raise UnsupportedMediaType(
            "send multipart/form-data with the USD file in 'file', or application/json with a 'path'"
        )
    return content_type == "multipart/form-data"


async def _receive(request: Request, settings: Settings, workdir: Path, fields: tuple[str, ...],
                   files: tuple[str, ...] = ("file",), required: tuple[str, ...] | None = None):
    """The form's upload (its file fields ``files``, ``required`` of them: default all),
    streamed into ``workdir/in``, and that directory."""
    upload_dir = workdir / UPLOAD_DIR
    upload_dir.mkdir()
    upload = await receive_upload(request, upload_dir, settings.max_upload_bytes, settings.max_json_bytes, fields, files,
                                  required)
    return upload, upload_dir


def _path_input(path: Path, label: str, settings: Settings, workdir: Path, options: Any) -> StagedInput:
    return StagedInput(path, label, [str(root) for root in settings.asset_roots], workdir, options, uploaded=False)


def _validate(model: type[BaseModel], value: str | bytes | dict, where: str) -> Any:
    try:
        return model.model_validate(value) if isinstance(value, dict) else model.model_validate_json(value)
    except ValidationError as exc:
        raise RequestInvalid(f"{where}: {validation_message(exc.errors())}") from None


async def _read_body(request: Request, limit: int) -> bytes:
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise UploadTooLarge(f"JSON body exceeds the limit of {limit} bytes (USD_XFORM_MAX_JSON_BYTES)")
        chunks.append(chunk)
    return b"".join(chunks)
