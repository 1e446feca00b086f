"""The project tests run ``usd-xform`` as real subprocesses."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def usd_xform(*args, cwd=None, env=None, timeout=180):
    """``usd-xform ARGS`` in a subprocess (the test's cache directory, from the environment)."""
    return subprocess.run([sys.executable, "-m", "usd_xform", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=timeout)


def findings(proc) -> list[tuple[str, str]]:
    """``(prim, code)`` of a JSON report's findings."""
    return [(f["prim"], f["code"]) for f in json.loads(proc.stdout)["findings"]]


@pytest.fixture
def cli():
    return usd_xform
