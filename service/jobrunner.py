"""The loop that runs the service's jobs: queued records in, results out.

:class:`JobRunner` takes the oldest queued job from the :class:`~service.jobstore.JobStore`
whenever one of its ``concurrency`` places is free, runs it on the executor
(:mod:`service.executor`) and records how it ended:

* ``succeeded``: the report, as the worker rendered it, goes to ``<job dir>/report.json``
  (a local worker writes it beside, to ``.report.json.part``, and it is moved in),
  the rest of the answer to ``<job dir>/result.json`` and the resulting
  layer, unless written to ``output.path``, to ``<job dir>/out/``; a result larger
  than ``max_result_bytes`` (answer and layer) fails the job instead (413,
  ``ResultTooLarge``).
* ``failed``: the error the synchronous endpoint would have answered (status,
  kind, one-line message).
* cancelled (:meth:`JobRunner.cancel`): the task running the job is cancelled and
  the executor stops its worker.

Either way the job's upload (``<job dir>/in``) and a report left partial are removed
once it has ended.
Stopping the service (:meth:`JobRunner.close`) stops the running jobs the same
way but queues them again, and :meth:`JobRunner.start` requeues what a crash left
running, so a restart loses nothing (every operation writes its outputs
atomically: running a job again is safe).  Expired jobs are swept every
``min(ttl, 60)`` seconds.
"""

from __future__ import annotations

import asyncio
import json
import logging
import os
import shutil
from pathlib import Path
from typing import Any

from service.answers import JSONFile
from service.executor import JobExecutor, JobSpec
from service.jobstore import JobRecord, JobStore
from service.workers import PoolError

log = logging.getLogger("usd_xform.service.jobs")

RESULT_FILE = "result.json"
REPORT_FILE = "report.json"
OUTPUT_DIR = "out"
UPLOAD_DIR = "in"


class JobRunner:
    """Runs queued jobs on ``executor``, at most ``concurrency`` at once."""

    def __init__(self, store: JobStore, executor: JobExecutor, *, concurrency: int, max_result_bytes: int) -> None:
        self.store = store
        self.executor = executor
        self.concurrency = concurrency
        self.max_result_bytes = max_result_bytes
        self._running: dict[str, asyncio.Task] = {}
        self._wakeup = asyncio.Event()
        self._closing = False
        self._loops: list[asyncio.Task] = []

    async def start(self) -> None:
        """Requeue what an earlier run left running, drop expired jobs, start the loops."""
        requeued = await self.store.recover()
        if requeued:
            log.info("%d interrupted jobs queued again", requeued)
        await self.store.sweep()
        self._loops = [asyncio.create_task(self._dispatch()), asyncio.create_task(self._sweep())]
        self.wake()

    def wake(self) -> None:
        """Look for queued jobs now (after a submission)."""
        self._wakeup.set()

    async def cancel(self, job_id: str) -> None:
        """Stop the job if it runs here (its record is already ``cancelled``); returns
        once its worker is stopped.

        A job claimed just before it was cancelled has its task already: the store's
        calls complete in order on its one thread, so the dispatch loop resumes from
        the claim (and registers the task, without awaiting) before the cancel's own
        store call returns."""
        task = self._running.get(job_id)
        if task is not None:
            task.cancel()
            await asyncio.wait([task])

    async def close(self) -> None:
        """Stop the loops and the running jobs; those go back to the queue."""
        self._closing = True
        tasks = [*self._loops, *self._running.values()]
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)

    # -- the loops -----------------------------------------------------------------

    async def _dispatch(self) -> None:
        while True:
            await self._wakeup.wait()
            self._wakeup.clear()
            while len(self._running) < self.concurrency:
                try:
                    record = await self.store.claim()
                except Exception:  # noqa: BLE001 - e.g. a locked or full disk: try again soon
                    log.exception("taking the next queued job failed; retrying")
                    asyncio.get_running_loop().call_later(1.0, self.wake)
                    break
                if record is None:
                    break
                task = asyncio.create_task(self._run(record), name=f"job-{record.id}")
                self._running[record.id] = task
                task.add_done_callback(lambda _, job_id=record.id: self._ended(job_id))

    def _ended(self, job_id: str) -> None:
        self._running.pop(job_id, None)
        self.wake()

    async def _sweep(self) -> None:
        while True:
            await asyncio.sleep(min(self.store.ttl, 60.0))
            try:
                await self.store.sweep()
            except Exception:  # noqa: BLE001 - a disk hiccup must not end the sweeping
                log.exception("sweeping expired jobs failed")

    # -- one job ---------------------------------------------------------------------

    async def _run(self, record: JobRecord) -> None:
        spec = JobSpec.from_dict(record.spec)
        directory = self.store.directory(record.id)

        async def progress(done: int, total: int | None) -> None:
            await self.store.progress(record.id, done, total)

        try:
            result = await self.executor.run(spec, progress, str(_partial(directory / REPORT_FILE)))
            await self._succeed(record.id, spec, directory, result)
        except asyncio.CancelledError:
            if self._closing:
                await self.store.requeue(record.id)
                return  # its upload stays for the next run
            raise
        except PoolError as exc:
            await self._fail(record.id, exc.http_status, exc.kind, str(exc))
        except Exception as exc:  # noqa: BLE001 - a bug or a full disk: the job fails, the service goes on
            log.exception("job %s failed unexpectedly", record.id)
            await self._fail(record.id, 500, type(exc).__name__, f"internal error: {type(exc).__name__}: {exc}")
        shutil.rmtree(directory / UPLOAD_DIR, ignore_errors=True)
        _partial(directory / REPORT_FILE).unlink(missing_ok=True)  # a worker that wrote it, then failed

    async def _fail(self, job_id: str, status: int, kind: str, detail: str) -> None:
        await self.store.finish(job_id, "failed", {"status": status, "error": kind, "detail": " ".join(detail.split())})

    async def _succeed(self, job_id: str, spec: JobSpec, directory: Path, result: dict[str, Any]) -> None:
        result["file"] = spec.args["label"]
        result.pop("timing", None)
        size = await asyncio.to_thread(_keep_result, directory, result, spec)
        if size > self.max_result_bytes:
            await asyncio.to_thread(_drop_result, directory)
            await self._fail(
                job_id, 413, "ResultTooLarge",
                f"the result is {size} bytes, over the limit of {self.max_result_bytes} bytes (USD_XFORM_MAX_RESULT_BYTES)",
            )
        elif not await self.store.finish(job_id, "succeeded", result_bytes=size):
            await asyncio.to_thread(_drop_result, directory)  # cancelled while finishing


