"""The job store on a real SQLite file: limits, owners, state changes, recovery after a crash, expiry."""

from __future__ import annotations

import asyncio
import sqlite3
import time
from dataclasses import replace

from service.jobstore import MAX_ATTEMPTS, JobRecord, JobStore, owner_of

ALICE, BOB = owner_of("token-alice"), owner_of("token-bob")


def record(job_id: str, owner: str = ALICE, created: float | None = None) -> JobRecord:
    return JobRecord(
        id=job_id, owner=owner, operation="check", label=f"{job_id}.usda",
        spec={"operation": "check", "args": {"label": f"{job_id}.usda"}, "timeout": 60.0, "directory": False},
        state="queued", done=0, total=None, created=created or time.time(), started=None, finished=None,
        attempts=0, error=None, result_bytes=None,
    )


def run(coroutine):
    return asyncio.run(coroutine)


def test_the_database_is_a_wal_file_holding_token_hashes_only(tmp_path):
    async def scenario():
        store = JobStore(tmp_path, ttl=60)
        assert await store.add(record("a"), limit=5)
        await store.close()

    run(scenario())
    with sqlite3.connect(tmp_path / "jobs.sqlite3") as db:
        assert db.execute("PRAGMA journal_mode").fetchone() == ("wal",)
        assert db.execute("SELECT owner FROM jobs").fetchall() == [(ALICE,)]
    assert b"token-alice" not in b"".join(p.read_bytes() for p in tmp_path.glob("jobs.sqlite3*"))
    assert owner_of(None) == "" and len(ALICE) == 64


def test_unfinished_jobs_are_limited_per_owner_and_seen_only_by_it(tmp_path):
    async def scenario():
        store = JobStore(tmp_path, ttl=60)
        assert [await store.add(record(f"a{i}", created=i + 1), limit=2) for i in range(3)] == [True, True, False]
        assert await store.add(record("b0", BOB), limit=2)
        assert await store.get("a0", BOB) is None and (await store.get("a0", ALICE)).label == "a0.usda"
        assert [r.id for r in await store.list(ALICE, 10)] == ["a1", "a0"] and [r.id for r in await store.list(BOB, 10)] == ["b0"]
        claimed = await store.claim()
        assert (claimed.id, claimed.state, claimed.attempts) == ("a0", "running", 1) and claimed.started is not None
        await store.progress("a0", 2, 5)
        assert await store.finish("a0", "succeeded", result_bytes=10)
        assert not await store.finish("a0", "failed")  # no longer running
        assert await store.add(record("a2"), limit=2)  # a finished job leaves room
        assert await store.cancel("a1") and not await store.cancel("a0")
        jobs = {r.id: r for r in await store.list(ALICE, 10)}
        assert (jobs["a0"].state, jobs["a0"].done, jobs["a0"].total, jobs["a0"].result_bytes) == ("succeeded", 2, 5, 10)
        assert jobs["a1"].state == "cancelled" and jobs["a1"].finished is not None
        await store.close()

    run(scenario())


def test_jobs_left_running_are_queued_again_a_few_times(tmp_path):
    async def crash_while_running() -> JobStore:
        store = JobStore(tmp_path, ttl=60)
        assert (await store.claim()).id == "a"
        await store.close()  # the service died: the row stays "running"

    async def setup():
        store = JobStore(tmp_path, ttl=60)
        await store.add(record("a"), limit=5)
        await store.close()

    run(setup())
    for attempt in range(1, MAX_ATTEMPTS + 1):
        run(crash_while_running())

        async def reopen():
            store = JobStore(tmp_path, ttl=60)
            requeued = await store.recover()
            job = await store.get("a")
            await store.close()
            return requeued, job

        requeued, job = run(reopen())
        if attempt < MAX_ATTEMPTS:
            assert (requeued, job.state, job.attempts) == (1, "queued", attempt)
    assert (requeued, job.state, job.attempts) == (0, "failed", MAX_ATTEMPTS)
    assert job.error["error"] == "JobInterrupted" and f"{MAX_ATTEMPTS} times" in job.error["detail"]


def test_finished_jobs_expire_and_are_swept_with_their_files(tmp_path):
    async def scenario():
        store = JobStore(tmp_path, ttl=0.3)
        for job_id in ("done", "waiting"):
            await store.add(record(job_id, created=time.time() - 10), limit=5)
        await store.claim()
        await store.finish("done", "succeeded")
        store.directory("done").mkdir()
        (store.directory("done") / "result.json").write_text("{}")
        assert (await store.get("done")).state == "succeeded"
        await asyncio.sleep(0.4)
        assert await store.get("done") is None and [r.id for r in await store.list(ALICE, 10)] == ["waiting"]
        assert store.directory("done").exists()  # until the sweep
        assert await store.sweep() == 1
        assert not store.directory("done").exists() and (await store.get("waiting")).state == "queued"
        await store.close()

    run(scenario())


def test_two_processes_worth_of_connections_share_the_file(tmp_path):
    async def scenario():
        stores = [JobStore(tmp_path, ttl=60), JobStore(tmp_path, ttl=60)]
        added = await asyncio.gather(*(stores[i % 2].add(record(f"j{i}"), limit=1000) for i in range(200)))
        claims = await asyncio.gather(*(stores[i % 2].claim() for i in range(60)))
        listed = await stores[0].list(ALICE, 1000)
        for store in stores:
            await store.close()
        return added, claims, listed

    added, claims, listed = run(scenario())
    assert all(added) and len(listed) == 200
    assert len({c.id for c in claims}) == 60  # no job claimed twice
    assert sum(r.state == "running" for r in listed) == 60
