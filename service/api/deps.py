"""Dependencies of the routes, as ``Annotated`` aliases (``SettingsDep``, ``PoolDep``, ...).

:func:`staged_input` turns a request body (a multipart upload or a JSON body naming
a path under the asset roots) into a :class:`StagedInput`: a file a worker may open,
the roots its dependencies may live in, and the validated options.  Each request
gets its own directory (uploads, results), removed after the answer.
"""

from __future__ import annotations

import hmac
import shutil
import tempfile
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

from fastapi import Depends, Request
from pydantic import BaseModel, ValidationError

from service.core.config import Settings
from service.errors import RequestInvalid, Unauthorized, UnsupportedMediaType, UploadTooLarge, validation_message
from service.models import PathInput
from service.sandbox import resolve_input
from service.uploads import receive_upload
from service.workers import WorkerPool

def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_pool(request: Request) -> WorkerPool:
    return request.app.state.pool


SettingsDep = Annotated[Settings, Depends(get_settings)]
PoolDep = Annotated[WorkerPool, Depends(get_pool)]


def require_token(request: Request, settings: SettingsDep) -> None:
    """401 unless the request carries ``Authorization: Bearer <one of USD_XFORM_TOKENS>``
    (no check when no tokens are configured)."""
    if not settings.tokens:
        return
    scheme, _, token = request.headers.get("authorization", "").partition(" ")
    if scheme.lower() != "bearer" or not token:
        raise Unauthorized("missing bearer token (Authorization: Bearer <token>)")
    if not any(hmac.compare_digest(token.strip().encode(), known.encode()) for known in settings.tokens):
        raise Unauthorized("invalid bearer token")


@dataclass
class StagedInput:
    """An input ready for a worker, and the request's working directory."""

    path: Path
    label: str
    roots: list[str]
    workdir: Path
    options: Any
    uploaded: bool

    def job_args(self) -> dict[str, Any]:
        """The arguments every job of :mod:`service.jobs` takes."""
        return {
            "input_path": str(self.path),
            "label": self.label,
            "roots": self.roots,
            "options": self.options.model_dump(mode="json"),
        }


def staged_input(options_model: type[BaseModel], request_model: type[BaseModel]) -> Callable:
    """A dependency reading ``options_model`` from an upload or ``request_model`` from JSON."""

    async def dependency(request: Request, settings: SettingsDep) -> AsyncIterator[StagedInput]:
        workdir = Path(tempfile.mkdtemp(prefix="usd-xform-", dir=settings.tmp_dir))
        try:
            yield await _stage(request, settings, workdir, options_model, request_model)
        finally:
            shutil.rmtree(workdir, ignore_errors=True)

    return dependency


async def _stage(
    request: Request,
    settings: Settings,
    workdir: Path,
    options_model: type[BaseModel],
    request_model: type[BaseModel],
) -> StagedInput:
    content_type = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if content_type == "multipart/form-data":
        upload_dir = workdir / "in"
        upload_dir.mkdir()
        upload = await receive_upload(request, upload_dir, settings.max_upload_bytes, settings.max_json_bytes)
        options = _validate(options_model, upload.options or "{}", "options")
        return StagedInput(upload.path, upload.filename, [str(upload_dir)], workdir, options, uploaded=True)
    if content_type == "application/json":
        body = await _read_body(request, settings.max_json_bytes)
        parsed = _validate(request_model, body or b"{}", "body")
        path = resolve_input(parsed.path, settings.asset_roots)
        options = options_model.model_validate(parsed.model_dump(exclude=set(PathInput.model_fields)))
        roots = [str(root) for root in settings.asset_roots]
        return StagedInput(path, parsed.path, roots, workdir, options, uploaded=False)
    raise UnsupportedMediaType(
        "send multipart/form-data with the USD file in 'file', or application/json with a 'path'"
    )


def _validate(model: type[BaseModel], text: str | bytes, where: str) -> BaseModel:
    try:
        return model.model_validate_json(text)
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
