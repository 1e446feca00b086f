"""A small pool of worker processes that do the work which opens USD files.

The server process never opens a USD file: each request's job runs in a worker
process, one job per worker at a time.  A worker

* runs under an address-space limit (``resource.RLIMIT_AS``), so a file that makes
  usd-core allocate without bound gets a ``MemoryError`` (and the worker is
  recycled) instead of exhausting the machine;
* is killed and replaced when a job exceeds its timeout (:class:`JobTimeout`, 504);
* is replaced when it dies during a job (segfault, abort, ``os._exit``, a kill
  from outside): only that job fails (:class:`WorkerCrashed`, 422).

Requests wait in a queue when every worker is busy (at most ``max_queue`` of them,
:class:`PoolBusy` beyond).  The asyncio side never blocks: the blocking pipe
round trip of a job runs in a thread of the pool's own executor, and a request
that is cancelled (client gone) leaves its job to finish and its worker to come
back to the pool; a call made with ``stop_on_cancel`` (the service's jobs) has its
worker killed and replaced instead.

Workers come from a ``forkserver`` that imports the ``preload`` modules once, so a
replacement starts in milliseconds, already holding usd-core.  Jobs are named
``"module:function"``; the function is called with keyword arguments and returns a
picklable value.  An exception with an ``http_status`` attribute (the
:mod:`usd_xform.errors` family) travels back as a :class:`JobError` with that
status and its one-line message; any other exception is a 500 whose traceback goes
to the worker's stderr, not to the client.
"""

from __future__ import annotations

import asyncio
import gc
import importlib
import logging
import multiprocessing
import os
import resource
import signal
import sys
import threading
import time
import traceback
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from usd_xform.collector import collection_paused
from usd_xform.isolation import WorkerProcess

log = logging.getLogger("usd_xform.service.workers")

_READY_TIMEOUT = 60.0  # seconds a new worker may take to import its preload modules
_STOP_GRACE = 2.0


class PoolError(Exception):
    """A job that did not produce a result; ``http_status`` says how to answer."""

    http_status = 500

    def __init__(self, message: str, *, kind: str | None = None, details: Any = None) -> None:
        super().__init__(message)
        self.kind = kind or type(self).__name__
        self.details = details


class JobError(PoolError):
    """The job raised; carries the exception's class name, message and status."""

    def __init__(self, message: str, *, kind: str, http_status: int, details: Any = None) -> None:
        super().__init__(message, kind=kind, details=details)
        self.http_status = http_status


class JobTimeout(PoolError):
    """The job ran past its timeout; its worker was killed and replaced."""

    http_status = 504


class WorkerCrashed(PoolError):
    """The worker died during the job; it was replaced."""

    http_status = 422


class PoolBusy(PoolError):
    """Every worker is busy and the queue is full, or the pool is shut down."""

    http_status = 503


@dataclass(frozen=True)
class PoolStats:
    """A snapshot for /readyz and /metrics."""

    size: int
    ready: int
    busy: int
    waiting: int
    restarts: dict[str, int]


