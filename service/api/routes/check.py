"""``POST /v1/check``: the transform rules over one file, optionally with fixes."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query

from service.api.deps import PoolDep, SettingsDep, StagedInput, staged_input
from service.api.operations import DOWNLOAD_RESPONSE, ERROR_RESPONSES, ReportFormat, request_body, run_layer_job, with_html
from service.models import CheckOptions, CheckRequest, CheckResponse
from usd_xform.errors import UsageError

router = APIRouter(prefix="/check", tags=["check"])

CheckInput = Annotated[StagedInput, Depends(staged_input(CheckOptions, CheckRequest))]


@router.post(
    "",
    response_model=CheckResponse,
    summary="Check one file's transforms",
    description="The findings of `usd-xform check --format json` (or SARIF with `format: sarif`) "
    "for an uploaded file or a file under the asset roots.  With `fix`, the fixes are applied "
    "and the fixed layer is returned (or written to `output.path`).",
    responses={**ERROR_RESPONSES, **with_html(DOWNLOAD_RESPONSE)},
    openapi_extra=request_body(CheckOptions, CheckRequest),
)
async def check(
    staged: CheckInput,
    pool: PoolDep,
    settings: SettingsDep,
    download: Annotated[bool, Query(description="answer with the fixed layer itself (needs fix)")] = False,
    format: ReportFormat = "json",
):
    options: CheckOptions = staged.options
    if format == "html" and options.format == "sarif":
        raise UsageError("format: the options ask for SARIF and the query for html; ask one")
    return await run_layer_job(pool, "check", staged, settings, download, writes=options.fix != "none", label="fixed",
                               report_format=format)
