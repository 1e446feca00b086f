"""What runs the service's jobs: the executor interface, and the local one over the worker pool.

The :class:`service.jobrunner.JobRunner` takes queued jobs from the store and hands
each to an executor as a :class:`JobSpec`.  An executor implements three things
(:class:`JobExecutor`):

* **submit**: ``await executor.run(spec, progress, report_file)`` runs the whole job
  and returns its answer, the same dict as the synchronous endpoint's worker job (with
  ``output["written"]``, the server-side path of the resulting layer, when one was
  written).  An executor whose workers share the service's disk has a one-file job
  write its report to ``report_file`` (the answer's ``report`` is then a
  :class:`~service.answers.JSONFile` naming it, as the synchronous endpoints have it
  written to their request directory): 100k findings are not sent back through a pipe
  to be written there again.  Others return it in the answer
  (:class:`~service.answers.RawJSON`).  A job that cannot produce an answer raises a
  :class:`service.workers.PoolError` (a :class:`~service.workers.JobError` with the
  job's status and one-line message, :class:`~service.workers.JobTimeout`,
  :class:`~service.workers.WorkerCrashed`); the runner records it as the job's error.
* **cancel**: the runner cancels the task awaiting ``run`` (``task.cancel()``): the
  executor stops the work it started (kills the worker, cancels the cluster's
  futures) before the ``CancelledError`` leaves ``run``.  The service shutting
  down cancels running jobs the same way (they are queued again).
* **progress**: ``await progress(done, total)`` as units of work end: files for a
  directory check (``total`` known once the directory is listed), 0 then 1 of 1
  for one file.

The work itself is the worker jobs of :mod:`service.jobs` (``check``, ``mirror``,
``rewrite``, ``decompose`` for one file; ``list_files``, ``check_one`` and
``check_summary`` for a directory), called with plain picklable arguments, so any
executor that can call ``"module:function"`` in a process holding usd-core (a Dask
worker running :func:`usd_xform.isolation.run_isolated`, say) can run them.
:class:`LocalExecutor` runs them in the service's own :class:`~service.workers.WorkerPool`;
:class:`DaskExecutor` (``USD_XFORM_SCHEDULER`` set) on a Dask cluster, through the same
:func:`usd_xform.cluster.map_isolated` as ``usd-xform check --scheduler``.
"""

from __future__ import annotations

import asyncio
import os
import uuid
from collections.abc import Awaitable, Callable
from dataclasses import asdict, dataclass
from typing import Any, Protocol

from service.answers import RawJSON
from service.core.config import Settings
from service.workers import JobError, JobTimeout, PoolBusy, PoolError, WorkerCrashed, WorkerPool, answer
from usd_xform.errors import UsdXformError
from usd_xform.isolation import Limits, Outcome

#: ``await progress(done, total)``; ``total`` is None until it is known.
Progress = Callable[[int, int | None], Awaitable[None]]

_BUSY_RETRY = 0.5  # seconds between tries while every worker is taken and the queue is full


@dataclass(frozen=True)
class JobSpec:
    """What to run: ``service.jobs:<operation>(**args)`` on one file, or with
    ``directory`` a check of every USD file below ``args["input_path"]``.

    ``args`` are the worker job's keyword arguments (``input_path``, ``label``,
    ``roots``, ``options``, ``output``; see :mod:`service.jobs`); ``timeout`` is the
    limit of one worker call (one file) in seconds.
    """

    operation: str
    args: dict[str, Any]
    timeout: float
    directory: bool = False

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> JobSpec:
        return cls(**data)


class JobExecutor(Protocol):
    """Runs jobs (see the module docstring for the contract of :meth:`run`)."""

    async def start(self) -> None: ...

    async def close(self) -> None: ...

    async def run(self, spec: JobSpec, progress: Progress, report_file: str | None = None) -> dict[str, Any]: ...


class _WorkerCalls:
    """What both executors share: a job is worker calls of :mod:`service.jobs` (one
    for a file; for a directory, one per file, :attr:`slots` at once), each made by
    the executor's ``_call(target, timeout, **kwargs)``."""

    slots: int
    #: Whether the workers write to the service's disk (a one-file job's ``report_file``).
    local_files = False

    async def _call(self, target: str, timeout: float, **kwargs: Any) -> Any:
        raise NotImplementedError

    async def run(self, spec: JobSpec, progress: Progress, report_file: str | None = None) -> dict[str, Any]:
        if spec.directory:
            return await self._check_directory(spec, progress)
        await progress(0, 1)
        written = {"report_file": report_file} if report_file is not None and self.local_files else {}
        result = await self._call(f"service.jobs:{spec.operation}", spec.timeout, **spec.args, **written)
        await progress(1, 1)
        return result

    async def _check_directory(self, spec: JobSpec, progress: Progress) -> dict[str, Any]:
        """Every USD file below the directory, each in its own worker call (a file that
        fails is that file's ``error`` in the report), then one report."""
        args = spec.args
        directory, label = args["input_path"], args["label"].rstrip("/")
        files = await self._call("service.jobs:list_files", spec.timeout, directory=directory, options=args["options"])
        await progress(0, len(files))
        reports: list[RawJSON | dict[str, Any] | None] = [None] * len(files)
        pending = iter(enumerate(files))
        done = 0

        async def checker() -> None:  # one per slot, each taking the next file
            nonlocal done
            for index, path in pending:
                name = f"{label}/{os.path.relpath(path, directory)}"
                try:
                    answer = await self._call(
                        "service.jobs:check_one", spec.timeout,
                        input_path=path, label=name, roots=args["roots"], options=args["options"],
                        given=args.get("given"),
                    )
                    reports[index] = answer["report"]
                except PoolError as exc:  # this file's failure (timeout, crash, refused dependency), not the job's
                    reports[index] = {"file": name, "error": str(exc)}
                done += 1
                await progress(done, len(files))

        async with asyncio.TaskGroup() as group:  # a failure or a cancel stops every checker
            for _ in range(min(self.slots, len(files))):
                group.create_task(checker())
        return await self._call("service.jobs:check_summary", spec.timeout, label=label, reports=reports, options=args["options"])


