"""Prometheus metrics of the server process (prometheus-client, one registry per app).

* ``usd_xform_requests_total{method, route, status}``
* ``usd_xform_request_duration_seconds{method, route}`` (histogram)
* ``usd_xform_worker_restarts_total{reason}``: workers replaced after a crash,
  timeout, memory-limit hit, unexpected exit or a cancelled job
* ``usd_xform_workers{state}``: configured, alive and busy workers
* ``usd_xform_queue_waiting``: requests waiting for a worker

``route`` is the route's path template (``/v1/check``), never the raw URL, so
scanners probing random paths cannot blow up the label set.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from prometheus_client import CollectorRegistry, Counter, Histogram
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily
from starlette.requests import Request
from starlette.responses import Response

from service.api.main import operation_id
from service.workers import WorkerPool

_BUCKETS = (0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120)


class _PoolCollector:
    def __init__(self, pool: Callable[[], WorkerPool | None]) -> None:
        self._pool = pool

    def collect(self):
        pool = self._pool()
        stats = pool.stats() if pool is not None else None
        restarts = CounterMetricFamily("usd_xform_worker_restarts", "Workers replaced, per reason", labels=["reason"])
        workers = GaugeMetricFamily("usd_xform_workers", "Worker processes, per state", labels=["state"])
        waiting = GaugeMetricFamily("usd_xform_queue_waiting", "Requests waiting for a worker")
        if stats is not None:
            for reason in ("crash", "timeout", "memory", "exit", "cancel"):
                restarts.add_metric([reason], stats.restarts.get(reason, 0))
            workers.add_metric(["configured"], stats.size)
            workers.add_metric(["alive"], stats.ready)
            workers.add_metric(["busy"], stats.busy)
            waiting.add_metric([], stats.waiting)
        yield from (restarts, workers, waiting)


class Metrics:
    """The app's registry and the middleware that feeds it."""

    def __init__(self, pool: Callable[[], WorkerPool | None]) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter(
            "usd_xform_requests", "HTTP requests answered", ["method", "route", "status"], registry=self.registry
        )
        self.latency = Histogram(
            "usd_xform_request_duration_seconds",
            "Time to answer a request",
            ["method", "route"],
            buckets=_BUCKETS,
            registry=self.registry,
        )
        self.registry.register(_PoolCollector(pool))

    async def middleware(self, request: Request, call_next) -> Response:
        started = time.perf_counter()
        status = 500
        try:
            response = await call_next(request)
            status = response.status_code
            return response
        finally:
            route = _route_template(request)
            self.requests.labels(request.method, route, str(status)).inc()
            self.latency.labels(request.method, route).observe(time.perf_counter() - started)


def _route_template(request: Request) -> str:
    """The matched route's full path template (``/v1/check``), or ``unmatched``."""
    route = request.scope.get("route")  # set by the router on the matched route
    if route is None:
        return "unmatched"
    app = request.app
    if getattr(app.state, "route_templates", None) is None:  # operation id -> path, from the schema
        app.state.route_templates = {
            operation["operationId"]: path
            for path, item in app.openapi()["paths"].items()
            for operation in item.values()
        }
    return app.state.route_templates.get(operation_id(route)) or getattr(route, "path", "unmatched")
