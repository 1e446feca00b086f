"""``POST /v1/rewrite``: put prims on world-space targets by recovering their local transforms."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query

from service.api.deps import PoolDep, SettingsDep, StagedInput, staged_input
from service.api.operations import DOWNLOAD_RESPONSE, ERROR_RESPONSES, ReportFormat, request_body, run_layer_job, with_pages
from service.models import OperationResponse, RewriteOptions, RewriteRequest

router = APIRouter(prefix="/rewrite", tags=["rewrite"])

RewriteInput = Annotated[StagedInput, Depends(staged_input(RewriteOptions, RewriteRequest))]


@router.post(
    "",
    response_model=OperationResponse,
    summary="Rewrite prims onto world-space targets",
    description="The report of `usd-xform rewrite --format json` (per target: old and new local, "
    "op form, residual world error) and the rewritten layer: returned (base64, or the body itself "
    "with `download=true`) or written to `output.path`.",
    responses={**ERROR_RESPONSES, **with_pages(DOWNLOAD_RESPONSE)},
    openapi_extra=request_body(RewriteOptions, RewriteRequest),
)
async def rewrite(
    staged: RewriteInput,
    pool: PoolDep,
    settings: SettingsDep,
    download: Annotated[bool, Query(description="answer with the rewritten layer itself")] = False,
    format: ReportFormat = "json",
):
    return await run_layer_job(pool, "rewrite", staged, settings, download, writes=True, label="rewritten",
                               model=OperationResponse, report_format=format)
