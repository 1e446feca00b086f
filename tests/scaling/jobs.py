"""Jobs for :func:`usd_xform.cluster.map_isolated` tests, importable by the Dask workers
(they run in an isolated worker forked from a Dask worker, whose pid is their parent's)."""

from __future__ import annotations

import os
import signal
import time


def run(kind: str, value: int) -> int:
    """``ok``: ``2 * value``; ``kill-dask-worker``: SIGKILL the Dask worker running it;
    ``crash``: abort this (isolated) process; ``hang``: sleep for a minute."""
    if kind == "kill-dask-worker":
        os.kill(os.getppid(), signal.SIGKILL)
        time.sleep(60)
    elif kind == "crash":
        os.abort()
    elif kind == "hang":
        time.sleep(60)
    return 2 * value


def where() -> tuple[int, str]:
    """The pid of the process running this, and its working directory."""
    return os.getpid(), os.getcwd()
