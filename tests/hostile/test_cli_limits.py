"""The CLI on files that make usd-core hang, blow up or crash: each file is read in a
worker process, so such a file becomes its one-line error (exit 2) and every other
file is still checked, with ``--jobs``, progress and the input order kept.

The files are real: a 2 KB usdc on which ``Usd.Stage.Open`` runs for minutes while
allocating (found by fuzzing), a 100,000-deep usda that overflows usd-core's stack
(SIGSEGV), and corrupt files on which usd-core prints to stderr by itself.  Controls
show that bare usd-core really crashes and really prints on them.
"""

from __future__ import annotations

import json
import os
import pty
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from . import files as F
from .conftest import cli, limit_process
from .fuzzing import FOREVER, STRAY_CONVERTER, STRAY_MADVISE, seeds, write_case

EXIT_UNREADABLE = 2
TIMEOUT = "1"  #: --timeout of the runs that meet the never-ending open
#: --max-memory that stops the never-ending open within a second or two (it allocates
#: about 250 MB a second), where a timeout would also have to outlast the crashing
#: file's 1-2 s of parsing (more on a loaded machine).
MEMORY = "400"


@dataclass
class Files:
    folder: Path
    forever: str = "forever.usdc"
    overflow: str = "overflow.usda"
    madvise: str = "madvise.usdc"
    converter: str = "converter.usdz"
    good: tuple[str, ...] = ("sheared.usda", "clean.usda", "sheared.usdc")


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> Files:
    folder = tmp_path_factory.mktemp("limits")
    built = Files(folder)
    originals = seeds(folder / ".seeds")
    write_case(originals, FOREVER, folder / built.forever)
    write_case(originals, STRAY_MADVISE, folder / built.madvise)
    write_case(originals, STRAY_CONVERTER, folder / built.converter)
    F.stack_overflow_usda(folder / built.overflow)
    F.sheared(folder / "sheared.usda")
    F.clean(folder / "clean.usda")
    F.as_usdc(folder / "sheared.usda", folder / "sheared.usdc")
    return built


def _bare(code: str, *paths: Path) -> subprocess.CompletedProcess:
    """``code`` (given ``paths`` as arguments) in a bare Python, limited as the CLI runs are."""
    return subprocess.run([sys.executable, "-c", code, *map(str, paths)], capture_output=True, text=True, timeout=120,
                          preexec_fn=limit_process)


def _one_line(result: subprocess.CompletedProcess, command: str, file: str, reason: str) -> None:
    assert result.returncode == EXIT_UNREADABLE, (result.returncode, result.stderr)
    assert result.stderr.splitlines() == [f"usd-xform {command}: {file}: {reason}"], result.stderr


def test_a_file_usd_core_opens_forever_is_stopped_by_the_timeout(files: Files):
    started = time.monotonic()
    # one worker: beside the never-ending open (a core and 250 MB a second), a second worker's
    # start and read of the small file can outlast the 1 s limit on a loaded machine
    result = cli("check", "--jobs", "1", "--timeout", TIMEOUT, files.forever, "sheared.usda", cwd=files.folder)
    assert time.monotonic() - started < 15
    _one_line(result, "check", files.forever, f"stopped after the {TIMEOUT} s time limit")
    assert "sheared.usda: /World/Sheared: XF001 sheared-local" in result.stdout


def test_a_segfault_inside_usd_core_is_that_files_one_line_error(files: Files):
    control = _bare("import sys; from pxr import Usd; Usd.Stage.Open(sys.argv[1])", files.folder / files.overflow)
    assert control.returncode == -signal.SIGSEGV, control
    result = cli("check", files.overflow, "sheared.usda", cwd=files.folder)
    _one_line(result, "check", files.overflow,
              "the worker reading it crashed (SIGSEGV), most likely inside usd-core: the file is probably malformed")
    assert "sheared.usda: /World/Sheared: XF001 sheared-local" in result.stdout


def test_a_memory_blow_up_stops_at_max_memory(files: Files):
    """The never-ending open allocates about 250 MB a second: under --max-memory 400 it
    fails within a second or two, long before the timeout."""
    started = time.monotonic()
    result = cli("check", "--max-memory", MEMORY, "--timeout", "60", files.forever, cwd=files.folder)
    assert time.monotonic() - started < 30
    _one_line(result, "check", files.forever, f"ran out of memory while reading it (the {MEMORY} MB limit per file)")


def test_stray_usd_core_output_is_not_printed(files: Files):
    """usd-core prints on these files by itself (controls, in a bare process); the CLI
    prints only its own line per file, also with the limits off (files are still read
    in a worker)."""
    code = "import sys; from usd_xform.check import check_file; [check_file(f) for f in sys.argv[1:]]"
    control = _bare(code, files.folder / files.madvise, files.folder / files.converter).stderr
    assert "failed call to posix_madvise" in control and "No to_python (by-value) converter" in control, control
    result = cli("check", "--timeout", "0", "--max-memory", "0", files.madvise, files.converter, cwd=files.folder)
    assert result.returncode == EXIT_UNREADABLE
    lines = result.stderr.splitlines()
    assert [line.split(": ")[1] for line in lines] == [files.madvise, files.converter], result.stderr
    assert all(line.startswith("usd-xform check: ") for line in lines), result.stderr


def _check_on_a_terminal(folder: Path, *args: str) -> tuple[int, dict, str]:
    """``check --format json ARGS`` with stderr on a pseudo-terminal (progress drawn):
    exit status, report, and everything written to the terminal."""
    master, slave = pty.openpty()
    report = folder / ".report.json"
    with open(report, "w") as out:
        process = subprocess.Popen([sys.executable, "-m", "usd_xform", "check", "--format", "json", *args],
                                   cwd=folder, stdout=out, stderr=slave, preexec_fn=limit_process)
    os.close(slave)
    shown = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:
            break
        if not chunk:
            break
        shown += chunk
    process.wait(120)
    os.close(master)
    return process.returncode, json.loads(report.read_text()), shown.decode()


