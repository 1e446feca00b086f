"""Jobs for the worker-pool tests: each misbehaves in one way a USD file can make a worker misbehave."""

from __future__ import annotations

import ctypes
import os
import time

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
