"""``POST /v1/diff``: what moved between two versions of an asset, in the world, by cause."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends

from service.api.deps import PAIR_FIELDS, PoolDep, SettingsDep, StagedInput, staged_pair
from service.api.operations import ERROR_RESPONSES, ReportFormat, run_layer_job, with_pages
from service.models import DiffOptions, DiffRequest, OperationResponse

router = APIRouter(prefix="/diff", tags=["diff"])

DiffInput = Annotated[StagedInput, Depends(staged_pair(DiffOptions, DiffRequest))]

_OK: dict[int | str, dict[str, Any]] = {
    200: {"description": "the report of `usd-xform diff --format json` in `report` (`file`: the old version)",
          "content": {"application/json": {"schema": {"$ref": "#/components/schemas/OperationResponse"}}}},
}

#: Both ways to send the two versions: JSON paths under the asset roots, or a form of two files.
_BODY = {
    "requestBody": {
        "required": True,
        "content": {
            "application/json": {"schema": {"$ref": f"#/components/schemas/{DiffRequest.__name__}"}},
            "multipart/form-data": {
                "schema": {
                    "type": "object",
                    "required": list(PAIR_FIELDS),
                    "properties": {
                        **{name: {"type": "string", "format": "binary", "description": f"the {name} version "
                                  "(.usda/.usdc/.usdz/.usd)"} for name in PAIR_FIELDS},
                        "options": {"type": "string", "description": "JSON object: DiffOptions",
                                    "contentMediaType": "application/json"},
                    },
                },
                "encoding": {"options": {"contentType": "application/json"}},
            },
        },
    }
}


@router.post(
    "",
    response_model=OperationResponse,
    summary="What moved between two versions of an asset",
    description="The report of `usd-xform diff OLD NEW --format json`: every prim, skeleton joint (bind, rest, "
    "animation) and PointInstancer instance whose world transform changed of its own (with `descendants`, what "
    "moved with it), at the default time and every time sample of either version; `restacked` op stacks as "
    "information.  `report.changed` is the command's exit code 1.  With `format=html`, the report page "
    "(`X-Usd-Xform-Failed: true` when something changed).",
    responses={**ERROR_RESPONSES, **with_pages(_OK)},
    openapi_extra=_BODY,
)
async def diff(staged: DiffInput, pool: PoolDep, settings: SettingsDep, format: ReportFormat = "json"):
    return await run_layer_job(pool, "diff", staged, settings, False, writes=False, label="diff",
                               model=OperationResponse, report_format=format)
