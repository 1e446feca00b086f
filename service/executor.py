"""What runs the service's jobs: the executor interface, and the local one over the worker pool.

The :class:`service.jobrunner.JobRunner` takes queued jobs from the store and hands
each to an executor as a :class:`JobSpec`.  An executor implements three things
(:class:`JobExecutor`):

* **submit**: ``await executor.run(spec, progress)`` runs the whole job and returns
  its answer, the same dict as the synchronous endpoint's worker job (with
  ``output["written"]``, the server-side path of the resulting layer, when one was
  written).  A job that cannot produce an answer raises a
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
:class:`LocalExecutor` runs them in the service's own :class:`~service.workers.WorkerPool`.
"""

from __future__ import annotations

import asyncio
import os
from collections.abc import Awaitable, Callable
from dataclasses import asdict, dataclass
from typing import Any, Protocol

from service.core.config import Settings
from service.workers import PoolBusy, PoolError, WorkerPool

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

    async def run(self, spec: JobSpec, progress: Progress) -> dict[str, Any]: ...


class LocalExecutor:
    """Jobs in the service's worker pool, holding at most ``slots`` of its workers at
    once (the rest keep serving the synchronous endpoints).  The pool is owned by the
    app: :meth:`start` and :meth:`close` leave it alone."""

    def __init__(self, pool: WorkerPool, slots: int) -> None:
        self.pool = pool
        self.slots = max(1, min(slots, pool.size))
        self._slots = asyncio.Semaphore(self.slots)

    async def start(self) -> None:
        return None

    async def close(self) -> None:
        return None

    async def run(self, spec: JobSpec, progress: Progress) -> dict[str, Any]:
        if spec.directory:
            return await self._check_directory(spec, progress)
        await progress(0, 1)
        result = await self._call(f"service.jobs:{spec.operation}", spec.timeout, **spec.args)
        await progress(1, 1)
        return result

    async def _check_directory(self, spec: JobSpec, progress: Progress) -> dict[str, Any]:
        """Every USD file below the directory, each in its own worker call (a file that
        fails is that file's ``error`` in the report), then one report."""
        args = spec.args
        directory, label = args["input_path"], args["label"].rstrip("/")
        files = await self._call("service.jobs:list_files", spec.timeout, directory=directory, options=args["options"])
        await progress(0, len(files))
        reports: list[dict[str, Any] | None] = [None] * len(files)
        pending = iter(enumerate(files))
        done = 0

        async def checker() -> None:  # one per slot, each taking the next file
            nonlocal done
            for index, path in pending:
                name = f"{label}/{os.path.relpath(path, directory)}"
                try:
                    reports[index] = await self._call(
                        "service.jobs:check_one", spec.timeout,
                        input_path=path, label=name, roots=args["roots"], options=args["options"],
                    )
                except PoolError as exc:  # this file's failure (timeout, crash, refused dependency), not the job's
                    reports[index] = {"file": name, "error": str(exc)}
                done += 1
                await progress(done, len(files))

        async with asyncio.TaskGroup() as group:  # a failure or a cancel stops every checker
            for _ in range(min(self.slots, len(files))):
                group.create_task(checker())
        return await self._call("service.jobs:check_summary", spec.timeout, label=label, reports=reports, options=args["options"])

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


def make_executor(settings: Settings, pool: WorkerPool) -> JobExecutor:
    """The executor the settings ask for: the local worker pool (the one there is)."""
    return LocalExecutor(pool, settings.job_workers)
