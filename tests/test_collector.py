"""``usd_xform.collector.collection_paused``, and the isolated workers' use of it: a
job runs with the cyclic collector paused, what the worker inherited is frozen, and the
cycles a job made are collected once its answer is sent."""

from __future__ import annotations

import gc
import threading
import weakref

from usd_xform.collector import collection_paused
from usd_xform.isolation import IsolatedPool

_made: list[weakref.ref] = []


class _Node:
    def __init__(self) -> None:
        self.me = self  # a reference cycle: only the cyclic collector frees it


def make_cycle() -> bool:
    """A job: leave a cycle behind; whether the collector was paused meanwhile."""
    _made.append(weakref.ref(_Node()))
    return gc.isenabled()


def cycles_alive() -> tuple[int, bool, bool]:
    """A job: how many cycles made by earlier jobs of this worker are still alive,
    whether the collector runs between jobs and whether inherited objects are frozen."""
    return sum(ref() is not None for ref in _made), gc.isenabled(), gc.get_freeze_count() > 0


def test_pauses_nest_and_the_collector_comes_back():
    assert gc.isenabled()
    with collection_paused():
        assert not gc.isenabled()
        with collection_paused():
            assert not gc.isenabled()
        assert not gc.isenabled()  # the inner pause ended, the outer one holds
    assert gc.isenabled()


def test_a_collector_the_caller_disabled_stays_disabled():
    gc.disable()
    try:
        with collection_paused():
            assert not gc.isenabled()
        assert not gc.isenabled()
    finally:
        gc.enable()


def test_the_collector_comes_back_after_an_exception():
    try:
        with collection_paused():
            raise KeyError("x")
    except KeyError:
        pass
    assert gc.isenabled()


def test_pauses_in_threads_hold_until_the_last_one_ends():
    inside, leave = threading.Barrier(3), threading.Event()
    states = []

    def pause():
        with collection_paused():
            inside.wait()
            leave.wait()
            states.append(gc.isenabled())

    threads = [threading.Thread(target=pause) for _ in range(2)]
    for thread in threads:
        thread.start()
    inside.wait()
    assert not gc.isenabled()
    leave.set()
    for thread in threads:
        thread.join()
    assert states == [False, False] and gc.isenabled()


def test_a_worker_job_runs_paused_and_its_cycles_are_collected_after_it():
    with IsolatedPool(1) as pool:
        paused = [outcome.value for _, outcome in pool.imap(make_cycle, [(), ()])]
        [(_, after)] = pool.imap(cycles_alive, [()])
    assert paused == [False, False]  # both jobs ran with the collector paused
    alive, enabled, frozen = after.value
    assert alive == 0  # the cycles of the two jobs were collected between jobs
    assert not enabled  # (this job is paused too)
    assert frozen
    assert gc.isenabled()  # nothing changed here


def test_the_cli_imports_its_subcommand_with_the_collector_paused(monkeypatch, capsys):
    import usd_xform.cli as cli

    seen, real = [], cli.build_parser

    def spy(command=None):
        seen.append(gc.isenabled())
        return real(command)

    monkeypatch.setattr(cli, "build_parser", spy)
    assert cli.main(["rules"]) == 0
    assert "sheared-local" in capsys.readouterr().out
    assert seen == [False] and gc.isenabled()
