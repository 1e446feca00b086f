"""``check --scheduler`` and :mod:`usd_xform.cluster` on a real Dask cluster.

One 2-worker :class:`distributed.LocalCluster` (process workers, one thread each) is
started for the module; the CLI runs in subprocesses and reaches it by its tcp
address.  The scanned tree holds 300 generated files: clean and defective ones in
every encoding, malformed ones, and hostile ones (a 100,000-deep usda that crashes
usd-core, a usda whose sublayer is a named pipe, on which usd-core's open blocks
forever until --timeout stops it).  A scan on
the cluster must give byte for byte the JSON of a local run; a Dask worker killed
mid-scan (SIGKILL) must lose and fail no file; a job that keeps killing its Dask
workers must fail alone.
"""

from __future__ import annotations

import json
import os
import pty
import resource
import signal
import socket
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")

import dask  # noqa: E402  (after the importorskip)

from hostile import files as F  # noqa: E402
from hostile.conftest import STACK_MB, cli, limit_process  # noqa: E402
from usd_xform.check import CheckOptions, FixOptions, check_paths  # noqa: E402
from usd_xform.cluster import batches, connect, map_isolated  # noqa: E402
from usd_xform.isolation import Limits  # noqa: E402

from . import jobs  # noqa: E402

#: --timeout of the scans: stops the blocked open, far above what any other file takes
#: (the 100,000-deep usda: 1-2 s, 10 on a loaded machine).
TIMEOUT = "30"
#: Worker deaths the module's scheduler tolerates per task before KilledWorker (default 3).
ALLOWED_FAILURES = 1
FILES = 300


@pytest.fixture(scope="module")
def cluster():
    """A 2-worker LocalCluster under the stack size the CLI runs get (so the deep usda
    overflows usd-core's stack on the workers too) and a scheduler that gives a task up
    after ALLOWED_FAILURES + 1 worker deaths."""
    soft, hard = resource.getrlimit(resource.RLIMIT_STACK)
    wanted = STACK_MB << 20 if hard == resource.RLIM_INFINITY else min(STACK_MB << 20, hard)
    resource.setrlimit(resource.RLIMIT_STACK, (wanted, hard))
    try:
        with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}):
            client = connect("local:2")
    finally:
        resource.setrlimit(resource.RLIMIT_STACK, (soft, hard))
    with client:
        yield client


def blocking_sublayer(path: Path) -> Path:
    """A usda whose sublayer is a named pipe (in a hidden folder beside it, which a scan
    skips) that nobody writes: opening the stage blocks for ever, using no CPU."""
    pipes = path.parent / ".pipes"
    pipes.mkdir()
    os.mkfifo(pipes / "pipe.usda")
    path.write_text("#usda 1.0\n(\n    subLayers = [@./.pipes/pipe.usda@]\n)\n")
    return path


def _tree(folder: Path) -> Path:
    """FILES files: clean, defective (usda, usdc, usdz, NaN floods, deep), every
    malformed kind twice, odd names, two usd-core crashers and one open that never ends."""
    folder.mkdir()
    for i in range(119):
        F.clean(folder / f"clean-{i:03}.usda")
    for i in range(100):
        F.sheared(folder / f"sheared-{i:03}.usda")
    for i in range(30):
        F.as_usdc(folder / f"sheared-{i:03}.usda", folder / f"crate-{i:03}.usdc")
    for i in range(10):
        F.as_usdz(folder / f"crate-{i:03}.usdc", folder / f"package-{i:03}.usdz")
    for i in range(5):
        F.nan_flood_usdc(folder / f"nan-flood-{i}.usdc", prims=50, samples=3)
    for i in range(2):
        F.deep_usda(folder / f"deep-{i}.usda", depth=2000)
    malformed = folder / "malformed"
    malformed.mkdir()
    for copy in range(2):
        for item in F.MALFORMED:
            item.build(malformed / f"{copy}-{item.name}")
    for name in F.ODD_NAMES[:3]:
        F.sheared(folder / name)
    for i in range(2):
        F.stack_overflow_usda(folder / f"overflow-{i}.usda")
    blocking_sublayer(folder / "blocked.usda")
    count = sum(len(names) for root, _, names in os.walk(folder) if ".pipes" not in root)
    assert count == FILES, count
    return folder


@pytest.fixture(scope="module")
def tree(tmp_path_factory) -> Path:
    return _tree(tmp_path_factory.mktemp("scan") / "library")


@dataclass
class Scan:
    status: int
    stdout: str
    stderr: str  #: with the progress line, when stderr was a terminal


