"""The worker pool with real processes: results, errors, crashes, hangs, memory, queueing."""

from __future__ import annotations

import asyncio
import os
import signal
import time

import pytest

from service.workers import JobError, PoolBusy, WorkerPool


def run(coro):
    return asyncio.run(coro)


async def _with_pool(body, size=1, **kwargs):
    pool = WorkerPool(size, timeout=kwargs.pop("timeout", 10.0), **kwargs)
    await pool.start()
    try:
        return await body(pool)
    finally:
        await pool.close()


def test_results_come_from_other_processes():
    async def body(pool):
        pids = await asyncio.gather(*(pool.run("pool_jobs:pid") for _ in range(4)))
        return pids, await pool.run("pool_jobs:echo", value={"a": [1, 2.5, None]})

    pids, echoed = run(_with_pool(body, size=2))
    assert os.getpid() not in pids and 1 <= len(set(pids)) <= 2
    assert echoed == {"a": [1, 2.5, None]}


@pytest.mark.parametrize(
    ("job", "kwargs", "status", "kind", "text"),
    [
        ("pool_jobs:bad_input", {"name": "x.usda"}, 422, "InputError", "x.usda: not a USD file"),
        ("pool_jobs:bug", {}, 500, "ValueError", "internal error: ValueError: unexpected"),
        ("pool_jobs:unpicklable", {}, 500, "PicklingError", "not transferable"),
    ],
)
def test_job_errors_answer_with_status_and_keep_the_worker(job, kwargs, status, kind, text):
    async def body(pool):
        before = await pool.run("pool_jobs:pid")
        with pytest.raises(JobError) as info:
            await pool.run(job, **kwargs)
        return before, info.value, await pool.run("pool_jobs:pid"), pool.stats()

    before, error, after, stats = run(_with_pool(body))
    assert error.http_status == status and text in str(error)
    assert error.kind in (kind, "AttributeError")  # pickling a local function raises either
    assert before == after and stats.restarts == {}


@pytest.mark.parametrize(
    ("job", "kwargs", "reason", "status", "text"),
    [
        ("pool_jobs:exit_now", {"status": 3}, "crash", 422, "exit status 3"),
        ("pool_jobs:segfault", {}, "crash", 422, "SIGSEGV"),
        ("pool_jobs:sleep", {"seconds": 30}, "timeout", 504, "timeout"),
        ("pool_jobs:allocate", {"mib": 4096}, "memory", 422, "memory limit (512 MiB)"),
    ],
)
def test_a_failing_worker_fails_one_job_and_is_replaced(job, kwargs, reason, status, text):
    async def body(pool):
        before = await pool.run("pool_jobs:pid")
        started = time.monotonic()
        with pytest.raises(JobError) as info:
            await pool.run(job, **kwargs)
        elapsed = time.monotonic() - started
        after = await pool.run("pool_jobs:pid")
        return before, info.value, elapsed, after, pool.stats()

    before, error, elapsed, after, stats = run(_with_pool(body, timeout=1.0, memory_limit_mb=512))
    assert error.http_status == status and text in str(error)
    assert after != before  # a new process took over
    assert stats.restarts == {reason: 1} and stats.ready == 1
    assert elapsed < 5


def test_per_job_timeout_is_capped_by_the_pool_timeout():
    async def body(pool):
        with pytest.raises(JobError) as info:
            await pool.run("pool_jobs:sleep", timeout=0.2, seconds=5)
        return info.value

    error = run(_with_pool(body, timeout=10.0))
    assert error.http_status == 504 and "0.2 s" in str(error)


def test_requests_queue_when_workers_are_busy_and_overflow_is_refused():
    async def body(pool):
        started = time.monotonic()
        queued = [asyncio.ensure_future(pool.run("pool_jobs:sleep", seconds=0.4)) for _ in range(3)]
        await asyncio.sleep(0.1)  # one running, two waiting
        assert pool.stats().busy == 1 and pool.stats().waiting == 2
        with pytest.raises(PoolBusy):
            await pool.run("pool_jobs:pid")
        pids = await asyncio.gather(*queued)
        return pids, time.monotonic() - started

    pids, elapsed = run(_with_pool(body, size=1, max_queue=2))
    assert len(set(pids)) == 1 and elapsed >= 1.2  # one after the other in one worker


def test_a_cancelled_request_gives_its_worker_back():
    async def body(pool):
        task = asyncio.ensure_future(pool.run("pool_jobs:sleep", seconds=0.3))
        await asyncio.sleep(0.05)
        task.cancel()
        return await asyncio.wait_for(pool.run("pool_jobs:pid"), 5), pool.stats()

    pid, stats = run(_with_pool(body))
    assert pid > 0 and stats.restarts == {}


def test_a_job_s_reference_cycles_are_freed_before_the_next_job(tmp_path):
    marker = str(tmp_path / "freed")

    async def body(pool):
        first = await pool.run("pool_jobs:pid")
        await pool.run("pool_jobs:leave_cycle", path=marker)
        return first, await pool.run("pool_jobs:exists", path=marker), await pool.run("pool_jobs:pid")

    first, freed, last = run(_with_pool(body))
    assert freed and first == last  # by the worker that ran the job, after its reply


def test_a_worker_that_died_idle_is_replaced_before_it_gets_a_job():
    async def body(pool):
        first = await pool.run("pool_jobs:pid")
        os.kill(first, signal.SIGKILL)
        await asyncio.sleep(0.2)
        return first, await pool.run("pool_jobs:pid"), pool.stats()

    first, second, stats = run(_with_pool(body))
    assert second != first and stats.restarts == {"exit": 1}


def test_workers_get_a_share_of_the_cores_for_usd_threads():
    async def body(pool):
        return await pool.run("pool_jobs:environment", names=["PXR_WORK_THREAD_LIMIT", "MALLOC_ARENA_MAX"])

    before = {name: os.environ.get(name) for name in ("PXR_WORK_THREAD_LIMIT", "MALLOC_ARENA_MAX")}
    threads, arenas = run(_with_pool(body, size=2))
    expected = before["PXR_WORK_THREAD_LIMIT"] or str(max(1, (os.cpu_count() or 1) // 2))
    assert (threads, arenas) == (expected, before["MALLOC_ARENA_MAX"] or "4") and int(threads) >= 1
    # this process keeps its own environment (usd-core here, and in the CLIs it starts, would print a banner)
    assert {name: os.environ.get(name) for name in before} == before
