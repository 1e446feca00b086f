"""``POST /v1/mirror``: copy one side of a rig onto the other (or swap them)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query

from service.api.deps import PoolDep, SettingsDep, StagedInput, staged_input
from service.api.operations import (
    DOWNLOAD_RESPONSE,
    ERROR_RESPONSES,
    plan_output,
    refuse_download,
    request_body,
    respond,
    run_job,
)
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
    responses={**ERROR_RESPONSES, **DOWNLOAD_RESPONSE},
    openapi_extra=request_body(MirrorOptions, MirrorRequest),
)
async def mirror(
    staged: MirrorInput,
    pool: PoolDep,
    settings: SettingsDep,
    download: Annotated[bool, Query(description="answer with the mirrored layer itself")] = False,
):
    options: MirrorOptions = staged.options
    if options.dry_run:
        refuse_download(download)
        output = None
    else:
        output = plan_output(staged, options.output, settings, "mirrored", download)
    result = await run_job(pool, "mirror", staged, output=output)
    return respond(result, staged, options.output, download)