def _keep_result(directory: Path, result: dict[str, Any], spec: JobSpec) -> int:
    """Move the resulting layer into ``directory/out`` (unless it went to
    ``output.path``), keep the report (the worker's :class:`~service.answers.RawJSON`
    written, or its :class:`~service.answers.JSONFile` moved into place) and write the
    rest of the answer, atomically; returns the bytes kept."""
    size = 0
    output = result.get("output")
    destination = ((spec.args.get("options") or {}).get("output") or {}).get("path")
    if output is not None and destination is not None:
        output.pop("written")
        output["path"] = destination
    elif output is not None:
        written = Path(output["written"])
        kept = directory / OUTPUT_DIR / output["filename"]
        if written != kept:
            kept.parent.mkdir(exist_ok=True)
            shutil.move(written, kept)
        output["written"] = f"{OUTPUT_DIR}/{kept.name}"
        size += kept.stat().st_size
    report = result.pop("report")
    if isinstance(report, JSONFile):  # written by the worker, beside where it is kept
        os.replace(report.path, directory / REPORT_FILE)
        size += (directory / REPORT_FILE).stat().st_size
    else:
        size += _write(directory / REPORT_FILE, report.data)
    return size + _write(directory / RESULT_FILE, json.dumps(result).encode())


def _partial(path: Path) -> Path:
    """Where ``path`` is written before it is moved into place."""
    return path.with_name(f".{path.name}.part")


def _write(path: Path, data: bytes) -> int:
    work = _partial(path)
    work.write_bytes(data)
    os.replace(work, path)
    return len(data)


def _drop_result(directory: Path) -> None:
    shutil.rmtree(directory / OUTPUT_DIR, ignore_errors=True)
    for name in (RESULT_FILE, REPORT_FILE):
        (directory / name).unlink(missing_ok=True)


def read_result(directory: Path) -> dict[str, Any]:
    """The answer a job kept (see :func:`_keep_result`), its ``report`` the
    :class:`~service.answers.JSONFile` kept (a dict in a result kept by an earlier version)."""
    result = json.loads((directory / RESULT_FILE).read_bytes())
    report = directory / REPORT_FILE
    if report.exists():
        result["report"] = JSONFile(str(report))
    return result
