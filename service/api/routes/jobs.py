"""``/v1/jobs``: the operations as asynchronous jobs, kept across restarts.

``POST /v1/jobs`` queues an operation (202, ``Location: /v1/jobs/{id}``);
``GET /v1/jobs/{id}`` says where it is; ``GET /v1/jobs/{id}/result`` answers what
the synchronous endpoint would have; ``DELETE /v1/jobs/{id}`` cancels it (or
removes a finished one); ``GET /v1/jobs`` lists the caller's.  A job belongs to
the token that created it: any other token gets 404.
"""

from __future__ import annotations

import asyncio
import shutil
import time
import uuid
from datetime import UTC, datetime
from pathlib import Path
from typing import Annotated, Any

from fastapi import APIRouter, Query, Request, Response
from fastapi.responses import JSONResponse

from service.answers import JSONAnswer, answer_json
from service.api.deps import OwnerDep, RunnerDep, SettingsDep, StoreDep, stage_job
from service.api.operations import (
    ERROR_RESPONSES,
    MEDIA_TYPES,
    layer_download,
    plan_output,
    request_body,
    streamed,
    with_layer_inline,
)
from service.core.config import Settings
from service.errors import ErrorBody, JobNotFinished, JobNotFound, TooManyJobs
from service.executor import JobSpec
from service.jobrunner import OUTPUT_DIR, read_result
from service.jobstore import UNFINISHED, JobRecord, JobStore
from service.models import JOB_OPTIONS, CheckResponse, Job, JobList, JobRequest, OperationResponse
from service.workers import JobError
from usd_xform.errors import UsageError

router = APIRouter(prefix="/jobs", tags=["jobs"])

#: The file name each operation gives the layer it produces (as the synchronous endpoints do).
_LAYER_LABELS = {"check": "fixed", "mirror": "mirrored", "rewrite": "rewritten"}

_JOB_ERRORS: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorBody, "description": "no such job for this token (never created, removed or expired)"},
}


@router.post(
    "",
    status_code=202,
    response_model=Job,
    summary="Queue an operation as a job",
    description="The operation (`check`, `mirror`, `rewrite`, `decompose`, `diff`) with its input and options, "
    "as JSON (`operation`, `path` under the asset roots, `options`; for `check` the path may be a "
    "directory: every USD file below it) or as a multipart form (`operation`, `file`, `options`); a `diff` "
    "names its two versions in `old` and `new` instead (paths, or the form's two files). "
    "Answers 202 with the job and `Location: /v1/jobs/{id}`; the job runs in a worker under "
    "USD_XFORM_JOB_TIMEOUT (per file) and survives a restart of the service.",
    responses={
        **ERROR_RESPONSES,
        429: {"model": ErrorBody, "description": "the token has USD_XFORM_MAX_JOBS_PER_TOKEN unfinished jobs"},
    },
    openapi_extra=request_body(
        "the operation's options (CheckOptions, MirrorOptions, RewriteOptions, DecomposeOptions or DiffOptions)",
        JobRequest,
        {"operation": {"type": "string", "enum": list(JOB_OPTIONS), "description": "the operation to run"}},
    ),
)
async def submit_job(request: Request, settings: SettingsDep, store: StoreDep, runner: RunnerDep, owner: OwnerDep):
    job_id = uuid.uuid4().hex
    directory = store.directory(job_id)
    (directory / OUTPUT_DIR).mkdir(parents=True)
    try:
        job = await stage_job(request, settings, directory)
        staged, options = job.staged, job.staged.options
        output = None
        if job.operation in _LAYER_LABELS and _writes(job.operation, options):
            output = plan_output(staged, options.output, settings, _LAYER_LABELS[job.operation])
        timeout = min(options.timeout or settings.job_timeout, settings.job_timeout)
        spec = JobSpec(job.operation, {**staged.job_args(), "output": output}, timeout, job.directory)
        record = JobRecord(
            id=job_id, owner=owner, operation=job.operation, label=staged.label, spec=spec.to_dict(), state="queued",
            done=0, total=None, created=time.time(), started=None, finished=None, attempts=0, error=None, result_bytes=None,
        )
        if not await store.add(record, settings.max_jobs_per_token):
            raise TooManyJobs(
                f"this token has {settings.max_jobs_per_token} unfinished jobs (USD_XFORM_MAX_JOBS_PER_TOKEN); "
                "wait for one to end or cancel one"
            )
    except BaseException:
        shutil.rmtree(directory, ignore_errors=True)
        raise
    runner.wake()
    return JSONResponse(
        _view(record, settings).model_dump(mode="json"), status_code=202, headers={"Location": f"/v1/jobs/{job_id}"}
    )


def _writes(operation: str, options: Any) -> bool:
    """Whether the operation produces a layer with these options (as its endpoint decides)."""
    if operation == "check":
        return options.fix != "none"
    if operation == "mirror":
        return not options.dry_run
    return True