def _start(args: list[str], folder: Path, name: str) -> Callable[[], Scan]:
    """Start ``usd-xform check ARGS`` in ``folder``; the function returned waits for its end."""
    out, err = (folder.parent / f"{name}.{kind}" for kind in ("out", "err"))
    with open(out, "w") as stdout, open(err, "w") as stderr:
        process = subprocess.Popen([sys.executable, "-m", "usd_xform", "check", *args], cwd=folder, stdout=stdout,
                                   stderr=stderr, preexec_fn=limit_process)
    return lambda: Scan(process.wait(300), out.read_text(), err.read_text())


def _on_a_terminal_killing_a_worker(client, args: list[str], folder: Path, after: int) -> tuple[Scan, int]:
    """``usd-xform check ARGS`` with stderr on a pseudo-terminal; once the progress line
    reaches ``after`` files, SIGKILL a Dask worker process that is not running the batch
    of the blocked open (which would then start its wait again elsewhere).  The scan and
    the pid killed."""
    out = folder.parent / "killed.out"
    master, slave = pty.openpty()
    with open(out, "w") as stdout:
        process = subprocess.Popen([sys.executable, "-m", "usd_xform", "check", *args], cwd=folder, stdout=stdout,
                                   stderr=slave, preexec_fn=limit_process)
    os.close(slave)
    shown, victim = b"", None
    while chunk := _read(master):
        shown += chunk
        if victim is None and f"[{after}/".encode() in shown:
            pids = client.run(os.getpid)
            busy = {worker for worker, keys in client.processing().items() if any(k.endswith("-0") for k in keys)}
            victim = next(pid for worker, pid in sorted(pids.items()) if worker not in busy)
            os.kill(victim, signal.SIGKILL)
    os.close(master)
    assert victim is not None, shown.decode()[-300:]
    return Scan(process.wait(300), out.read_text(), shown.decode()), victim


def _read(fd: int) -> bytes:
    try:
        return os.read(fd, 65536)
    except OSError:  # the terminal closed
        return b""


@dataclass
class Scans:
    local: Scan
    cluster: Scan
    killed: Scan
    victim: int  #: pid of the Dask worker killed during ``killed``


@pytest.fixture(scope="module")
def scans(cluster, tree: Path) -> Scans:
    """Three scans of the tree at once (so that their blocked opens wait together): here
    with two isolated workers, on the cluster, and on the cluster with a Dask worker
    killed once 30 results are back."""
    args = [".", "--format", "json", "--timeout", TIMEOUT, "--no-cache"]  # each scan checks every file itself
    on_cluster = [*args, "--scheduler", cluster.scheduler.address]
    local = _start([*args, "--jobs", "2"], tree, "local")
    plain = _start(on_cluster, tree, "cluster")
    killed, victim = _on_a_terminal_killing_a_worker(cluster, on_cluster, tree, after=30)
    return Scans(local(), plain(), killed, victim)


def _errors(report: dict) -> dict[str, str]:
    return {error["file"]: error["message"] for error in report["summary"]["errors"]}


def test_the_local_report_holds_every_kind_of_file(scans: Scans):
    """Control: the tree really has findings, malformed files, a crash and a timeout."""
    assert scans.local.status == 2, scans.local.stderr  # unreadable files
    report = json.loads(scans.local.stdout)
    assert report["summary"]["files"] == FILES
    errors = _errors(report)
    assert errors["./blocked.usda"] == f"stopped after the {TIMEOUT} s time limit"
    assert "crashed (SIGSEGV)" in errors["./overflow-0.usda"]
    assert sum("/malformed/" in file for file in errors) == 2 * len(F.MALFORMED)
    assert any(f["code"] == "XF001" and f["file"].endswith(".usdz") for f in report["findings"])
    assert any(f["code"] == "XF005" for f in report["findings"])
    assert len(scans.local.stderr.splitlines()) == len(errors)


def test_a_scan_on_the_cluster_gives_the_local_report(scans: Scans):
    """Byte-identical JSON, the same exit status and the same error lines."""
    assert scans.cluster.status == scans.local.status
    assert scans.cluster.stdout == scans.local.stdout
    assert scans.cluster.stderr == scans.local.stderr


