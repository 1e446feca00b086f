"""Worker processes that a hostile file cannot take down with the caller.

usd-core runs in C++: on some corrupt or extreme files ``Usd.Stage.Open`` loops for
minutes, allocates without bound, or crashes (a 60,000-deep usda overflows the
stack).  None of that can be caught in the process that made the call, so the CLI
reads every file in a worker process of an :class:`IsolatedPool`:

* a job that runs past ``Limits.timeout`` seconds has its worker killed and becomes
  a one-line failure; the next job gets a fresh worker;
* a worker runs under ``Limits.memory_mb`` of data memory (``RLIMIT_DATA``: heap and
  anonymous mappings, not the libraries or the memory-mapped crate files), so an
  allocation past it fails (``MemoryError`` in Python, ``std::bad_alloc`` in
  usd-core, which reports it as an error) instead of exhausting the machine;
* a worker that dies (segfault, abort, the kernel's OOM killer) fails only its job.

Workers are forked from the caller, so they start in milliseconds already holding
every module the caller imported; their stderr goes to ``/dev/null`` (usd-core
prints some diagnostics straight to file descriptor 2, e.g. ``failed call to
posix_madvise`` on corrupt crate files), so a command line shows only its own
messages.  Jobs are ``(function, args)`` with a module-level function and picklable
arguments and results.  An exception raised by a job travels back and is raised by
:meth:`Outcome.result` (with the worker's traceback as its cause).

Each worker holds the next job while it runs one, so it never waits for the caller
between jobs.  What a worker inherits from the caller is frozen out of its garbage
collections (``gc.freeze``); a job runs with the cyclic collector paused
(:mod:`usd_xform.collector`), and the worker collects once its answer is sent.  This
module knows nothing of USD files (it only caps usd-core's thread pool in each
worker): the check engine and the CLI decide what a job is.  (The HTTP service has its own asynchronous pool in ``service/workers.py``
with the same limits, under ``RLIMIT_AS``.)
"""

from __future__ import annotations

import ctypes
import faulthandler
import gc
import multiprocessing
import os
import resource
import shutil
import signal
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import Any

from usd_xform.collector import collection_paused
from usd_xform.errors import InputError, UsdXformError

__all__ = ["IsolatedPool", "Leftovers", "Limits", "Outcome", "WorkerProcess", "default_memory_mb", "die_with_parent",
           "own_memory_mb", "run_isolated"]

#: Seconds a worker asked to stop (after a Ctrl-C, or at the end) may take to exit.
_STOP_GRACE = 1.0


@dataclass(frozen=True)
class Limits:
    """Per-job limits of an :class:`IsolatedPool`.

    Attributes
    ----------
    timeout : float or None
        Seconds one job may run; None = no limit.
    memory_mb : int or None
        Data memory (``RLIMIT_DATA``) of each worker process in MiB, the ~0.2 GB
        that Python, numpy and usd-core take before any file is read included;
        None = no limit.
    """

    timeout: float | None = None
    memory_mb: int | None = None


@dataclass(frozen=True)
class Outcome:
    """What one job did: its return value, the exception it raised, or why it gave
    neither (``error``: one line, e.g. ``"stopped after the 2 s time limit"``)."""

    value: Any = None
    exception: BaseException | None = None
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None and self.exception is None

    def result(self, subject: str) -> Any:
        """The job's value; raises its exception, or ``InputError("<subject>: <error>")``."""
        if self.exception is not None:
            raise self.exception
        if self.error is not None:
            raise InputError(f"{subject}: {self.error}")
        return self.value