@router.get("", response_model=JobList, summary="List the caller's jobs")
async def list_jobs(
    settings: SettingsDep,
    store: StoreDep,
    owner: OwnerDep,
    limit: Annotated[int, Query(ge=1, le=1000, description="at most this many, newest first")] = 100,
) -> JobList:
    return JobList(jobs=[_view(record, settings) for record in await store.list(owner, limit)])


@router.get("/{job_id}", response_model=Job, summary="A job's state, progress and timestamps", responses=_JOB_ERRORS)
async def get_job(job_id: str, settings: SettingsDep, store: StoreDep, owner: OwnerDep) -> Job:
    return _view(await _find(store, job_id, owner), settings)


@router.get(
    "/{job_id}/result",
    summary="A finished job's answer",
    description="What the synchronous endpoint answers: the report as JSON, with the resulting layer "
    "inline as base64 (or, with `download=true`, the layer itself; or its `output.path`).  409 while "
    "the job is queued or running, or once cancelled; a failed job answers its error and status.",
    response_model=None,
    responses={
        200: {
            "model": OperationResponse,
            "description": "the answer (check adds `failed`), or with `download=true` the layer",
            "content": {media: {"schema": {"type": "string", "format": "binary"}} for media in MEDIA_TYPES.values()},
        },
        **_JOB_ERRORS,
        409: {"model": ErrorBody, "description": "the job is queued, running or cancelled"},
        413: {"model": ErrorBody, "description": "the result was larger than USD_XFORM_MAX_RESULT_BYTES"},
    },
)
async def get_job_result(
    job_id: str,
    store: StoreDep,
    owner: OwnerDep,
    download: Annotated[bool, Query(description="answer with the resulting layer itself")] = False,
):
    record = await _find(store, job_id, owner)
    if record.state == "failed":
        error = record.error or {}
        raise JobError(error.get("detail", "the job failed"), kind=error.get("error", "JobFailed"), http_status=error.get("status", 500))
    if record.state != "succeeded":
        raise JobNotFinished(f"job {job_id} is {record.state}{_progress_note(record)}; poll GET /v1/jobs/{job_id}")
    directory = store.directory(job_id)
    result = await asyncio.to_thread(read_result, directory)
    output = result.get("output")
    layer = directory / output.pop("written") if output is not None and "written" in output else None
    if download:
        if layer is None:
            raise UsageError("download: this job produced no layer" if output is None else
                             "download: the layer was written to output.path")
        return layer_download(layer, output)
    model = CheckResponse if record.operation == "check" else OperationResponse
    return streamed(await asyncio.to_thread(_answer, model, result, layer))


def _answer(model: type[OperationResponse], result: dict[str, Any], layer: Path | None) -> JSONAnswer:
    """The JSON of a job's answer, shaped by the synchronous endpoint's response model
    (the report copied in as the worker rendered it), its layer inline when it kept one."""
    if layer is not None:
        with_layer_inline(result, layer)
    return answer_json(model, result)


@router.delete(
    "/{job_id}",
    response_model=Job,
    summary="Cancel a job, or remove a finished one",
    description="A queued or running job is cancelled (a running one's worker is stopped) and its files "
    "removed; the answer is the job, now `cancelled` (kept, without its files, until it expires).  A "
    "finished job is removed with its result: 204.",
    responses={**_JOB_ERRORS, 204: {"description": "the finished job and its result were removed"}},
)
async def delete_job(job_id: str, settings: SettingsDep, store: StoreDep, runner: RunnerDep, owner: OwnerDep):
    record = await _find(store, job_id, owner)
    if record.state in UNFINISHED and await store.cancel(job_id):
        await runner.cancel(job_id)
        await asyncio.to_thread(shutil.rmtree, store.directory(job_id), True)
        return _view(await _find(store, job_id, owner), settings)
    await store.remove(job_id)
    return Response(status_code=204)


async def _find(store: JobStore, job_id: str, owner: str) -> JobRecord:
    record = await store.get(job_id, owner)
    if record is None:
        raise JobNotFound(f"job {job_id}: no such job (it may have expired)")
    return record


def _progress_note(record: JobRecord) -> str:
    if record.state != "running" or record.total is None:
        return ""
    return f" ({record.done} of {record.total} files done)"


def _view(record: JobRecord, settings: Settings) -> Job:
    def when(seconds: float | None) -> datetime | None:
        return datetime.fromtimestamp(seconds, UTC) if seconds is not None else None

    return Job(
        id=record.id,
        operation=record.operation,
        file=record.label,
        state=record.state,
        progress={"done": record.done, "total": record.total},
        created=when(record.created),
        started=when(record.started),
        finished=when(record.finished),
        expires=when(record.finished + settings.job_ttl if record.finished is not None else None),
        attempts=record.attempts,
        error=record.error,
        result=f"/v1/jobs/{record.id}/result" if record.state == "succeeded" else None,
    )
