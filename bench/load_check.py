"""Bounded load on ``POST /v1/check``: throughput and p50/p99 latency, loopback only.

Starts the service (``usd-xform serve`` on a free 127.0.0.1 port, its own staging
directory), then for ``--duration`` seconds keeps ``--concurrency`` httpx clients
uploading a small asset (the bundled example rig) and records every latency.  The
baseline, measured in the same run, is the library call the endpoint wraps
(``usd_xform.check.check_file`` on the same file, in this process, one at a time):
the ratios say what HTTP, the upload and the worker round trip cost on top.

    .venv/bin/python bench/load_check.py [--duration 45] [--concurrency 8] [--workers 2]

Every request must answer 200; the script exits 1 otherwise.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[1]
ASSET = REPO / "usd_xform" / "examples" / "rig.usda"
sys.path.insert(0, str(REPO / "tests" / "service"))

from service_harness import start_server, stop_server  # noqa: E402


def _start(workers: int, work: Path) -> tuple[str, subprocess.Popen]:
    """The Dockerfile's ``usd-xform serve`` on a loopback port, staging in ``work/staging``."""
    (work / "staging").mkdir()
    env = {"USD_XFORM_WORKERS": str(workers), "USD_XFORM_TMP_DIR": str(work / "staging"), "USD_XFORM_MAX_QUEUE": "1000",
           "USD_XFORM_TOKENS": "", "USD_XFORM_STATE_DIR": str(work / "state")}
    return start_server(env, work, work / "server.log", deadline=120)


async def _load(url: str, payload: bytes, concurrency: int, duration: float) -> tuple[list[float], list[int], float]:
    latencies: list[float] = []
    failures: list[int] = []
    end = time.perf_counter() + duration

    async def client() -> None:
        async with httpx.AsyncClient(base_url=url, timeout=120) as http:
            while time.perf_counter() < end:
                started = time.perf_counter()
                response = await http.post("/v1/check", files={"file": (ASSET.name, payload)})
                latencies.append(time.perf_counter() - started)
                if response.status_code != 200:
                    failures.append(response.status_code)

    started = time.perf_counter()
    await asyncio.gather(*(client() for _ in range(concurrency)))
    return latencies, failures, time.perf_counter() - started


def _baseline(repeat_for: float) -> list[float]:
    from usd_xform.check import check_file

    check_file(ASSET)  # warm: imports, plugin registry
    times = []
    end = time.perf_counter() + repeat_for
    while time.perf_counter() < end:
        started = time.perf_counter()
        check_file(ASSET)
        times.append(time.perf_counter() - started)
    return times


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=45.0, help="seconds of load (default 45)")
    parser.add_argument("--concurrency", type=int, default=8, help="concurrent clients (default 8)")
    parser.add_argument("--workers", type=int, default=2, help="server worker processes (default 2)")
    args = parser.parse_args()

    payload = ASSET.read_bytes()
    baseline = _baseline(min(10.0, args.duration / 4))
    with tempfile.TemporaryDirectory(prefix="usd-xform-load-") as work:
        url, process = _start(args.workers, Path(work))
        try:
            asyncio.run(_load(url, payload, args.concurrency, 2.0))  # warm-up, not counted
            latencies, failures, elapsed = asyncio.run(_load(url, payload, args.concurrency, args.duration))
        finally:
            stop_server(process)

    p50, p99 = _percentile(latencies, 0.50), _percentile(latencies, 0.99)
    base = statistics.median(baseline)
    print(f"asset: {ASSET.relative_to(REPO)} ({len(payload)} bytes); {args.workers} workers, "
          f"{args.concurrency} clients, {elapsed:.1f} s, {os.cpu_count()} cores")
    print(f"service:  {len(latencies)} requests, {len(failures)} failed, {len(latencies) / elapsed:.1f} req/s, "
          f"p50 {p50 * 1000:.1f} ms, p99 {p99 * 1000:.1f} ms")
    print(f"baseline: check_file in-process {base * 1000:.1f} ms median over {len(baseline)} calls "
          f"({1 / base:.1f} calls/s on one core)")
    print(f"ratio:    p50 latency / baseline {p50 / base:.2f}x; throughput / one-core baseline "
          f"{(len(latencies) / elapsed) * base:.2f}x")
    if failures:
        print(f"failures by status: {sorted(set(failures))}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
