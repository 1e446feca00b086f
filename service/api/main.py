"""``api_router``: every ``/v1`` route, behind the bearer-token check."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from service.api.deps import require_token
from service.api.routes import check, decompose, rules

api_router = APIRouter(prefix="/v1", dependencies=[Depends(require_token)])
api_router.include_router(check.router)
api_router.include_router(decompose.router)
api_router.include_router(rules.router)
