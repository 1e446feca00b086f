"""Errors as HTTP answers: ``{"detail": "<one line>", "error": "<kind>", ...}``.

A :class:`usd_xform.errors.UsdXformError` (raised in the server or, through
:class:`service.workers.JobError`, in a worker) answers its ``http_status`` with
its one-line message; worker failures (timeout 504, crash 422, full queue 503)
answer theirs.  A refused request never gets a traceback.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field

from service.workers import PoolError
from usd_xform.errors import UsdXformError


class ErrorBody(BaseModel):
    """The body of every 4xx/5xx answer."""

    detail: str = Field(description="one line naming what went wrong and where")
    error: str = Field(description="kind of error, e.g. InputError, PathRefused, JobTimeout")
    not_opened: list[dict[str, str]] | None = Field(
        default=None, description="dependencies outside the allowed roots that were not opened"
    )


class UploadTooLarge(UsdXformError):
    http_status = 413


class UnsupportedMediaType(UsdXformError):
    http_status = 415


class RequestInvalid(UsdXformError):
    """A request body that does not fit the operation (missing field, bad JSON, ...)."""

    http_status = 422


class Unauthorized(UsdXformError):
    http_status = 401


class JobNotFound(UsdXformError):
    """No such job for this token (never created, removed, expired, or another token's)."""

    http_status = 404


class JobNotFinished(UsdXformError):
    """The job's result was asked for before it succeeded (queued, running, cancelled)."""

    http_status = 409


class TooManyJobs(UsdXformError):
    """The token already has USD_XFORM_MAX_JOBS_PER_TOKEN unfinished jobs."""

    http_status = 429


#: Seconds a client should wait before retrying, for the statuses that say "later".
RETRY_AFTER = {429: "5", 503: "1"}


def error_response(status: int, kind: str, message: str, details: Any = None) -> JSONResponse:
    body = ErrorBody(detail=message, error=kind)
    if isinstance(details, dict):
        body.not_opened = details.get("not_opened")
    headers = {"WWW-Authenticate": "Bearer"} if status == 401 else None
    if status in RETRY_AFTER:
        headers = {"Retry-After": RETRY_AFTER[status]}
    return JSONResponse(body.model_dump(exclude_none=True), status_code=status, headers=headers)


def install(app: FastAPI) -> None:
    """Register the handlers that turn the errors above into answers."""

    @app.exception_handler(UsdXformError)
    async def _usd_xform_error(request: Request, exc: UsdXformError) -> JSONResponse:
        return error_response(exc.http_status, type(exc).__name__, str(exc), getattr(exc, "details", None))

    @app.exception_handler(PoolError)
    async def _pool_error(request: Request, exc: PoolError) -> JSONResponse:
        return error_response(exc.http_status, exc.kind, str(exc), exc.details)

    @app.exception_handler(RequestValidationError)
    async def _validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
        return error_response(422, "RequestInvalid", validation_message(exc.errors()))


def validation_message(errors: list[dict]) -> str:
    """One line out of pydantic's error list: ``field.sub: message; ...``."""
    parts = []
    for err in errors[:5]:
        where = ".".join(str(p) for p in err.get("loc", ()) if p not in ("body",)) or "body"
        parts.append(f"{where}: {err.get('msg', 'invalid')}")
    return "; ".join(parts)
