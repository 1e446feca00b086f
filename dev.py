#!/usr/bin/env python3
"""Set-up and entry point for a fresh machine that has only python3.

    python3 dev.py serve [usd-xform serve options]   # the HTTP service on http://127.0.0.1:8000
    python3 dev.py test  [pytest options]            # the whole test suite, on every core

Each command creates ``.venv`` beside this file when it is missing, installs the
package (editable, with the test extras) when ``pyproject.toml`` changed since the
last install, then runs.  Any other first word runs the ``usd-xform`` CLI in the
virtualenv: ``python3 dev.py check examples/``.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
PYTHON = BIN / ("python.exe" if os.name == "nt" else "python")
STAMP = VENV / ".usd-xform-installed"


def _ensure_env() -> None:
    if not PYTHON.exists():
        print(f"dev.py: creating {VENV}", file=sys.stderr)
        venv.EnvBuilder(with_pip=True).create(VENV)
    digest = hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()
    if STAMP.exists() and STAMP.read_text() == digest:
        return
    print("dev.py: installing usd-xform[test] into .venv", file=sys.stderr)
    pip = [str(PYTHON), "-m", "pip", "install", "--disable-pip-version-check", "-q"]
    subprocess.check_call([*pip, "--upgrade", "pip"])
    subprocess.check_call([*pip, "-e", f"{ROOT}[test]"])
    STAMP.write_text(digest)


def _parallel(pytest_args: list[str]) -> list[str]:
    """pytest-xdist options: one worker per core, a test file's tests on one worker
    (they share its module fixtures), unless the caller chose ``-n`` or ``-p no:xdist``."""
    chosen = any(a.startswith(("-n", "--numprocesses", "--dist")) or a == "no:xdist" for a in pytest_args)
    return [] if chosen else ["-n", "auto", "--dist", "loadfile"]


def main(argv: list[str]) -> int:
    if not argv or argv[0] in {"-h", "--help"}:
        print(__doc__)
        return 0
    _ensure_env()
    command, rest = argv[0], argv[1:]
    if command == "test":
        cmd = [str(PYTHON), "-m", "pytest", *_parallel(rest), *rest]
    elif command == "serve":
        cmd = [str(BIN / "usd-xform"), "serve", *rest]
    else:
        cmd = [str(BIN / "usd-xform"), command, *rest]
    return subprocess.call(cmd, cwd=ROOT)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
