"""``POST /v1/decompose``: translate / rotate / scale / shear of prims' local transforms."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Response

from service.api.deps import PoolDep, StagedInput, staged_input
from service.api.operations import ERROR_RESPONSES, json_answer, request_body, run_job
from service.models import DecomposeOptions, DecomposeRequest, OperationResponse

router = APIRouter(prefix="/decompose", tags=["decompose"])

DecomposeInput = Annotated[StagedInput, Depends(staged_input(DecomposeOptions, DecomposeRequest))]


@router.post(
    "",
    response_model=OperationResponse,
    summary="Decompose prims' local transforms",
    description="The records of `usd-xform decompose --format json`: per prim, local and world "
    "matrices and the local matrix's components.",
    responses=ERROR_RESPONSES,
    openapi_extra=request_body(DecomposeOptions, DecomposeRequest),
)
async def decompose(staged: DecomposeInput, pool: PoolDep) -> Response:
    return json_answer(OperationResponse, await run_job(pool, "decompose", staged), staged)
