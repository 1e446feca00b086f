"""``POST /v1/mirror``: copy one side of a rig onto the other (or swap them)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query

from service.api.deps import PoolDep, SettingsDep, StagedInput, staged_input
from service.api.operations import DOWNLOAD_RESPONSE, ERROR_RESPONSES, ReportFormat, request_body, run_layer_job, with_pages
from service.models import MirrorOptions, MirrorRequest, OperationResponse

router = APIRouter(prefix="/mirror", tags=["mirror"])

MirrorInput = Annotated[StagedInput, Depends(staged_input(MirrorOptions, MirrorRequest))]


@router.post(
    "",
    response_model=OperationResponse,
    summary="Mirror left/right joints of a skeleton or an Xform hierarchy",
    description="The report of `usd-xform mirror --format json` (pairs, plane, mode, the change per "
    "pair) and the mirrored layer: returned (base64, or the body itself with `download=true`) or "
    "written to `output.path`.  With `dry_run`, only the measurements.",
    responses={**ERROR_RESPONSES, **with_pages(DOWNLOAD_RESPONSE)},
    openapi_extra=request_body(MirrorOptions, MirrorRequest),
)
async def mirror(
    staged: MirrorInput,
    pool: PoolDep,
    settings: SettingsDep,
    download: Annotated[bool, Query(description="answer with the mirrored layer itself")] = False,
    format: ReportFormat = "json",
):
    options: MirrorOptions = staged.options
    return await run_layer_job(pool, "mirror", staged, settings, download, writes=not options.dry_run, label="mirrored",
                               model=OperationResponse, report_format=format)
