"""Reads split over forked processes: the same results as in one process, whatever
happens to a child."""

from __future__ import annotations

import os
import signal
import sys
import time

import numpy as np
import pytest
from pxr import Usd

from usd_xform.read import forked, open_stage, read_stage

from .stages import assert_close, gf_locals, gf_worlds, random_hierarchy

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads are forked on Linux only")


@pytest.fixture
def small_ranges(monkeypatch):
    """Fork for ranges of 50 rows, so that small test stages are split."""
    monkeypatch.setattr(forked, "MIN_ROWS_PER_JOB", 50)


def test_usable_jobs():
    assert forked.usable_jobs(1, 10**6) == 1
    assert forked.usable_jobs(4, 10**6) == 4
    assert forked.usable_jobs(4, 3 * forked.MIN_ROWS_PER_JOB) == 3
    assert forked.usable_jobs(8, 10) == 1


def test_ranges_cover_the_rows_in_order_and_run_in_children(small_ranges):
    here = os.getpid()
    parts = forked.map_ranges(lambda start, stop: (start, stop, os.getpid()), 230, jobs=3)
    assert [(start, stop) for start, stop, _ in parts] == [(0, 76), (76, 153), (153, 230)]
    assert parts[0][2] == here and len({pid for _, _, pid in parts} - {here}) == 2


def test_split_ranges_as_given_run_in_children():
    here = os.getpid()
    parts = forked.map_split(lambda start, stop: (start, stop, os.getpid()), [0, 5, 6, 40])
    assert [(start, stop) for start, stop, _ in parts] == [(0, 5), (5, 6), (6, 40)]
    assert parts[0][2] == here and len({pid for _, _, pid in parts} - {here}) == 2
    assert forked.map_split(lambda start, stop: (start, stop, os.getpid()), [0, 7]) == [(0, 7, here)]


def test_a_split_child_slower_than_this_process_is_waited_for(monkeypatch):
    """``stuck=False``: a child is not stopped for taking longer than this process."""
    monkeypatch.setattr(forked, "STUCK_SECONDS", 0.2)
    here = os.getpid()

    def read(start, stop):
        if os.getpid() != here:
            time.sleep(1.0)
        return start, os.getpid()

    assert forked.map_split(read, [0, 1, 2])[1][1] == here  # taken for stuck: read again here
    assert forked.map_split(read, [0, 1, 2], stuck=False)[1][1] != here


@pytest.mark.parametrize("how", ["raise", "exit", "kill"])
def test_a_failing_child_has_its_range_read_here(small_ranges, how):
    here = os.getpid()

    def read(start, stop):
        if os.getpid() != here and start > 0:
            if how == "raise":
                raise RuntimeError("child failure")
            if how == "exit":
                os._exit(3)
            os.kill(os.getpid(), signal.SIGKILL)
        return list(range(start, stop)), os.getpid()

    parts = forked.map_ranges(read, 200, jobs=2)
    assert [row for rows, _ in parts for row in rows] == list(range(200))
    assert {pid for _, pid in parts} == {here}


def test_an_error_here_stops_the_children(small_ranges):
    here = os.getpid()

    def read(start, stop):
        if os.getpid() == here:
            raise ValueError("failure in this process")
        return start

    before = _children()
    with pytest.raises(ValueError):
        forked.map_ranges(read, 200, jobs=2)
    assert _children() <= before  # every child was stopped and waited for


def _children() -> set[int]:
    """This process's live (or unreaped) children, from /proc."""
    found: set[int] = set()
    for task in os.listdir("/proc/self/task"):
        with open(f"/proc/self/task/{task}/children") as listed:
            found.update(int(pid) for pid in listed.read().split())
    return found


def _stage(tmp_path, count: int = 400) -> Usd.Stage:
    stage = Usd.Stage.CreateNew(str(tmp_path / "many.usdc"))
    random_hierarchy(stage, np.random.default_rng(7), count)
    stage.Save()
    return open_stage(tmp_path / "many.usdc")


@pytest.mark.parametrize("samples", [False, True])
def test_read_stage_with_jobs_equals_one_process_and_usd_core(small_ranges, tmp_path, samples):
    stage = _stage(tmp_path)
    one, split = read_stage(stage), read_stage(stage, jobs=3, samples=samples)
    assert split.paths == one.paths
    np.testing.assert_array_equal(split.parent_index, one.parent_index)
    np.testing.assert_array_equal(split.resets, one.resets)
    np.testing.assert_array_equal(split.local(), one.local())
    np.testing.assert_array_equal(split.animated, one.animated)
    np.testing.assert_array_equal(split.times, one.times)
    np.testing.assert_array_equal(split.default_authored, one.default_authored)
    assert all(np.array_equal(a, b) for a, b in zip(split.sample_times, one.sample_times, strict=True))
    assert len(split.animated) > 0
    for time in (None, *split.times[:3].tolist()):
        assert_close(split.local(time), gf_locals(split.prims, time), what=f"local at {time}")
        assert_close(split.world(time), gf_worlds(split.prims, time), what=f"world at {time}")


def test_a_stuck_child_is_stopped_and_its_range_read_here(small_ranges, monkeypatch):
    monkeypatch.setattr(forked, "STUCK_SECONDS", 1.0)
    here = os.getpid()

    def read(start, stop):
        if os.getpid() != here:
            signal.pause()  # never returns
        return start, stop

    started = time.monotonic()
    assert forked.map_ranges(read, 200, jobs=2) == [(0, 100), (100, 200)]
    assert time.monotonic() - started < 30
