"""``GET /v1/rules``: the rule registry (``usd-xform rules --format json``)."""

from __future__ import annotations

from fastapi import APIRouter, Request

from service.api.deps import PoolDep
from service.models import RuleInfo

router = APIRouter(prefix="/rules", tags=["rules"])


@router.get("", response_model=list[RuleInfo], summary="List the check rules")
async def list_rules(request: Request, pool: PoolDep) -> list[dict]:
    state = request.app.state
    if state.rules is None:  # the registry is static: ask a worker once
        state.rules = await pool.run("service.jobs:rules")
    return state.rules