def _worker_main(conn: Connection, memory_limit: int, preload: tuple[str, ...]) -> None:
    """Body of a worker process: answer ``(target, kwargs)`` jobs until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the server owns Ctrl-C and stops us itself
    if memory_limit > 0:
        resource.setrlimit(resource.RLIMIT_AS, (memory_limit, memory_limit))
    for name in preload:
        importlib.import_module(name)
    gc.freeze()  # what the modules hold lives as long as the worker: no collection scans it
    conn.send(("ready", os.getpid()))
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        if message is None:
            return
        target, kwargs = message
        reply = answer(target, kwargs, f"the worker memory limit ({memory_limit // 2**20} MiB)")
        recycle = reply[1] == "MemoryError"
        try:
            conn.send(reply)
        except Exception as exc:  # noqa: BLE001 - e.g. an unpicklable result
            conn.send(("error", type(exc).__name__, f"internal error: result not transferable: {_one_line(exc)}", 500, None))
        _after_reply.clear()
        gc.collect()  # the job's reference cycles (a composed stage is one), not the next job's to free
        if recycle:
            return


#: What the job just run left to free once its reply is sent (:func:`free_after_reply`).
_after_reply: list[Any] = []


def free_after_reply(*values: Any) -> None:
    """Keep ``values`` alive until this worker has sent the reply of the job it runs:
    freeing a large report (100k findings) and its layer takes a noticeable part of a
    second that the client need not wait for.  After the reply the worker also collects
    the reference cycles the job left: a composed stage is one (holding its layers), and
    would otherwise wait for a full collection in the middle of a later job, its memory
    counted against that job's limit.  (Where this module sends no reply, as on a Dask
    worker, the values go when the next job starts, or with the process.)"""
    _after_reply.extend(values)


def answer(target: str, kwargs: dict, memory_limit: str) -> tuple:
    """``target(**kwargs)`` as a worker's reply: ``("ok", value)``, or ``("error", kind,
    one-line message, HTTP status, details)`` for any failure (``memory_limit`` names
    the limit a ``MemoryError`` exceeded).  What every executor's workers send back."""
    _after_reply.clear()  # an earlier job's, where no reply was sent since
    try:
        with collection_paused():  # the worker collects after the reply
            return ("ok", _resolve(target)(**kwargs))
    except MemoryError:
        return ("error", "MemoryError", f"the job exceeded {memory_limit}", 422, None)
    except Exception as exc:  # noqa: BLE001 - every failure becomes an answer
        status = getattr(exc, "http_status", None)
        if isinstance(status, int):
            return ("error", type(exc).__name__, _one_line(exc), status, getattr(exc, "details", None))
        traceback.print_exc(file=sys.stderr)
        return ("error", type(exc).__name__, f"internal error: {type(exc).__name__}: {_one_line(exc)}", 500, None)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def _resolve(target: str):
    module, _, function = target.partition(":")
    return getattr(importlib.import_module(module), function)


class _Worker(WorkerProcess):
    """One worker process and the parent's end of its pipe (used by one thread at a time)."""

    grace = _STOP_GRACE
    cancelled = False  #: killed because its caller was cancelled (see WorkerPool.run)

    def __init__(self, ctx, memory_limit: int, preload: tuple[str, ...]) -> None:
        self.conn, child = ctx.Pipe(duplex=True)
        self.process = ctx.Process(
            target=_worker_main, args=(child, memory_limit, preload), name="usd-xform-worker", daemon=True
        )
        self.process.start()
        child.close()
        try:
            if not wait([self.conn], _READY_TIMEOUT):
                raise EOFError
            _, self.pid = self.conn.recv()
        except (EOFError, OSError):
            self.kill()
            raise RuntimeError(f"a worker failed to start ({self.describe_exit()})") from None

    def call(self, target: str, kwargs: dict, timeout: float) -> tuple:
        """Run one job; returns the worker's reply or raises JobTimeout / WorkerCrashed."""
        try:
            self.conn.send((target, kwargs))
        except (OSError, EOFError):
            raise WorkerCrashed(f"the worker died before the job started ({self.describe_exit()}); it was replaced") from None
        ready = wait([self.conn, self.process.sentinel], timeout)
        if not ready:
            self.kill()
            raise JobTimeout(f"the job ran past the {timeout:g} s timeout; its worker was stopped and replaced")
        if self.conn in ready:
            try:
                return self.conn.recv()
            except (EOFError, OSError):
                pass
        self.kill()
        raise WorkerCrashed(
            f"the worker died while processing the request ({self.describe_exit()}); "
            "the input may be malformed; the worker was replaced"
        )

    def alive(self) -> bool:
        return self.process.is_alive()

    def describe_exit(self) -> str:
        self.process.join(0.5)
        code = self.process.exitcode
        if code is None:
            return "still running"
        if code < 0:
            try:
                return f"killed by {signal.Signals(-code).name}"
            except ValueError:
                return f"killed by signal {-code}"
        return f"exit status {code}"