def test_killing_a_dask_worker_mid_scan_loses_no_file(cluster, scans: Scans):
    """The scan goes on after the SIGKILL and its report is the local one: no file lost,
    none failed by the kill; the progress line counted every file."""
    assert scans.victim not in cluster.run(os.getpid).values()
    assert scans.killed.status == scans.local.status
    assert scans.killed.stdout == scans.local.stdout
    assert f"[{FILES}/{FILES}]" in scans.killed.stderr and "[1/300]" in scans.killed.stderr
    lines = [line for line in scans.killed.stderr.splitlines() if line.startswith("usd-xform check: ")]
    assert lines == scans.local.stderr.splitlines()


def test_the_environment_names_the_scheduler_and_the_flags_win(cluster, tree: Path):
    files = ["sheared-000.usda", "clean-000.usda", "crate-000.usdc"]
    env = {**os.environ, "USD_XFORM_SCHEDULER": cluster.scheduler.address}
    on_cluster = subprocess.run([sys.executable, "-m", "usd_xform", "check", "--format", "json", *files], cwd=tree,
                                env=env, capture_output=True, text=True, timeout=120)
    local = cli("check", "--format", "json", *files, cwd=tree)
    assert on_cluster.returncode == local.returncode == 1, on_cluster.stderr
    assert on_cluster.stdout == local.stdout
    # an explicit --jobs runs here: the scheduler named by the environment is not even reached
    env["USD_XFORM_SCHEDULER"] = "tcp://127.0.0.1:9"
    explicit = subprocess.run([sys.executable, "-m", "usd_xform", "check", "--format", "json", "--jobs", "1", *files],
                              cwd=tree, env=env, capture_output=True, text=True, timeout=120)
    assert explicit.stdout == local.stdout, explicit.stderr
    both = cli("check", "--jobs", "2", "--scheduler", cluster.scheduler.address, *files, cwd=tree)
    assert both.returncode == 2
    assert both.stderr.splitlines() == ["usd-xform check: --jobs and --scheduler do not go together: on a cluster "
                                        "the Dask workers' threads decide how many files run at once"]


def test_a_job_that_keeps_killing_its_dask_workers_fails_alone(cluster):
    """Innocent jobs batched with it, then run beside it, all succeed; it fails with
    the number of workers it took down; a job that crashes its isolated worker fails
    alone without taking the Dask worker down."""
    work = [("ok", i) for i in range(40)]
    work[7] = ("kill-dask-worker", 7)
    work[20] = ("crash", 20)
    work[33] = ("hang", 33)
    results = dict(map_isolated(cluster, jobs.run, work, Limits(timeout=10)))
    assert sorted(results) == list(range(40))
    killer = results.pop(7)
    assert killer.error is not None and killer.error.startswith(f"its Dask worker died {ALLOWED_FAILURES + 1} times "
                                                                "while running it (the last one was tcp://"), killer
    assert results.pop(20).error.startswith("the worker reading it crashed (SIGABRT)")
    assert results.pop(33).error == "stopped after the 10 s time limit"
    assert {i: o.value for i, o in results.items()} == {i: 2 * i for i in results}
    cluster.wait_for_workers(1, timeout=120)  # (the nannies restart the killed ones, in their own time)
    before = cluster.run(os.getpid)
    assert [o.error for _, o in map_isolated(cluster, jobs.run, [("crash", 0)] * 3)] == [
        "the worker reading it crashed (SIGABRT), most likely inside usd-core: the file is probably malformed"] * 3
    after = cluster.run(os.getpid)
    assert {worker: after.get(worker) for worker in before} == before  # every Dask worker lived on