def own_memory_mb() -> int:
    """Data memory (``VmData``) of this process in MiB: what a worker forked now starts with."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmData:"):
                return int(line.split()[1]) // 1024
    return 0


def default_memory_mb(workers: int) -> int:
    """A memory limit per worker that keeps ``workers`` of them within 80 % of the
    machine's physical memory (so one runaway file cannot make the whole machine
    swap or wake the OOM killer)."""
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    return max(1, int(0.8 * total / max(1, workers)) >> 20)


_PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int) -> None:
    """In a child of ``parent``: have Linux kill this process (SIGKILL) when the parent
    dies, so that no worker stuck inside usd-core outlives a command killed from
    outside (a cancelled CI job)."""
    ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # it died before prctl
        os._exit(1)


def _serve(conn, parent: int, memory_mb: int | None, threads: int) -> None:
    """Body of a worker: run ``(function, args)`` jobs until told to stop (None or EOF)."""
    die_with_parent(parent)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 2)
    os.close(devnull)
    faulthandler.disable()  # its own copy of the caller's stderr would print a crash's traceback there
    if memory_mb:
        _, hard = resource.getrlimit(resource.RLIMIT_DATA)
        wanted = memory_mb << 20
        resource.setrlimit(resource.RLIMIT_DATA, (wanted if hard == resource.RLIM_INFINITY else min(wanted, hard), hard))
    _limit_usd_threads(threads)
    gc.freeze()  # what the caller held when it forked lives as long as the worker: no collection scans it
    start = own_memory_mb()
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError, KeyboardInterrupt):
            return
        if job is None:
            return
        function, args = job
        try:
            with collection_paused():
                reply: tuple = ("ok", function(*args))
        except MemoryError:
            reply = ("memory",)
        except KeyboardInterrupt:
            return
        except BaseException as exc:  # noqa: BLE001 - every failure goes back to the caller
            reply = ("raised", exc, traceback.format_exc())
        # a heap that grew more than halfway to the limit stays fragmented: start the next job afresh
        recycle = reply[0] == "memory" or bool(memory_mb and own_memory_mb() - start > (memory_mb - start) // 2)
        try:
            conn.send((*reply, recycle))
        except Exception as exc:  # noqa: BLE001 - e.g. an unpicklable result or exception
            conn.send(("raised", RuntimeError(f"the result could not be sent back: {type(exc).__name__}: {exc}"), "", recycle))
        if recycle:
            return
        del job, function, args, reply
        gc.collect()  # the job's reference cycles (a composed stage is one), made while collection was paused


def _limit_usd_threads(threads: int) -> None:
    """usd-core's thread pool at ``threads`` (each thread's stack counts against the memory limit)."""
    try:
        from pxr import Work
    except ImportError:  # the pool itself does not need usd-core
        return
    Work.SetConcurrencyLimit(threads)


class _RemoteTraceback(Exception):
    """The traceback of an exception raised in a worker, shown as its cause."""

    def __init__(self, text: str) -> None:
        super().__init__(text)

    def __str__(self) -> str:
        return "\n\nIn the worker process:\n" + self.args[0]


def _signal_name(code: int) -> str:
    try:
        return signal.Signals(-code).name
    except ValueError:
        return f"signal {-code}"


class WorkerProcess:
    """A worker process (``process``) and the parent's end of its pipe (``conn``),
    stopped politely (:meth:`stop`: ``None`` tells it to leave) or not (:meth:`kill`),
    waiting ``grace`` seconds for it to go.  Shared with the service's worker pool."""

    process: multiprocessing.Process
    conn: Connection
    grace: float = _STOP_GRACE

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(self.grace)
        self.conn.close()

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except (OSError, EOFError):
            pass
        self.process.join(self.grace)
        self.kill()


class _Worker(WorkerProcess):
    """One forked worker, the parent's end of its pipe, and the jobs sent to it (the
    first one running, the others waiting in the pipe)."""

    def __init__(self, ctx, limits: Limits, threads: int) -> None:
        self.conn, child = ctx.Pipe(duplex=True)
        self.process = ctx.Process(target=_serve, args=(child, os.getpid(), limits.memory_mb, threads),
                                   name="usd-xform-worker", daemon=True)
        self.process.start()
        child.close()
        self.jobs: deque[tuple[int, tuple]] = deque()  #: (index, args) sent, oldest (running) first
        self.deadline: float | None = None  #: when the running job runs out of time

    def submit(self, index: int, function: Callable, args: tuple, timeout: float | None) -> None:
        self.conn.send((function, args))
        self.jobs.append((index, args))
        if len(self.jobs) == 1:
            self.started(timeout)

    def started(self, timeout: float | None) -> None:
        """The oldest job runs from now (its predecessor just answered)."""
        self.deadline = None if timeout is None or not self.jobs else time.monotonic() + timeout

    def death(self) -> str:
        """Why the process ended, once it has (one line)."""
        self.process.join(_STOP_GRACE)
        code = self.process.exitcode
        if code is None:
            return "the worker stopped answering"
        if code == -signal.SIGKILL:
            return "the worker reading it was killed (SIGKILL), perhaps by the kernel for want of memory"
        if code < 0:
            return f"the worker reading it crashed ({_signal_name(code)}), most likely inside usd-core: the file is probably malformed"
        return f"the worker reading it exited with status {code}"


