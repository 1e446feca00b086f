"""Benchmark: one large ``POST /v1/check`` against ``usd-xform check`` on the same file.

Builds the flood stage of ``bench/bench_read.py`` (``build(path, 100_000)``: 100k
Xforms whose non-uniform scales shear the worlds below them, about 98k findings;
``--count`` for a smaller one), starts a real server (``usd-xform serve``, every
setting at its default but the loopback port, the staging and state directories
and the asset root holding the file), and times in the same run:

(a) ``cli``:     ``usd-xform check FILE --format json`` in a subprocess (wall; the
                 baseline), its JSON written to a file
(b) ``upload``:  one multipart upload of the file to ``POST /v1/check``, the JSON
                 answer read whole
(c) ``path``:    the same file by path under the asset root (a JSON body)
(d) ``job``:     the upload as a job (``POST /v1/jobs``, polled every 0.2 s,
                 ``GET .../result`` read whole): submission to the answer read

and prints each with the ratios (b)/(a), (c)/(a), (d)/(a) (target <= 1.2) and the
service's own overhead, service - cli.  The parts inside the service come from the
answer's ``Server-Timing`` header: ``upload`` (the form streamed to disk),
``vet`` (the input's dependencies), ``check`` (``check_file``), ``render`` (the report
rendered in the worker), ``worker`` (the whole worker call), ``handover`` (queue,
pipe and unpickling around it) and ``respond`` (the answer assembled); ``rest`` is
what the client saw beyond them (HTTP, the body sent and read).  Every answer's
findings are compared with the CLI's (count and first and last finding).

    .venv/bin/python bench/bench_service.py                # 100k Xforms
    .venv/bin/python bench/bench_service.py --count 20000 --repeat 2
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO / "bench"), str(REPO / "tests" / "service")]

from bench_read import build  # noqa: E402
from service_harness import start_server, stop_server  # noqa: E402

USD_XFORM = Path(sys.executable).with_name("usd-xform")
#: Seconds between polls of a job (each poll is a request the server's process answers
#: while the worker checks; on a loaded 2-core machine 20 a second cost seconds).
POLL = 0.2


def _start(root: Path, work: Path) -> tuple[str, subprocess.Popen]:
    """The Dockerfile's ``usd-xform serve`` on its defaults (a loopback port, its own
    staging and state directories, ``root`` the asset root)."""
    (work / "staging").mkdir()
    for name in [name for name in os.environ if name.startswith("USD_XFORM_")]:
        del os.environ[name]  # the defaults, not this shell's settings
    env = {"USD_XFORM_ASSET_ROOTS": str(root), "USD_XFORM_TMP_DIR": str(work / "staging"),
           "USD_XFORM_STATE_DIR": str(work / "state")}
    return start_server(env, work, work / "server.log", deadline=120)


def _cli(path: Path, out: Path) -> tuple[float, dict]:
    started = time.perf_counter()
    with open(out, "wb") as sink:
        done = subprocess.run([str(USD_XFORM), "check", str(path), "--no-cache", "--format", "json"], stdout=sink, stderr=subprocess.PIPE)
    elapsed = time.perf_counter() - started
    if done.returncode not in (0, 1):
        raise SystemExit(f"usd-xform check exited {done.returncode}: {done.stderr.decode()}")
    return elapsed, json.loads(out.read_bytes())


def _server_timing(header: str) -> dict[str, float]:
    """``name;dur=ms`` entries of a Server-Timing header, in seconds."""
    parts = {}
    for entry in filter(None, (e.strip() for e in header.split(","))):
        name, *params = (p.strip() for p in entry.split(";"))
        for param in params:
            if param.startswith("dur="):
                parts[name] = float(param[4:]) / 1000
    return parts


def _timed(send) -> tuple[float, httpx.Response]:
    started = time.perf_counter()
    response = send()
    response.read()
    elapsed = time.perf_counter() - started
    if response.status_code != 200:
        raise SystemExit(f"the service answered {response.status_code}: {response.text[:500]}")
    return elapsed, response


def _upload(http: httpx.Client, path: Path) -> tuple[float, httpx.Response]:
    with open(path, "rb") as handle:
        return _timed(lambda: http.post("/v1/check", files={"file": (path.name, handle, "application/octet-stream")}))


def _by_path(http: httpx.Client, path: Path) -> tuple[float, httpx.Response]:
    return _timed(lambda: http.post("/v1/check", json={"path": path.name}))


def _job(http: httpx.Client, path: Path) -> tuple[float, httpx.Response]:
    started = time.perf_counter()
    with open(path, "rb") as handle:
        submitted = http.post("/v1/jobs", data={"operation": "check"}, files={"file": (path.name, handle)})
    if submitted.status_code != 202:
        raise SystemExit(f"the job was refused ({submitted.status_code}): {submitted.text[:500]}")
    location = submitted.headers["location"]
    while (state := http.get(location).json()["state"]) in ("queued", "running"):
        time.sleep(POLL)
    if state != "succeeded":
        raise SystemExit(f"the job ended {state}: {http.get(location).text[:500]}")
    elapsed, response = _timed(lambda: http.get(f"{location}/result"))
    return time.perf_counter() - started, response


def _same_findings(cli: dict, answer: dict, what: str) -> None:
    """The answer's findings are the CLI's (the file named as the client named it)."""
    mine, theirs = answer["report"]["findings"], cli["findings"]
    if len(mine) != len(theirs) or answer["report"]["summary"]["by_rule"] != cli["summary"]["by_rule"]:
        raise SystemExit(f"{what}: {len(mine)} findings, the CLI {len(theirs)}")
    for ours, cli_finding in ((mine[0], theirs[0]), (mine[-1], theirs[-1])):
        if {**ours, "file": None} != {**cli_finding, "file": None}:
            raise SystemExit(f"{what}: finding {ours} differs from the CLI's {cli_finding}")


def _parts(response: httpx.Response, total: float) -> str:
    parts = _server_timing(response.headers.get("server-timing", ""))
    if not parts:
        return "(no Server-Timing)"
    shown = [f"{name} {seconds:.2f}" for name, seconds in parts.items()]
    counted = sum(parts.get(name, 0.0) for name in ("upload", "worker", "handover", "respond"))
    return ", ".join(shown) + f", rest {total - counted:.2f} s"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, default=100_000, help="Xforms in the flood stage (default 100,000)")
    parser.add_argument("--repeat", type=int, default=1, help="rounds of (a)-(d), each figure the best (default 1)")
    parser.add_argument("--no-job", action="store_true", help="skip (d)")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory(prefix="usd-xform-bench-service-") as tmp:
        work = Path(tmp)
        root = work / "assets"
        root.mkdir()
        path = root / f"flood{args.count}.usdc"
        started = time.perf_counter()
        build(str(path), args.count)
        print(f"stage: {args.count:,} Xforms, {path.stat().st_size / 1e6:.1f} MB usdc "
              f"(built in {time.perf_counter() - started:.1f} s); load {os.getloadavg()[0]:.2f}, {os.cpu_count()} cores")
        url, process = _start(root, work)
        best: dict[str, tuple[float, str]] = {}
        try:
            with httpx.Client(base_url=url, timeout=600) as http:
                phases = {"upload": _upload, "path": _by_path, **({} if args.no_job else {"job": _job})}
                for _ in range(args.repeat):
                    cli_time, cli_report = _cli(path, work / "cli.json")
                    if cli_time < best.get("cli", (float("inf"), ""))[0]:
                        best["cli"] = (cli_time, f"{len(cli_report['findings']):,} findings")
                    for name, phase in phases.items():
                        elapsed, response = phase(http, path)
                        _same_findings(cli_report, response.json(), name)
                        if elapsed < best.get(name, (float("inf"), ""))[0]:
                            best[name] = (elapsed, f"{len(response.content) / 1e6:.1f} MB answer; "
                                                   + _parts(response, elapsed))
        finally:
            stop_server(process)

    cli_time = best["cli"][0]
    labels = {"cli": "(a) usd-xform check", "upload": "(b) POST upload", "path": "(c) POST path", "job": "(d) job upload"}
    for name, (elapsed, note) in best.items():
        ratio = "" if name == "cli" else f"  {elapsed / cli_time:.2f}x the CLI, service - cli {elapsed - cli_time:+.2f} s"
        print(f"{labels[name]:21s} {elapsed:6.2f} s{ratio}  [{note}]")
    print(f"load after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
