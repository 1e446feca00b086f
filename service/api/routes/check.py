"""``POST /v1/check``: the transform rules over one file, optionally with fixes."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Query

from service.api.deps import PoolDep, SettingsDep, StagedInput, staged_input
from service.api.operations import DOWNLOAD_RESPONSE, ERROR_RESPONSES, request_body, run_layer_job, with_pages
from service.models import CheckOptions, CheckRequest, CheckResponse
from usd_xform.errors import UsageError

router = APIRouter(prefix="/check", tags=["check"])

CheckInput = Annotated[StagedInput, Depends(staged_input(CheckOptions, CheckRequest))]

#: ``?format=``: the JSON answer, or the report as the CLI's ``--format html`` / ``text``.
CheckFormat = Annotated[
    Literal["json", "html", "text"],
    Query(description="`html`: answer with the report as one self-contained HTML page (text/html); `text`: "
                      "as `usd-xform check --format text` prints it (text/plain); a fixed layer must then "
                      "go to `output.path`"),
]


@router.post(
    "",
    response_model=CheckResponse,
    summary="Check one file's transforms",
    description="The findings of `usd-xform check --format json` (or SARIF with `format: sarif`) "
    "for an uploaded file or a file under the asset roots.  With `fix`, the fixes are applied "
    "and the fixed layer is returned (or written to `output.path`).",
    responses={**ERROR_RESPONSES, **with_pages(DOWNLOAD_RESPONSE, "html", "text")},
    openapi_extra=request_body(CheckOptions, CheckRequest),
)
async def check(
    staged: CheckInput,
    pool: PoolDep,
    settings: SettingsDep,
    download: Annotated[bool, Query(description="answer with the fixed layer itself (needs fix)")] = False,
    format: CheckFormat = "json",
):
    options: CheckOptions = staged.options
    if format != "json" and options.format == "sarif":
        raise UsageError(f"format: the options ask for SARIF and the query for {format}; ask one")
    return await run_layer_job(pool, "check", staged, settings, download, writes=options.fix != "none", label="fixed",
                               model=CheckResponse, report_format=format)