class IsolatedPool:
    """Up to ``size`` worker processes, started on demand and replaced after a
    timeout, a crash or a memory blow-up.  Use as a context manager.

    Each worker holds one job waiting behind the one it runs, so that it never waits
    for this process between jobs; when a worker dies or is killed, the job it ran
    fails and the one waiting is given to another worker.

    Parameters
    ----------
    size : int
        Most jobs run at once.
    limits : Limits, optional
        Per-job time and per-worker memory limits (default: none).
    """

    #: Jobs sent to a worker at once: the one it runs and the next.
    DEPTH = 2

    def __init__(self, size: int, limits: Limits | None = None) -> None:
        if size < 1:
            raise ValueError(f"size must be >= 1, got {size}")
        self.size = size
        self.limits = limits or Limits()
        self._ctx = multiprocessing.get_context("fork")
        self._threads = max(1, (os.cpu_count() or 1) // size)
        self._workers: list[_Worker] = []
        self._pending: deque[tuple[int, tuple]] = deque()

    def __enter__(self) -> IsolatedPool:
        return self

    def __exit__(self, kind, *_) -> None:
        self.close(kill=kind is not None)

    def imap(self, function: Callable, jobs: Iterable[tuple]) -> Iterator[tuple[int, Outcome]]:
        """Run ``function(*args)`` for each ``args`` of ``jobs``; yield ``(index, Outcome)``
        as jobs finish (not in order: sort by index where order matters)."""
        self._pending = deque(enumerate(jobs))
        while self._pending or any(w.jobs for w in self._workers):
            self._dispatch(function)
            yield from self._collect()

    def _dispatch(self, function: Callable) -> None:
        """Send pending jobs: first one to each worker (starting workers up to ``size``),
        then one more to each."""
        while len(self._workers) < min(self.size, len(self._pending) + sum(len(w.jobs) for w in self._workers)):
            self._workers.append(_Worker(self._ctx, self.limits, self._threads))
        for depth in range(1, self.DEPTH + 1):
            for worker in self._workers:
                if self._pending and len(worker.jobs) < depth:
                    index, args = self._pending.popleft()
                    try:
                        worker.submit(index, function, args, self.limits.timeout)
                    except (OSError, EOFError):  # it died while idle: the job waits for another one
                        self._pending.appendleft((index, args))

    def _collect(self) -> Iterator[tuple[int, Outcome]]:
        """Wait until a busy worker answers, dies or runs out of time; yield what ended."""
        busy = [w for w in self._workers if w.jobs]
        deadlines = [w.deadline for w in busy if w.deadline is not None]
        timeout = max(0.0, min(deadlines) - time.monotonic()) if deadlines else None
        ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy], timeout))
        for worker in busy:
            if worker.conn in ready or worker.process.sentinel in ready:
                yield from self._replies(worker)
            elif worker.deadline is not None and time.monotonic() >= worker.deadline:
                yield self._retire(worker, Outcome(error=f"stopped after the {self.limits.timeout:g} s time limit"))

    def _replies(self, worker: _Worker) -> Iterator[tuple[int, Outcome]]:
        """Every answer the worker has sent; its end when it died or left."""
        while worker.jobs:
            try:
                if not worker.conn.poll():
                    if worker.process.is_alive():
                        return
                    raise EOFError
                reply = worker.conn.recv()
            except (EOFError, OSError):
                yield self._retire(worker, Outcome(error=worker.death()))
                return
            kind, *rest, recycle = reply
            index, _ = worker.jobs.popleft()
            if recycle:  # it leaves after this job: its waiting job goes to another worker
                self._retire(worker, None)
            else:
                worker.started(self.limits.timeout)
            yield index, self._outcome(kind, rest)
            if recycle:
                return

    def _retire(self, worker: _Worker, outcome: Outcome | None) -> tuple[int, Outcome] | None:
        """Kill ``worker``; its running job ends with ``outcome`` (when given), the jobs
        waiting behind it go back to the front of the queue."""
        worker.kill()
        self._workers.remove(worker)
        running = worker.jobs.popleft() if outcome is not None and worker.jobs else None
        self._pending.extendleft(reversed(worker.jobs))
        worker.jobs.clear()
        return None if running is None else (running[0], outcome)

    def _outcome(self, kind: str, rest: list) -> Outcome:
        if kind == "ok":
            return Outcome(value=rest[0])
        if kind == "memory":
            return Outcome(error=f"ran out of memory (the {self.limits.memory_mb} MB limit per file)"
                           if self.limits.memory_mb else "ran out of memory")
        exc, text = rest
        if text and not isinstance(exc, UsdXformError):  # a bug, not a user error: keep where it happened
            exc.__cause__ = _RemoteTraceback(text)
        return Outcome(exception=exc)

    def close(self, kill: bool = False) -> None:
        """Stop every worker: idle ones are told to exit; busy ones (only after an
        error or a Ctrl-C) get SIGINT, a grace period, then SIGKILL."""
        busy = [w for w in self._workers if w.jobs]
        for worker in busy:
            if worker.process.is_alive() and worker.process.pid:
                os.kill(worker.process.pid, signal.SIGINT)
        for worker in busy:
            worker.process.join(_STOP_GRACE)
            worker.kill()
        for worker in self._workers:
            if not worker.jobs:
                (worker.kill if kill else worker.stop)()
        self._workers, self._pending = [], deque()


