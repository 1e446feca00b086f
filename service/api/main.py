"""``api_router``: every ``/v1`` route, behind the bearer-token check."""

from __future__ import annotations

from fastapi import APIRouter, Depends
from fastapi.routing import APIRoute

from service.api.deps import require_token
from service.api.routes import check, decompose, diff, jobs, mirror, rewrite, rules

api_router = APIRouter(prefix="/v1", dependencies=[Depends(require_token)])
api_router.include_router(check.router)
api_router.include_router(decompose.router)
api_router.include_router(diff.router)
api_router.include_router(jobs.router)
api_router.include_router(mirror.router)
api_router.include_router(rewrite.router)
api_router.include_router(rules.router)


def operation_id(route: APIRoute) -> str:
    """Stable operation ids: ``<tag>-<function name>`` (``check-check``, ``rules-list_rules``)."""
    return f"{route.tags[0]}-{route.name}" if route.tags else route.name
