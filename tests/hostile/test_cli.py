"""``usd-xform check`` on hostile files, as a user runs it (real subprocesses).

Malformed files: exit 2 and one stderr line ``usd-xform check: FILE: REASON``, no
traceback.  Valid but hostile files (NaN floods, 10,000-deep nesting, odd names, an
unaligned usdz, ten million joints): the right findings (or, past the memory given to
the process, one line saying so), no stray diagnostics.  The inputs stay byte-identical.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from . import files as F
from .conftest import Tree, cli, input_digests

EXIT_UNREADABLE = 2


def _errors(report: dict) -> list[tuple[str, str]]:
    """(file, rule) of the error-severity findings of a JSON report."""
    return [(f["file"], f["rule"]) for f in report["findings"] if f["severity"] == "error"]


def _assert_one_line_error(result: subprocess.CompletedProcess, shown: str, reason: str) -> None:
    assert result.returncode == EXIT_UNREADABLE, result
    assert "Traceback" not in result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    prefix = f"usd-xform check: {shown}: "
    assert lines[0].startswith(prefix), lines[0]
    assert re.search(reason, lines[0][len(prefix):], re.I), lines[0]


def test_each_malformed_file_gives_a_one_line_reason(tree: Tree):
    """In process: ``check_file`` never raises; its reason is one line naming the problem."""
    from usd_xform.check import check_file

    for item in F.MALFORMED:
        report = check_file(tree.assets / item.name)
        assert report.error is not None and "\n" not in report.error, item.name
        assert re.search(item.reason, report.error, re.I), (item.name, report.error)
        assert "Traceback" not in report.error and "pxrInternal" not in report.error


def test_malformed_files_among_good_ones_in_parallel(tree: Tree):
    """Exit 2; with --jobs, every bad file is named once on stderr with its reason, and
    the good ones are still checked."""
    names = [f"assets/{m.name}" for m in F.MALFORMED] + ["assets/sheared.usda", "assets/clean.usda"]
    result = cli("check", "--jobs", "2", "--format", "json", *names, cwd=tree.roots)
    assert result.returncode == EXIT_UNREADABLE
    assert "Traceback" not in result.stderr
    errors = result.stderr.splitlines()
    assert len(errors) == len(F.MALFORMED)
    for item in F.MALFORMED:
        [line] = [line for line in errors if line.startswith(f"usd-xform check: assets/{item.name}: ")]
        assert re.search(item.reason, line.split(": ", 2)[2], re.I), line
    report = json.loads(result.stdout)
    assert _errors(report) == [("assets/sheared.usda", "sheared-local")]
    assert report["summary"]["files"] == len(names)
    assert sorted(e["file"] for e in report["summary"]["errors"]) == sorted(names[:-2])


VALID_HOSTILE = ("assets/unaligned.usdz", "assets/sheared.usdz", "assets/nan-flood.usdc", "assets/deep.usda")


@pytest.fixture(scope="module")
def valid_run(tree: Tree) -> tuple[subprocess.CompletedProcess, dict]:
    """One ``check --jobs 2 --format json`` over the valid but hostile files (one run
    keeps the suite fast; asymmetric-pair, slow on deep nesting, is timed apart on 2,000
    levels by test_asymmetric_pair_on_deep_nesting_is_linear)."""
    result = cli("check", "--jobs", "2", "--format", "json", "--ignore", "asymmetric-pair", *VALID_HOSTILE, cwd=tree.roots)
    return result, json.loads(result.stdout)


def _of(report: dict, file: str, severity: str | None = "error") -> list[dict]:
    return [f for f in report["findings"] if f["file"] == file and (severity is None or f["severity"] == severity)]


def test_valid_hostile_files_are_checked_quietly(valid_run):
    result, report = valid_run
    assert result.returncode == 1  # errors found (shear, NaN)
    assert result.stderr == ""  # no numpy RuntimeWarning, no usd-core diagnostics, no traceback
    assert report["summary"]["files"] == len(VALID_HOSTILE) and report["summary"]["errors"] == []


def test_unaligned_usdz_reads_like_the_aligned_package(valid_run):
    """usd-core reads a usdz whose data is not 64-byte aligned; so does check, with the
    same findings as the spec-conforming package of the same layer."""
    _, report = valid_run
    found = {name: [(f["prim"], f["rule"], f["time"]) for f in _of(report, name)]
             for name in ("assets/unaligned.usdz", "assets/sheared.usdz")}
    assert found["assets/unaligned.usdz"] == found["assets/sheared.usdz"] == [("/World/Sheared", "sheared-local", None)]


def test_a_nan_flood_reports_every_poisoned_value(valid_run):
    _, report = valid_run
    findings = [f for f in _of(report, "assets/nan-flood.usdc") if f["rule"] == "non-finite"]
    prims = 1000
    assert len({f["prim"] for f in findings}) == prims
    assert len({(f["prim"], f["time"]) for f in findings}) == prims * 6  # the default value and 5 samples each


def test_ten_thousand_deep_nesting(valid_run):
    """No recursion limit, every level read (translate-only: clean)."""
    _, report = valid_run
    assert _of(report, "assets/deep.usda", severity=None) == []


def test_asymmetric_pair_on_deep_nesting_is_linear(tmp_path):
    """asymmetric-pair names sides per path component: on 2,000 nested Xforms it must
    not look at every component of every path (that took ~180 s)."""
    import signal as signals

    from usd_xform.check import CheckOptions, check_file

    path = F.deep_usda(tmp_path / "deep2k.usda", depth=2000)

    def expired(*_):
        raise TimeoutError("asymmetric-pair took more than 5 s on 2,000 nested Xforms")

    previous = signals.signal(signals.SIGALRM, expired)
    signals.alarm(5)
    try:
        report = check_file(path, CheckOptions(select=["asymmetric-pair"]))
    finally:
        signals.alarm(0)
        signals.signal(signals.SIGALRM, previous)
    assert report.error is None and report.findings == []


def test_valid_files_without_any_xformable_are_clean(tmp_path):
    """An empty layer, a Scope-only layer, a material library: nothing to check, exit 0."""
    (tmp_path / "empty-layer.usda").write_text("#usda 1.0\n")
    (tmp_path / "scopes.usda").write_text('#usda 1.0\ndef Scope "Looks"\n{\n    def Material "M"\n    {\n    }\n}\n')
    result = cli("check", "empty-layer.usda", "scopes.usda", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""


def test_odd_file_names(tree: Tree):
    """Spaces, unicode, a leading dash (after ``--``), shell metacharacters, a tab and a
    newline: each file is found and reported under its own name."""
    names = sorted(tree.odd)
    result = cli("check", "--format", "json", "--", *names, cwd=tree.roots / "odd")
    assert result.returncode == 1, result.stderr
    assert result.stderr == ""
    assert sorted(_errors(json.loads(result.stdout))) == [(name, "sheared-local") for name in names]


def test_a_leading_dash_name_works_with_a_dot_slash(tree: Tree):
    result = cli("check", "./-x.usda", cwd=tree.roots / "odd")
    assert result.returncode == 1
    assert "./-x.usda: /World/Sheared: XF001 sheared-local" in result.stdout


def test_text_report_keeps_one_line_per_finding_for_a_newline_in_a_name(tree: Tree):
    result = cli("check", "--", "new\nline.usda", cwd=tree.roots / "odd")
    assert result.returncode == 1
    finding_lines = [line for line in result.stdout.splitlines() if "XF001" in line]
    assert len(finding_lines) == 1
    assert finding_lines[0].startswith("new\\nline.usda: /World/Sheared: XF001")


def test_an_unreadable_file_with_a_newline_in_its_name_is_still_one_line(tmp_path):
    F.random_bytes_usda(tmp_path / "bad\nname.usda")
    result = cli("check", "bad\nname.usda", cwd=tmp_path)
    _assert_one_line_error(result, "bad\\nname.usda", "not a valid usda")


def test_special_files_named_usd(tree: Tree, tmp_path):
    """A FIFO, /dev/zero, a dangling link, a link loop, a directory: one line each, no
    hang (nothing is read from the FIFO or the device)."""
    os.mkfifo(tmp_path / "fifo.usda")
    (tmp_path / "zero.usda").symlink_to("/dev/zero")
    (tmp_path / "dangling.usda").symlink_to(tmp_path / "missing.usda")
    (tmp_path / "loop-a.usda").symlink_to(tmp_path / "loop-b.usda")
    (tmp_path / "loop-b.usda").symlink_to(tmp_path / "loop-a.usda")
    (tmp_path / "folder.usda").mkdir()
    expected = {
        "fifo.usda": "empty file|not a regular file",
        "zero.usda": "empty file|not a regular file",
        "dangling.usda": "no such file",
        "loop-a.usda": "no such file|symbolic link|loop",
    }
    result = cli("check", *expected, "folder.usda", cwd=tmp_path)  # a directory is walked: none inside
    assert result.returncode == EXIT_UNREADABLE and "Traceback" not in result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == len(expected), result.stderr
    for (name, reason), line in zip(expected.items(), lines):
        assert line.startswith(f"usd-xform check: {name}: ") and re.search(reason, line), line


def test_escaping_dependencies_compose_like_usd_core_in_the_cli(tree: Tree):
    """The CLI has no asset roots: like usd-core it follows sublayers, references and
    payloads wherever they point (the service is the sandbox).  It must not crash."""
    names = sorted(str(p.relative_to(tree.roots)) for p in tree.escapes.values())
    result = cli("check", "--format", "json", *names, cwd=tree.roots)
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    summary = json.loads(result.stdout)["summary"]
    assert summary["files"] == len(names) and summary["errors"] == []


@pytest.mark.slow
def test_ten_million_joints_past_the_memory_given_is_one_line(tree: Tree, giant: Path):
    """Under a 4 GiB address-space limit the check of 10M joint matrices runs out of
    memory: one line naming the file and the memory error, exit 2."""
    before = os.stat(giant)
    result = cli("check", str(giant.relative_to(tree.roots)), cwd=tree.roots, memory_mb=4096)
    assert result.returncode == EXIT_UNREADABLE, (result.returncode, result.stderr[-2000:])
    _assert_one_line_error(result, "giant/giant.usdc", "memory")
    after = os.stat(giant)
    assert (after.st_size, after.st_mtime_ns, after.st_ctime_ns) == (before.st_size, before.st_mtime_ns, before.st_ctime_ns)


@pytest.mark.slow
def test_ten_million_joints_under_a_tight_limit_is_one_line(tree: Tree, giant: Path):
    """usd-core 26.11 segfaults in Usd.Stage.Open when the crate file's mapping cannot be
    made under RLIMIT_AS (2 GiB, 1.3 GB file); the file is read in a worker, so the
    CLI survives it with one line (a MemoryError where the mapping fits)."""
    result = cli("check", str(giant.relative_to(tree.roots)), cwd=tree.roots, memory_mb=2048)
    assert result.returncode != -signal.SIGSEGV
    _assert_one_line_error(result, "giant/giant.usdc", r"memory|crashed \(SIGSEGV\)")


def test_inputs_are_byte_identical_afterwards(tree: Tree, digests_before):
    assert input_digests(tree) == digests_before