def test_jobs_run_in_the_clients_directory_in_an_isolated_process(cluster, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    workers = set(cluster.run(os.getpid).values())
    [(_, outcome)] = map_isolated(cluster, jobs.where, [()])
    pid, directory = outcome.value
    assert directory == str(tmp_path)
    assert pid not in workers and pid != os.getpid()


def test_fixes_on_the_cluster_write_what_a_local_run_writes(cluster, tmp_path):
    """``--fix --unsafe-fixes --in-place`` over copies of the same files: the same report
    and the same bytes written, here and on the cluster."""
    folders = []
    for name in ("here", "there"):
        folder = tmp_path / name
        folder.mkdir()
        for i in range(6):
            F.sheared(folder / f"sheared-{i}.usda")
        F.clean(folder / "clean.usda")
        F.truncated_usdc(folder / "truncated.usdc")
        folders.append(folder)
    fix = ("check", ".", "--format", "json", "--fix", "--unsafe-fixes", "--in-place")
    here = cli(*fix, "--jobs", "2", cwd=folders[0])
    there = cli(*fix, "--scheduler", cluster.scheduler.address, cwd=folders[1])
    assert there.returncode == here.returncode == 2, there.stderr
    assert there.stdout == here.stdout
    assert json.loads(there.stdout)["summary"]["fixed"] == 6
    assert F.digests(folders[0]) == F.digests(folders[1])  # fixed files alike, no temporaries left


def test_local_n_starts_and_closes_its_own_cluster(tree: Path):
    files = ["sheared-000.usda", "clean-000.usda", "crate-000.usdc", "package-000.usdz", "malformed/0-empty.usda"]
    local = cli("check", "--format", "json", *files, cwd=tree)
    result = cli("check", "--format", "json", "--scheduler", "local:2", *files, cwd=tree, timeout=120)
    assert result.returncode == local.returncode == 2
    assert result.stdout == local.stdout
    assert result.stderr == local.stderr  # no log line of the cluster


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.mark.parametrize("address, message", [
    ("localhost:8786", "'localhost:8786' is not a Dask scheduler address: give tcp://HOST:PORT (a running "
                       "`dask scheduler`) or local:N (N worker processes on this machine)"),
    ("tcp://", "'tcp://' is not a Dask scheduler address: give tcp://HOST:PORT (a running `dask scheduler`) "
               "or local:N (N worker processes on this machine)"),
    ("local:0", "'local:0': a local cluster needs at least 1 worker"),
])
def test_a_malformed_address_is_one_line(tree: Path, address: str, message: str):
    result = cli("check", "clean-000.usda", "--scheduler", address, cwd=tree)
    assert result.returncode == 2
    assert result.stderr.splitlines() == [f"usd-xform check: {message}"]


def test_an_unreachable_scheduler_is_one_line_after_the_timeout(tree: Path):
    address = f"tcp://127.0.0.1:{_free_port()}"
    env = {**os.environ, "USD_XFORM_SCHEDULER_TIMEOUT": "1.5"}
    result = subprocess.run([sys.executable, "-m", "usd_xform", "check", "clean-000.usda", "--scheduler", address],
                            cwd=tree, env=env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    [line] = result.stderr.splitlines()
    assert line.startswith(f"usd-xform check: cannot reach the Dask scheduler at {address} within 1.5 s ("), line


def test_without_distributed_the_message_names_the_extra(tree: Path):
    """A Python in which ``import distributed`` fails (blocked before the CLI starts)."""
    code = ("import sys; sys.modules['distributed'] = None; from usd_xform.cli import main; "
            "sys.exit(main(sys.argv[1:]))")
    result = subprocess.run([sys.executable, "-c", code, "check", "clean-000.usda", "--scheduler", "local:1"],
                            cwd=tree, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    [line] = result.stderr.splitlines()
    assert line.startswith("usd-xform check: a Dask scheduler needs the distributed package ("), line
    assert line.endswith("install usd-xform[dask] (pip install 'usd-xform[dask]')"), line
    local = subprocess.run([sys.executable, "-c", code, "check", "clean-000.usda"], cwd=tree, capture_output=True,
                           text=True, timeout=60)
    assert local.returncode == 0, local.stderr  # the local pool does not need it


def test_batches_are_consecutive_and_bounded_by_count_and_bytes():
    assert batches([1.0] * 10, threads=1) == [[0, 1, 2], [3, 4, 5], [6, 7, 8], [9]]  # 4 tasks per thread
    many = batches([1.0] * 1000, threads=2)
    assert all(len(b) == 32 for b in many[:-1]) and sum(many, []) == list(range(1000))
    heavy = batches([40e6, 40e6, 10e6, 100e6, 1.0], threads=1, most=32, budget=64e6)
    assert heavy == [[0], [1, 2], [3], [4]]
    assert batches([], threads=4) == []


def test_map_isolated_without_jobs_yields_nothing(cluster):
    assert list(map_isolated(cluster, jobs.run, [])) == []


def test_a_fix_and_check_paths_keep_the_input_order_on_the_cluster(cluster, tmp_path):
    """Library use (the service's way in): absolute paths, results in input order."""
    files = [F.sheared(tmp_path / f"s{i}.usda") if i % 3 else F.clean(tmp_path / f"c{i}.usda") for i in range(12)]
    shuffled = files[5:] + files[:5]
    report = check_paths(shuffled, client=cluster)
    assert [r.file for r in report.files] == [str(f) for f in shuffled]
    assert report == check_paths(shuffled, jobs=2)
    out = tmp_path / "fixed.usda"
    fixed = check_paths([files[1]], fix=FixOptions(mode="output", output=str(out), unsafe=True), client=cluster)
    assert fixed.files[0].output == str(out) and fixed.files[0].fixed and out.exists()