class LocalExecutor(_WorkerCalls):
    """Jobs in the service's worker pool, holding at most ``slots`` of its workers at
    once (the rest keep serving the synchronous endpoints).  The pool is owned by the
    app: :meth:`start` and :meth:`close` leave it alone."""

    local_files = True

    def __init__(self, pool: WorkerPool, slots: int) -> None:
        self.pool = pool
        self.slots = max(1, min(slots, pool.size))
        self._slots = asyncio.Semaphore(self.slots)

    async def start(self) -> None:
        return None

    async def close(self) -> None:
        return None

    async def _call(self, target: str, timeout: float, **kwargs: Any) -> Any:
        """One worker call under a job slot, waiting (not failing) while the pool is full."""
        async with self._slots:
            while True:
                try:
                    return await self.pool.run(target, ceiling=timeout, stop_on_cancel=True, **kwargs)
                except PoolBusy:
                    if self.pool.closed:
                        raise
                    await asyncio.sleep(_BUSY_RETRY)



class DaskExecutor(_WorkerCalls):
    """Jobs on the Dask cluster at ``address`` (``USD_XFORM_SCHEDULER``): every worker
    call is a :func:`usd_xform.cluster.map_isolated` job, run on a Dask worker in an
    isolated worker process under the call's timeout and ``memory_mb``, as
    ``usd-xform check --scheduler`` runs files.  A directory check spreads its files
    over the cluster, as many at once as it has worker threads.

    Cancelling a call cancels its Dask task; a call already running goes on in its
    isolated worker until it ends or reaches its timeout (Dask does not stop a running
    task), its result dropped.
    """

    def __init__(self, address: str, memory_mb: int | None) -> None:
        self.address = address
        self.memory_mb = memory_mb or None
        self.slots = 1
        self.client: Any = None

    async def start(self) -> None:
        from usd_xform.cluster import connect

        self.client = await asyncio.to_thread(connect, self.address)
        self.slots = max(1, sum(self.client.nthreads().values()))

    async def close(self) -> None:
        if self.client is not None:
            await asyncio.to_thread(self.client.close)

    async def _call(self, target: str, timeout: float, **kwargs: Any) -> Any:
        """``target(**kwargs)`` on the cluster, answered as the local pool answers."""
        name = f"usd-xform-job-{uuid.uuid4().hex[:8]}"
        call = asyncio.ensure_future(asyncio.to_thread(self._run_one, name, target, kwargs, timeout))
        try:
            outcome = await asyncio.shield(call)
        except asyncio.CancelledError:
            await asyncio.to_thread(self._cancel, name)
            await asyncio.wait([call])
            raise
        except UsdXformError as exc:  # the cluster could not run it (lost scheduler, other usd-xform version)
            raise JobError(str(exc), kind=type(exc).__name__, http_status=exc.http_status) from None
        return _reply_value(outcome, timeout)

    def _run_one(self, name: str, target: str, kwargs: dict, timeout: float) -> Outcome:
        from usd_xform.cluster import map_isolated

        limits = Limits(timeout=timeout, memory_mb=self.memory_mb)
        limit = f"the worker memory limit ({self.memory_mb} MiB)" if self.memory_mb else "the memory available"
        for _, outcome in map_isolated(self.client, answer, [(target, kwargs, limit)], limits, name=name):
            return outcome
        raise WorkerCrashed("the Dask cluster returned no result")

    def _cancel(self, name: str) -> None:
        """Cancel the tasks of call ``name`` (their keys start with it)."""
        from distributed import Future

        keys = [key for key in self.client.futures if str(key).startswith(name)]
        if keys:
            self.client.cancel([Future(key, self.client) for key in keys])


def _reply_value(outcome: Outcome, timeout: float) -> Any:
    """The value of a worker call from its :class:`~usd_xform.isolation.Outcome` of
    :func:`service.workers.answer`, or the :class:`~service.workers.PoolError` the local
    pool raises for the same failure."""
    if outcome.exception is not None:  # answer() makes every Exception a reply: only an exit gets here
        raise WorkerCrashed(f"the worker ended on this input on the Dask cluster ({type(outcome.exception).__name__})")
    if outcome.error is not None:
        if "time limit" in outcome.error:
            raise JobTimeout(f"the job ran past its {timeout:g} s timeout on the Dask cluster")
        raise WorkerCrashed(f"the worker died on this input on the Dask cluster ({outcome.error})")
    reply = outcome.value
    if reply[0] == "ok":
        return reply[1]
    _, kind, message, status, details = reply
    raise JobError(message, kind=kind, http_status=status, details=details)


def make_executor(settings: Settings, pool: WorkerPool) -> JobExecutor:
    """The executor the settings ask for: the Dask cluster of ``USD_XFORM_SCHEDULER``
    when set, else the local worker pool."""
    if settings.scheduler:
        return DaskExecutor(settings.scheduler, settings.worker_memory_mb)
    return LocalExecutor(pool, settings.job_workers)
