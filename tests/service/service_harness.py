"""Start and stop a real usd-xform server (``usd-xform serve`` in a subprocess) on a free
loopback port; shared by the service tests' session fixture."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import httpx

TOKENS = ("token-one", "token-two")
UPLOAD_LIMIT = 300_000
SLOW_PRIMS = 12_000
SENTINEL_PRIM = "SentinelOutsideTheRoots"


@dataclass
class Server:
    url: str
    process: subprocess.Popen
    roots: Path
    outside: Path
    staging: Path
    log: Path

    def client(self, token: str | None = TOKENS[0], timeout: float = 60.0) -> httpx.Client:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        return httpx.Client(base_url=self.url, headers=headers, timeout=timeout)

    def staged(self, settle: float = 3.0) -> list[Path]:
        """What the server left in its staging directory: nothing, once the requests
        sent so far are done (their directories go after the answer is sent)."""
        end = time.monotonic() + settle
        while (left := sorted(self.staging.iterdir())) and time.monotonic() < end:
            time.sleep(0.05)
        return left


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def start_server(env: dict[str, str], cwd: Path, log: Path, deadline: float = 90.0) -> tuple[str, subprocess.Popen]:
    """Run ``python -m usd_xform serve`` with ``env`` added; returns (url, process) once /readyz is 200."""
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    with open(log, "wb") as sink:
        process = subprocess.Popen(
            [sys.executable, "-m", "usd_xform", "serve", "--port", str(port), "--log-level", "warning"],
            env={**os.environ, **env},
            stdout=sink,
            stderr=subprocess.STDOUT,
            cwd=cwd,
        )
    end = time.monotonic() + deadline
    while time.monotonic() < end:
        if process.poll() is not None:
            raise RuntimeError(f"server exited with {process.returncode}:\n{log.read_text()}")
        try:
            if httpx.get(f"{url}/readyz", timeout=1.0).status_code == 200:
                return url, process
        except httpx.HTTPError:
            pass
        time.sleep(0.1)
    stop_server(process)
    raise RuntimeError(f"server not ready after {deadline} s:\n{log.read_text()}")


def stop_server(process: subprocess.Popen) -> int:
    """SIGTERM (uvicorn's graceful shutdown, which stops the workers); kill after 15 s."""
    process.send_signal(signal.SIGTERM)
    try:
        return process.wait(15)
    except subprocess.TimeoutExpired:
        process.kill()
        return process.wait()
