"""``usd_xform.isolation`` itself: what travels back from a worker, when a worker is
reused and when it is replaced, and the leftovers of a killed writer.  (The hostile
files themselves, through the CLI: test_cli_limits.)"""

from __future__ import annotations

import os
import time

import pytest

from usd_xform.errors import InputError
from usd_xform.isolation import IsolatedPool, Leftovers, Limits, own_memory_mb, run_isolated
from usd_xform.read import open_stage


def test_values_and_user_errors_come_back_as_they_are(tmp_path):
    assert run_isolated(divmod, (7, 2), None, "x") == (3, 1)
    with pytest.raises(InputError, match="missing.usda: no such file") as info:
        run_isolated(open_stage, (str(tmp_path / "missing.usda"),), None, "x")
    assert info.value.__cause__ is None


def test_a_bug_keeps_the_workers_traceback():
    with pytest.raises(ValueError, match="invalid literal") as info:
        run_isolated(int, ("not a number",), None, "x")
    assert "In the worker process" in str(info.value.__cause__) and "Traceback" in str(info.value.__cause__)


def test_workers_are_reused_and_replaced_after_a_timeout():
    with IsolatedPool(1, Limits(timeout=0.5)) as pool:
        first = dict(pool.imap(os.getpid, [(), ()]))
        started = time.monotonic()
        [(_, stopped)] = pool.imap(time.sleep, [(30,)])
        assert time.monotonic() - started < 5
        [(_, after)] = pool.imap(os.getpid, [()])
    assert first[0].value == first[1].value != os.getpid()
    assert stopped.error == "stopped after the 0.5 s time limit"
    assert after.value not in (first[0].value, None)


def test_memory_limit_is_a_one_line_error_and_a_new_worker():
    limit = own_memory_mb() + 256
    with IsolatedPool(1, Limits(memory_mb=limit)) as pool:
        [(_, before)] = pool.imap(os.getpid, [()])
        [(_, blown)] = pool.imap(bytearray, [(4 << 30,)])  # 4 GiB
        [(_, after)] = pool.imap(os.getpid, [()])
    assert blown.error == f"ran out of memory (the {limit} MB limit per file)"
    assert after.value != before.value


def test_results_carry_their_index_whatever_order_they_finish_in():
    with IsolatedPool(2) as pool:  # the first job outlasts the other worker's start even on a loaded machine
        done = [i for i, _ in pool.imap(time.sleep, [(2.0,), (0.0,), (0.0,), (0.0,)])]
    assert done[0] != 0 and sorted(done) == [0, 1, 2, 3]


def test_the_job_waiting_behind_a_crash_or_timeout_runs_elsewhere(tmp_path):
    """Each worker holds the next job while it runs one: when it is killed, that job
    is given to another worker, and every job gets its own outcome."""
    with IsolatedPool(1, Limits(timeout=0.5)) as pool:
        done = dict(pool.imap(time.sleep, [(30,), (0.0,), (30,), (0.0,)]))
    assert [done[i].error for i in range(4)] == ["stopped after the 0.5 s time limit", None] * 2


def test_leftovers_are_only_the_new_hidden_files_beside_the_destination(tmp_path):
    destination = tmp_path / "out.usda"
    (tmp_path / ".out.old.usda").write_text("kept: there before")
    leftovers = Leftovers([destination])
    (tmp_path / ".out.k3j2.usda").write_text("work file of a killed writer")
    (tmp_path / ".out.pkg").mkdir()
    (tmp_path / ".other.x.usda").write_text("another destination's")
    leftovers.remove(destination)
    assert sorted(p.name for p in tmp_path.iterdir()) == [".other.x.usda", ".out.old.usda"]