class WorkerPool:
    """``size`` worker processes and the queue of requests waiting for one.

    Parameters
    ----------
    size : int
        Number of worker processes.
    timeout : float
        Default per-job timeout in seconds.
    memory_limit_mb : int
        ``RLIMIT_AS`` of each worker in MiB; 0 = unlimited.
    max_queue : int
        Jobs that may wait for a free worker; more get :class:`PoolBusy`.
    preload : tuple of str
        Modules each worker imports once (in the forkserver) before its first job.
    """

    def __init__(
        self,
        size: int,
        *,
        timeout: float,
        memory_limit_mb: int = 0,
        max_queue: int = 64,
        preload: tuple[str, ...] = (),
    ) -> None:
        self.size = size
        self.timeout = timeout
        self.max_queue = max_queue
        self._memory_limit = memory_limit_mb * 2**20
        self._preload = preload
        self._ctx = multiprocessing.get_context("forkserver")
        self._ctx.set_forkserver_preload(list(preload))
        self._executor = ThreadPoolExecutor(max_workers=2 * size, thread_name_prefix="usd-xform-pool")
        self._idle: asyncio.Queue[_Worker] | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._workers: set[_Worker] = set()
        self._lock = threading.Lock()
        self._busy = 0
        self._waiting = 0
        self._closed = False
        self.restarts: Counter[str] = Counter()

    async def start(self) -> None:
        """Start every worker (concurrently); returns when all are ready.

        The forkserver, and so every worker, starts with ``PXR_WORK_THREAD_LIMIT``
        (usd-core's thread pool) at the cores divided among the workers and
        ``MALLOC_ARENA_MAX`` at 4, unless the environment sets them: on a many-core
        machine the default thread stacks and malloc arenas alone would reserve
        gigabytes of the address space that the memory limit bounds.  This process's
        own environment is left as it was.
        """
        wanted = {"PXR_WORK_THREAD_LIMIT": str(max(1, (os.cpu_count() or 1) // self.size)), "MALLOC_ARENA_MAX": "4"}
        added = [name for name in wanted if name not in os.environ]
        os.environ.update({name: wanted[name] for name in added})
        self._loop = asyncio.get_running_loop()
        self._idle = asyncio.Queue()
        try:  # the forkserver starts with the first worker; later workers fork from it
            workers = await asyncio.gather(*(self._loop.run_in_executor(self._executor, self._spawn)
                                             for _ in range(self.size)))
        finally:
            for name in added:
                os.environ.pop(name, None)
        for worker in workers:
            self._idle.put_nowait(worker)

    async def run(
        self,
        target: str,
        timeout: float | None = None,
        *,
        ceiling: float | None = None,
        stop_on_cancel: bool = False,
        **kwargs: Any,
    ) -> Any:
        """Run ``target(**kwargs)`` in a worker and return its result.

        ``timeout`` (seconds) shortens this job's limit, never lengthens it; the limit
        is ``ceiling`` when given (the service's jobs), else the pool's timeout.
        With ``stop_on_cancel``, cancelling the caller kills the worker (it is
        replaced) and returns once it is gone; without, the job runs on and its
        worker comes back to the pool.

        Raises
        ------
        JobError
            The job raised (its ``http_status`` and class name as ``kind``), ran past
            its timeout (504, kind ``JobTimeout``) or its worker died (422, kind
            ``WorkerCrashed``); a worker that failed is replaced.
        PoolBusy
            The queue is full or the pool is closed.
        """
        if self._closed or self._idle is None:
            raise PoolBusy("the service is shutting down")
        if self._idle.empty() and self._waiting >= self.max_queue:
            raise PoolBusy(f"all {self.size} workers are busy and {self._waiting} requests are waiting; retry later")
        self._waiting += 1
        try:
            worker = await self._idle.get()
            while not worker.alive():  # died while idle (killed from outside): replace it, take another
                self._replace(worker, "exit")
                worker = await self._idle.get()
        finally:
            self._waiting -= 1
        ceiling = ceiling or self.timeout
        limit = min(timeout, ceiling) if timeout else ceiling
        self._busy += 1
        future = self._loop.run_in_executor(self._executor, self._execute, worker, target, kwargs, limit)
        try:
            reply = await asyncio.shield(future)
        except asyncio.CancelledError:
            if stop_on_cancel:
                worker.cancelled = True
                worker.process.kill()  # the executor thread sees it die and replaces it
                await asyncio.wait([future])
            raise
        if reply[0] == "ok":
            return reply[1]
        _, kind, message, status, details = reply
        raise JobError(message, kind=kind, http_status=status, details=details)

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called (every call then gets :class:`PoolBusy`)."""
        return self._closed

    def stats(self) -> PoolStats:
        with self._lock:
            alive = sum(1 for w in self._workers if w.alive())
        return PoolStats(
            size=self.size, ready=alive, busy=self._busy, waiting=self._waiting, restarts=dict(self.restarts)
        )

    async def close(self) -> None:
        """Stop every worker (idle ones politely, busy ones by force after the grace period)."""
        self._closed = True
        with self._lock:
            workers = list(self._workers)
            self._workers.clear()
        await asyncio.gather(*(self._loop.run_in_executor(None, w.stop) for w in workers))
        self._executor.shutdown(wait=False, cancel_futures=True)

    # -- executor side -------------------------------------------------------

    def _spawn(self) -> _Worker:
        worker = _Worker(self._ctx, self._memory_limit, self._preload)
        with self._lock:
            self._workers.add(worker)
        return worker

    def _execute(self, worker: _Worker, target: str, kwargs: dict, timeout: float) -> tuple:
        started = time.monotonic()
        try:
            reply = worker.call(target, kwargs, timeout)
        except JobTimeout as exc:
            self._replace(worker, "timeout")
            return ("error", type(exc).__name__, str(exc), exc.http_status, None)
        except WorkerCrashed as exc:
            self._replace(worker, "cancel" if worker.cancelled else "crash")
            return ("error", type(exc).__name__, str(exc), exc.http_status, None)
        finally:
            self._loop.call_soon_threadsafe(self._job_done)
        if reply[0] == "error" and reply[1] == "MemoryError":
            self._replace(worker, "memory")  # it ends itself after such a job
        elif not worker.alive():
            self._replace(worker, "cancel" if worker.cancelled else "exit")
        else:
            self._loop.call_soon_threadsafe(self._release, worker)
        log.debug("job %s took %.3f s", target, time.monotonic() - started)
        return reply

    def _replace(self, worker: _Worker, reason: str) -> None:
        worker.kill()
        with self._lock:
            self._workers.discard(worker)
        if self._closed:
            return
        self.restarts[reason] += 1
        log.warning("worker %s replaced (%s)", worker.pid, reason)
        self._executor.submit(self._spawn_into_pool)

    def _spawn_into_pool(self) -> None:
        while not self._closed:
            try:
                worker = self._spawn()
            except Exception:  # noqa: BLE001 - keep trying: the pool must get back to size
                log.exception("starting a replacement worker failed; retrying")
                time.sleep(1.0)
                continue
            self._loop.call_soon_threadsafe(self._release, worker)
            return

    # -- event-loop side -----------------------------------------------------

    def _job_done(self) -> None:
        self._busy -= 1

    def _release(self, worker: _Worker) -> None:
        if self._closed:
            self._executor.submit(worker.stop)
        else:
            self._idle.put_nowait(worker)
