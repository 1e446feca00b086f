"""The Dockerfile's install and start commands in a fresh virtualenv (no Docker engine needed).

Creates a virtualenv in a temporary directory, runs the image's install step
(``pip install .`` of this repository, non-editable, from PyPI), starts the image's
``CMD`` from that virtualenv on a free loopback port, waits until the image's
``HEALTHCHECK`` command passes, checks the bundled example rig over HTTP, and stops
the server with SIGTERM (what ``docker stop`` sends).  Prints the time of each step.
Too slow for the test suite (about 1-2 minutes, mostly the install).

    .venv/bin/python bench/fresh_install.py
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
import venv
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "service"))
from service_harness import dockerfile_instructions, exec_form, free_port  # noqa: E402


def _step(name: str, started: float) -> float:
    now = time.monotonic()
    print(f"{name:<28} {now - started:7.1f} s")
    return now


def main() -> int:
    instructions = dockerfile_instructions()
    command = exec_form(next(args for keyword, args in instructions if keyword == "CMD"))
    health = exec_form(next(args for keyword, args in instructions if keyword == "HEALTHCHECK").split(" CMD ", 1)[1])
    with tempfile.TemporaryDirectory(prefix="usd-xform-fresh-") as scratch:
        env_dir = Path(scratch) / "venv"
        started = time.monotonic()
        venv.EnvBuilder(with_pip=True).create(env_dir)
        started = _step("create virtualenv", started)
        python = env_dir / "bin" / "python"
        subprocess.run([python, "-m", "pip", "install", "-q", "--disable-pip-version-check", str(REPO)], check=True)
        started = _step("pip install . (Dockerfile RUN)", started)

        port = free_port()
        env = {**os.environ, "USD_XFORM_HOST": "127.0.0.1", "USD_XFORM_PORT": str(port)}
        env.pop("USD_XFORM_TOKENS", None)
        server = subprocess.Popen([env_dir / "bin" / command[0], *command[1:]], env=env, cwd=scratch)
        try:
            health_command = [python if health[0] == "python" else health[0], *health[1:]]
            deadline = time.monotonic() + 120
            while subprocess.run(health_command, env=env, capture_output=True).returncode != 0:
                if time.monotonic() > deadline or server.poll() is not None:
                    print("the server never passed its health check", file=sys.stderr)
                    return 1
                time.sleep(0.2)
            started = _step("CMD until HEALTHCHECK passes", started)
            while httpx.get(f"http://127.0.0.1:{port}/readyz").status_code != 200:
                time.sleep(0.1)
            rig = REPO / "usd_xform" / "examples" / "rig.usda"
            response = httpx.post(f"http://127.0.0.1:{port}/v1/check", files={"file": (rig.name, rig.read_bytes())})
            started = _step("ready, POST /v1/check", started)
            summary = response.json()["report"]["summary"] if response.status_code == 200 else response.text
            print(f"/v1/check -> {response.status_code}: {summary}")
        finally:
            server.send_signal(signal.SIGTERM)
            code = server.wait(30)
            _step(f"SIGTERM -> exit {code}", started)
    # uvicorn re-raises the SIGTERM it handled once shut down: -15 is a clean stop
    return 0 if response.status_code == 200 and code in (0, -signal.SIGTERM) else 1


if __name__ == "__main__":
    sys.exit(main())
