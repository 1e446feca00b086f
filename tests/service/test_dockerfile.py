"""The Dockerfile, without a Docker engine: its shape, its health check run for real
against the test server, and its CMD (the test server is started with it)."""

from __future__ import annotations

import os
import subprocess
import sys

from service_harness import dockerfile_instructions, exec_form, free_port, server_command


def _instruction(keyword: str) -> list[str]:
    return [args for kw, args in dockerfile_instructions() if kw == keyword]


def test_base_user_install_and_start():
    assert _instruction("FROM") == ["python:3.11-slim"]
    users = _instruction("USER")
    assert users and users[-1] not in ("root", "0")
    assert any("pip install ." in run for run in _instruction("RUN"))
    (cmd,) = _instruction("CMD")
    assert exec_form(cmd) == ["usd-xform", "serve"] and server_command()[1:] == ["serve"]
    env = " ".join(_instruction("ENV"))
    assert "USD_XFORM_HOST=0.0.0.0" in env and "USD_XFORM_PORT=8000" in env
    assert _instruction("EXPOSE") == ["8000"]


def _healthcheck(port: int) -> int:
    (check,) = _instruction("HEALTHCHECK")
    command = exec_form(check.split(" CMD ", 1)[1])
    assert command[0] == "python" and "/healthz" in command[-1]
    env = {**os.environ, "USD_XFORM_PORT": str(port)}
    return subprocess.run([sys.executable, *command[1:]], env=env, capture_output=True, timeout=30).returncode


def test_healthcheck_passes_on_a_live_server_and_fails_without_one(server):
    assert _healthcheck(int(server.url.rsplit(":", 1)[1])) == 0
    assert _healthcheck(free_port()) != 0
