"""The server process holds neither usd-core nor numpy: only workers open USD files."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from usd_xform.cli import main


def test_importing_the_app_pulls_in_no_usd_or_numpy():
    code = (
        "import sys\n"
        "from service.main import create_app\n"
        "create_app().openapi()\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('pxr', 'numpy', 'service.jobs') or m == 'service.jobs')\n"
        "print(','.join(bad))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == ""


def test_the_running_server_never_loaded_usd_core(server, client):
    assert client.post("/v1/check", json={"path": "assets/sheared.usda"}).status_code == 200
    maps = Path(f"/proc/{server.process.pid}/maps").read_text()
    assert "libusd" not in maps and "/pxr/" not in maps and "numpy" not in maps
    cmdline = Path(f"/proc/{server.process.pid}/cmdline").read_bytes().split(b"\0")
    assert b"uvicorn" in cmdline and b"service.main:app" in cmdline


def test_serve_refuses_invalid_settings_in_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("USD_XFORM_ASSET_ROOTS", str(tmp_path / "missing"))
    assert main(["serve"]) == 2  # before anything is started
    assert capsys.readouterr().err.strip().splitlines() == [
        f"usd-xform serve: invalid setting: asset_roots: Value error, asset root {tmp_path / 'missing'} is not a directory"
    ]


def test_serve_flags_override_the_environment_and_exec_uvicorn(monkeypatch):
    for variable in ("USD_XFORM_HOST", "USD_XFORM_PORT", "USD_XFORM_WORKERS"):
        monkeypatch.setenv(variable, "unset-by-test")  # restored afterwards; the flags overwrite them
    calls = []
    monkeypatch.setattr("os.execv", lambda path, argv: calls.append((path, argv, dict(os.environ))))
    assert main(["serve", "--host", "0.0.0.0", "--port", "9123", "--workers", "3", "--log-level", "warning"]) == 0
    ((path, argv, env),) = calls
    assert path == sys.executable and argv[1:4] == ["-m", "uvicorn", "service.main:app"]
    assert argv[4:] == ["--host", "0.0.0.0", "--port", "9123", "--log-level", "warning"]
    assert env["USD_XFORM_WORKERS"] == "3"
