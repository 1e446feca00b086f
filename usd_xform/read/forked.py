"""Per-prim usd-core reads split over forked processes.

Reading a stage from Python costs a few usd-core calls per prim, a few microseconds
each, and each holds the GIL: threads do not help.  :func:`map_ranges` splits the rows
``range(n)`` into ``jobs`` contiguous ranges; this process reads the first one and a
forked child reads each of the others.  Children inherit everything this process has
(the open stage and its prims included), send their result back pickled through a
pipe and leave with ``os._exit``.  Results are the same whatever ``jobs`` is: a child
that fails, dies or is stuck has its range read again here.

Only on Linux, and only for ranges of at least :data:`MIN_ROWS_PER_JOB` rows; the
functions run in children must only read (a write in a child is lost).
"""

from __future__ import annotations

import gc
import os
import pickle
import select
import signal
import sys
import time
from collections.abc import Callable, Sequence
from typing import TypeVar

from usd_xform.isolation import die_with_parent

__all__ = ["MIN_ROWS_PER_JOB", "map_ranges", "map_split", "usable_jobs"]

T = TypeVar("T")

#: Fewer rows than this per process are read in one process: a fork costs more.
MIN_ROWS_PER_JOB = 20_000

#: A child still reading this long after this process read its own range (at least
#: ``STUCK_SECONDS``, else ``STUCK_FACTOR`` times as long) is taken for stuck: it is
#: stopped and its range read here.
STUCK_SECONDS = 60.0
STUCK_FACTOR = 10.0


def usable_jobs(jobs: int, n: int) -> int:
    """How many processes :func:`map_ranges` uses for ``n`` rows: ``jobs``, fewer when
    the ranges would be short, 1 where ``fork`` is not available."""
    if jobs <= 1 or not sys.platform.startswith("linux"):
        return 1
    return max(1, min(jobs, n // MIN_ROWS_PER_JOB))


def map_ranges(read: Callable[[int, int], T], n: int, jobs: int = 1) -> list[T]:
    """``[read(start, stop) for each range]`` over ``range(n)`` split into
    :func:`usable_jobs` contiguous ranges, in order.

    Parameters
    ----------
    read : callable
        ``read(start, stop)`` reads rows ``start:stop`` and returns a picklable result.
    n : int
        Number of rows.
    jobs : int
        Processes to use at most (this one included).
    """
    jobs = usable_jobs(jobs, n)
    return map_split(read, [n * k // jobs for k in range(jobs + 1)])


def map_split(read: Callable[[int, int], T], bounds: Sequence[int], stuck: bool = True) -> list[T]:
    """``[read(bounds[k], bounds[k + 1]) for k in range(len(bounds) - 1)]``, in order:
    the first range read in this process, each other one in a forked child (as
    :func:`map_ranges`, on ranges the caller chose).  One process where ``fork`` is not
    available.  ``stuck=False`` waits for every child as long as it runs, for work
    whose ranges differ (such as rules): a child is then not taken for stuck for being
    slower than this process."""
    if len(bounds) <= 2 or not sys.platform.startswith("linux"):
        return [read(bounds[k], bounds[k + 1]) for k in range(len(bounds) - 1)]
    gc.freeze()  # children must not touch (and so copy) every object for a collection
    try:
        children = [_fork(read, bounds[k], bounds[k + 1]) for k in range(1, len(bounds) - 1)]
    finally:
        gc.unfreeze()
    try:
        started = time.monotonic()
        results = [read(bounds[0], bounds[1])]
        # a child far slower than this process is taken for stuck (its range is then read
        # here: the same result, later)
        patience = max(STUCK_SECONDS, STUCK_FACTOR * (time.monotonic() - started))
        deadline = time.monotonic() + patience if stuck else None
        for k, child in enumerate(children, 1):
            result = _collect(*child, deadline)
            results.append(read(bounds[k], bounds[k + 1]) if result is _FAILED else result)
    finally:  # interrupted or failed here: no child outlives the call
        for pid, readable in children:
            _reap(pid, readable)
    return results


_FAILED = object()


def _fork(read: Callable, start: int, stop: int) -> tuple[int, int]:
    """Start a child reading ``start:stop``; returns (pid, read end of its pipe)."""
    readable, writable = os.pipe()
    parent = os.getpid()
    pid = os.fork()
    if pid == 0:  # the child: never returns
        os.close(readable)
        status = 1
        try:
            die_with_parent(parent)  # a worker killed for a timeout takes its readers with it
            data = pickle.dumps(read(start, stop), protocol=pickle.HIGHEST_PROTOCOL)
            with os.fdopen(writable, "wb") as pipe:
                pipe.write(data)
            status = 0
        finally:
            os._exit(status)
    os.close(writable)
    return pid, readable


def _collect(pid: int, readable: int, deadline: float | None):
    """The result of the child ``pid``, or ``_FAILED`` if it failed, died or has not
    finished by ``deadline`` (``time.monotonic()``, None: no limit; it is then stopped)."""
    chunks = []
    while True:
        wait = None if deadline is None else max(0.0, deadline - time.monotonic())
        ready, _, _ = select.select([readable], [], [], wait)
        if not ready:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            return _FAILED
        chunk = os.read(readable, 1 << 20)
        if not chunk:
            break
        chunks.append(chunk)
    data = b"".join(chunks)
    _, status = os.waitpid(pid, 0)
    if status != 0:
        return _FAILED
    try:
        return pickle.loads(data)
    except Exception:  # a truncated pickle: the child died while writing
        return _FAILED


def _reap(pid: int, readable: int) -> None:
    """Close the pipe of child ``pid`` and, if it still runs, stop and wait for it."""
    os.close(readable)
    try:
        if os.waitpid(pid, os.WNOHANG) == (0, 0):
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
    except ChildProcessError:  # already waited for
        pass