class Leftovers:
    """The temporaries a killed worker may leave beside the files it was writing.

    :class:`usd_xform.edits.EditSession` writes through hidden files beside the
    destination, named ``.<stem>.<random>`` (a work file, a temporary, a package
    folder), and removes them itself on any Python-level failure; a worker killed
    for its timeout or crashed inside usd-core cannot.  A snapshot taken before the
    jobs run lets the caller remove, after a job's failure, the entries that were not
    there before.

    Parameters
    ----------
    destinations : iterable of path-like
        The files the jobs may write.
    """

    def __init__(self, destinations: Iterable[str | os.PathLike]) -> None:
        self._before = {Path(d): set(self._entries(Path(d))) for d in destinations}

    @staticmethod
    def _entries(destination: Path) -> list[Path]:
        try:
            return list(destination.parent.glob(f".{destination.stem}.*"))
        except OSError:
            return []

    def remove(self, destination: str | os.PathLike) -> None:
        """Remove what appeared beside ``destination`` since the snapshot (call once
        no job writing there still runs)."""
        destination = Path(destination)
        for entry in set(self._entries(destination)) - self._before.get(destination, set()):
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                entry.unlink(missing_ok=True)


def run_isolated(function: Callable, args: tuple, limits: Limits | None, subject: str,
                 writes: str | os.PathLike | None = None) -> Any:
    """``function(*args)`` in one isolated worker; its value, or its exception raised
    here, or ``InputError("<subject>: <why>")`` when it timed out, crashed or ran out
    of memory.  When it did not succeed, the temporaries it left beside ``writes``,
    the file it was writing, are removed (see :class:`Leftovers`): also after an
    exception, since the worker leaves with ``os._exit`` and runs no finalizer (an
    :class:`usd_xform.edits.EditSession` that its caller did not close keeps its
    work file until one runs)."""
    leftovers = Leftovers([writes] if writes is not None else [])
    with IsolatedPool(1, limits) as pool:
        [(_, outcome)] = list(pool.imap(function, [args]))
    if not outcome.ok and writes is not None:
        leftovers.remove(writes)
    return outcome.result(subject)
