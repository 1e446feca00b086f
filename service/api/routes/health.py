"""``/healthz`` (the process answers), ``/readyz`` (workers are up), ``/metrics`` (Prometheus)."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse, Response
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from service.api.deps import PoolDep
from service.models import Health, Readiness
from usd_xform import __version__

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=Health, summary="The server process is alive")
async def healthz() -> Health:
    return Health(version=__version__)


@router.get(
    "/readyz",
    response_model=Readiness,
    summary="Workers are ready to take requests",
    responses={503: {"model": Readiness, "description": "no worker is alive"}},
)
async def readyz(pool: PoolDep) -> JSONResponse:
    stats = pool.stats()
    body = Readiness(
        ready=stats.ready > 0,
        workers=stats.size,
        alive=stats.ready,
        busy=stats.busy,
        waiting=stats.waiting,
        restarts=stats.restarts,
    )
    return JSONResponse(body.model_dump(), status_code=200 if body.ready else 503)


@router.get(
    "/metrics",
    summary="Prometheus metrics",
    response_class=Response,
    responses={200: {"content": {CONTENT_TYPE_LATEST.split(";")[0]: {"schema": {"type": "string"}}}}},
)
async def metrics(request: Request) -> Response:
    return Response(generate_latest(request.app.state.metrics.registry), media_type=CONTENT_TYPE_LATEST)
