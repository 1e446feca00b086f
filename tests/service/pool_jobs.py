"""Jobs for the worker-pool tests: each misbehaves in one way a USD file can make a worker misbehave."""

from __future__ import annotations

import ctypes
import gc
import os
import time
from pathlib import Path

from usd_xform.errors import InputError


def pid() -> int:
    return os.getpid()


def echo(value):
    return value


def sleep(seconds: float) -> int:
    time.sleep(seconds)
    return os.getpid()


def exit_now(status: int = 3) -> None:
    os._exit(status)


def segfault() -> None:
    ctypes.string_at(0)


def allocate(mib: int) -> int:
    block = bytearray(mib * 2**20)
    return len(block)


def bad_input(name: str) -> None:
    raise InputError(f"{name}: not a USD file")


def bug() -> None:
    raise ValueError("unexpected")


def unpicklable():
    return lambda: None


def environment(names: list[str]) -> list[str | None]:
    return [os.environ.get(name) for name in names]


class _Marker:
    """Writes ``path`` when freed."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.cycle = self

    def __del__(self) -> None:
        Path(self.path).write_text("freed")


_held: list[_Marker] = []


def leave_cycle(path: str) -> None:
    """Leave unreachable an old reference cycle (one a full collection frees), as a checked
    stage is: it is made reachable, aged past the young generations, then let go."""
    _held.append(_Marker(path))
    gc.collect()
    gc.collect()
    _held.clear()


def exists(path: str) -> bool:
    return os.path.exists(path)
