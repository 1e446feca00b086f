"""The FastAPI app: ``uvicorn service.main:app`` (or ``usd-xform serve``).

:func:`create_app` builds an app from :class:`service.core.config.Settings`; its
lifespan starts the worker pool and the job runner over the job store (and stops
them on shutdown: running jobs go back to the queue).  ``app`` is the app of this
process's environment.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI
from pydantic.json_schema import models_json_schema

from service import docs, errors, models
from service.api.main import api_router, operation_id
from service.api.routes import health
from service.core.config import Settings, get_settings
from service.executor import make_executor
from service.jobrunner import JobRunner
from service.jobstore import JobStore
from service.metrics import Metrics
from service.workers import WorkerPool
from usd_xform import __version__

#: Request models declared through ``openapi_extra`` (both JSON and multipart bodies).
REQUEST_MODELS = (
    models.CheckOptions,
    models.CheckRequest,
    models.DecomposeOptions,
    models.DecomposeRequest,
    models.JobRequest,
    models.MirrorOptions,
    models.MirrorRequest,
    models.RewriteOptions,
    models.RewriteRequest,
)

DESCRIPTION = """\
Validate and fix transforms in USD assets over HTTP: the `usd-xform` operations, each
on one file sent as a multipart upload (field `file`, options as JSON in `options`) or
named by a JSON body (`path` under the configured asset roots, plus the options).
Every file is opened in a worker process with a timeout and a memory limit.
The same operations run as jobs (`/v1/jobs`): queued, kept in a database across
restarts, polled for progress, their results fetched later.
"""


def create_app(settings: Settings | None = None) -> FastAPI:
    """A new app for ``settings`` (default: the environment's)."""
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        pool = WorkerPool(
            settings.workers,
            timeout=settings.request_timeout,
            memory_limit_mb=settings.worker_memory_mb,
            max_queue=settings.max_queue,
            preload=("service.jobs",),
        )
        await pool.start()
        app.state.pool = pool
        store = JobStore(settings.state_dir, settings.job_ttl)
        executor = make_executor(settings, pool)
        concurrency = min(settings.job_workers, settings.workers)  # a running job holds a worker
        runner = JobRunner(store, executor, concurrency=concurrency, max_result_bytes=settings.max_result_bytes)
        await executor.start()
        await runner.start()
        app.state.runner = runner
        try:
            yield
        finally:
            await runner.close()
            await executor.close()
            await pool.close()
            await store.close()

    app = FastAPI(
        title="usd-xform",
        version=__version__,
        description=DESCRIPTION,
        lifespan=lifespan,
        generate_unique_id_function=operation_id,
        license_info={"name": "Apache-2.0", "identifier": "Apache-2.0"},
        docs_url=None,
        redoc_url=None,
    )
    app.state.settings = settings
    app.state.pool = None
    app.state.runner = None
    app.state.rules = None
    app.state.metrics = Metrics(lambda: app.state.pool)
    app.middleware("http")(app.state.metrics.middleware)
    errors.install(app)
    docs.install(app)
    app.include_router(health.router)
    app.include_router(api_router)
    app.openapi = lambda: _openapi(app)  # type: ignore[method-assign]
    return app


def _openapi(app: FastAPI) -> dict[str, Any]:
    """FastAPI's schema plus the request models (declared through ``openapi_extra``, so
    FastAPI does not list them) and the optional bearer scheme of ``/v1``."""
    if app.openapi_schema is None:
        schema = FastAPI.openapi(app)
        _, definitions = models_json_schema(
            [(model, "validation") for model in REQUEST_MODELS], ref_template="#/components/schemas/{model}"
        )
        schema.setdefault("components", {}).setdefault("schemas", {}).update(definitions.get("$defs", {}))
        components = schema["components"]
        components["securitySchemes"] = {"bearer": {"type": "http", "scheme": "bearer"}}
        for path, item in schema["paths"].items():
            if path.startswith("/v1/"):
                for operation in item.values():
                    operation["security"] = [{"bearer": []}, {}]
        app.openapi_schema = schema
    return app.openapi_schema


app = create_app()
