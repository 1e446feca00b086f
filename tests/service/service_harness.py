"""Start and stop a real usd-xform server (``usd-xform serve`` in a subprocess) on a free
loopback port; shared by the service tests' session fixture."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[2]
DOCKERFILE = REPO / "Dockerfile"

TOKENS = ("token-one", "token-two")
UPLOAD_LIMIT = 300_000
JSON_LIMIT = 65_536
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


def dockerfile_instructions(path: Path = DOCKERFILE) -> list[tuple[str, str]]:
    """``(INSTRUCTION, arguments)`` of a Dockerfile, continuation lines joined, comments dropped."""
    instructions, pending = [], ""
    for line in path.read_text().splitlines():
        if not pending and (not line.strip() or line.lstrip().startswith("#")):
            continue
        pending += line.rstrip()
        if pending.endswith("\\"):
            pending = pending[:-1] + " "
            continue
        keyword, _, rest = pending.strip().partition(" ")
        instructions.append((keyword.upper(), rest.strip()))
        pending = ""
    return instructions


def exec_form(arguments: str) -> list[str]:
    """The JSON array of an exec-form CMD / HEALTHCHECK CMD."""
    return json.loads(arguments[arguments.index("["):])


def server_command() -> list[str]:
    """The Dockerfile's CMD, run from this virtualenv (``usd-xform`` is its console script)."""
    command = exec_form(next(args for keyword, args in dockerfile_instructions() if keyword == "CMD"))
    script = Path(sys.executable).with_name(command[0])
    return [str(script) if script.exists() else command[0], *command[1:]]


def start_server(env: dict[str, str], cwd: Path, log: Path, deadline: float = 90.0) -> tuple[str, subprocess.Popen]:
    """Run the Dockerfile's start command on a free loopback port with ``env`` added;
    returns (url, process) once /readyz answers 200."""
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    with open(log, "wb") as sink:
        process = subprocess.Popen(
            server_command(),
            env={**os.environ, **env, "USD_XFORM_HOST": "127.0.0.1", "USD_XFORM_PORT": str(port)},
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