def test_good_and_bad_files_with_jobs_2(files: Files):
    """A blow-up, a segfault, stray output and good files, two at a time: the good
    files' reports are those of a check of them alone, in the input order; each bad
    file has its one line; the progress counts every file."""
    from usd_xform.check import check_paths

    order = [files.good[0], files.forever, files.good[1], files.overflow, files.madvise, files.good[2], files.converter]
    status, report, shown = _check_on_a_terminal(files.folder, "--jobs", "2", "--max-memory", MEMORY, *order)
    assert status == EXIT_UNREADABLE

    alone = check_paths([files.folder / name for name in files.good])  # in this process, one by one
    expected = [{**f.model_dump(mode="json"), "file": Path(f.file).name,
                 "layer": f.layer and Path(f.layer).name} for f in alone.findings]
    found = [{**f, "layer": f["layer"] and Path(f["layer"]).name} for f in report["findings"]]
    assert found == expected and expected
    assert report["summary"]["files"] == len(order)
    bad = [files.forever, files.overflow, files.madvise, files.converter]
    assert [e["file"] for e in report["summary"]["errors"]] == bad  # input order

    progress = shown.split("\r\x1b[K")[1:]
    assert len(progress) == len(order)
    last, *errors = progress[-1].splitlines()
    assert last.startswith(f"[{len(order)}/{len(order)}] ")
    assert [line.split(": ")[1] for line in errors] == bad
    assert f"ran out of memory while reading it (the {MEMORY} MB limit per file)" in errors[0], errors
    assert "crashed (SIGSEGV)" in errors[1], errors
    assert all(line.startswith("usd-xform check: ") for line in errors), errors


def test_bad_limits_are_usage_errors(files: Files):
    from argparse import Namespace

    from usd_xform.cli._limits import limits_from
    from usd_xform.errors import UsageError
    from usd_xform.isolation import Limits

    for timeout, memory, message in [(-1, None, "--timeout must be >= 0 seconds, got -1"),
                                     (None, -5, "--max-memory must be >= 0 MB, got -5"),
                                     (None, 20, "--max-memory 20 MB is too little: the tool itself takes about")]:
        with pytest.raises(UsageError, match=f"^{message}"):
            limits_from(Namespace(timeout=timeout, max_memory=memory))
    assert limits_from(Namespace(timeout=0, max_memory=0)) == Limits(None, None)
    assert limits_from(Namespace(timeout=2.5, max_memory=900)) == Limits(2.5, 900)
    result = cli("check", "--max-memory", "20", "clean.usda", cwd=files.folder)
    assert result.returncode == EXIT_UNREADABLE
    [line] = result.stderr.splitlines()
    assert line.startswith("usd-xform check: --max-memory 20 MB is too little"), line


def test_single_file_commands_read_in_a_worker(files: Files, tmp_path):
    """decompose under --timeout; rewrite on the crashing file (which dies with its work
    file beside the output): one line, exit 2, and nothing left in the output folder."""
    result = cli("decompose", "--timeout", TIMEOUT, files.forever, cwd=files.folder)
    _one_line(result, "decompose", files.forever, f"stopped after the {TIMEOUT} s time limit")
    targets = files.folder / ".targets.json"
    targets.write_text(json.dumps({"targets": [{"prim": "/N0", "world": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}]}))
    result = cli("rewrite", files.overflow, "--targets", str(targets), "-o", str(tmp_path / "placed.usda"), cwd=files.folder)
    _one_line(result, "rewrite", files.overflow,
              "the worker reading it crashed (SIGSEGV), most likely inside usd-core: the file is probably malformed")
    assert list(tmp_path.iterdir()) == []


def test_fix_in_place_on_a_crashing_file_changes_nothing(files: Files, tmp_path):
    """The worker dies with the input's work copy beside it: the copy is removed, the
    input is byte-identical, and the good file is still fixed."""
    import shutil

    crashing = shutil.copyfile(files.folder / files.overflow, tmp_path / files.overflow)
    fixable = tmp_path / "fixable.usda"
    fixable.write_bytes(seeds(files.folder / ".seeds")["seed.usda"])  # a non-unit orient, a dangling op
    before = crashing.read_bytes()
    result = cli("check", "--fix", "--in-place", "--jobs", "2", crashing.name, fixable.name, cwd=tmp_path)
    assert result.returncode == EXIT_UNREADABLE, result.stderr
    lines = result.stderr.splitlines()
    assert lines[0].startswith(f"usd-xform check: {files.overflow}: the worker reading it crashed (SIGSEGV)"), lines
    assert lines[1].startswith("usd-xform check: fixed ") and "fixable.usda" in lines[1], lines
    assert crashing.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([files.overflow, "fixable.usda"])


def test_check_paths_isolated_in_the_library(files: Files):
    """``check_paths(limits=...)``: the failing files' errors, the others' findings, in order."""
    from usd_xform.check import check_paths
    from usd_xform.isolation import Limits

    names = [files.overflow, files.good[0], files.good[1]]
    report = check_paths([files.folder / n for n in names], limits=Limits(memory_mb=2048), jobs=2)
    assert [Path(r.file).name for r in report.files] == names
    overflow, sheared, clean = report.files
    assert overflow.error.startswith("the worker reading it crashed (SIGSEGV)") and not overflow.findings
    assert sheared.error is None and [f.rule for f in sheared.findings if f.severity == "error"] == ["sheared-local"]
    assert clean.error is None and clean.findings == []
