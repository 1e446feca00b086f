"""The result cache: warm and cold reports equal, exactly the files composing a changed
layer re-checked, unresolved layers in the key, concurrent writers, corrupt entries,
unreadable files, fixes, locations, a Dask scheduler.

Whether a report came from the cache is seen by marking the stored messages: a
served entry shows the mark, a re-checked file usd-core's message."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from usd_xform.check.cache import ENTRY_FORMAT

from .conftest import usd_xform
from .stages import write_stage

NEG = (-1.0, 1.0, 1.0)
MARK = "(from the cache)"


@pytest.fixture
def library(tmp_path):
    """base.usda (XF003 at /Base) referenced by uses_base.usda and, through a
    sublayer, by stack.usda; alone.usda stands alone; later.usda references
    missing.usda (not there yet)."""
    lib = tmp_path / "lib"
    write_stage(lib / "base.usda", {"/Base": NEG})
    write_stage(lib / "uses_base.usda", {"/U": NEG}, references={"/Ref": "./base.usda"})
    write_stage(lib / "alone.usda", {"/Alone": NEG}, fmt=".usdc")
    (lib / "alone.usda").unlink()
    stack = lib / "stack.usda"
    stack.write_text('#usda 1.0\n(\n    subLayers = [@./uses_base.usda@]\n)\n')
    write_stage(lib / "later.usda", {"/L": NEG}, references={"/Ref": "./missing.usda"})
    return lib


def entries(cache: Path) -> list[Path]:
    return sorted(cache.rglob("*.json"))


def mark_entries(cache: Path) -> None:
    """Every stored finding's message ends with MARK (the entries stay valid)."""
    for entry in entries(cache):
        data = json.loads(entry.read_text())
        for batch in data["report"]["findings"]["batches"]:
            batch["messages"] = [m + " " + MARK for m in batch["messages"]]
        entry.write_text(json.dumps(data))


def served(proc) -> dict[str, bool]:
    """Per file of a JSON report: whether its findings came from the cache."""
    out: dict[str, bool] = {}
    for f in json.loads(proc.stdout)["findings"]:
        out.setdefault(Path(f["file"]).name, MARK in f["message"])
    return out


def check(lib, *args, env=None):
    # (the absolute path: a layer opened by a relative path keeps that identifier in a worker that checks
    # another file composing it next, so a finding's "layer" would depend on which worker took which file)
    return usd_xform("check", lib, *args, cwd=lib, env=env)


def test_warm_report_equals_cold_in_every_format(library, _result_cache):
    for fmt in ("text", "json", "sarif"):
        cold = check(library, "--format", fmt)
        warm = check(library, "--format", fmt)
        assert (warm.returncode, warm.stdout, warm.stderr) == (cold.returncode, cold.stdout, cold.stderr)
    assert len(entries(_result_cache)) == 5  # one per file (the options are the same for every format)
    mark_entries(_result_cache)
    assert set(served(check(library, "--format", "json")).values()) == {True}  # nothing re-checked
    assert set(served(check(library, "--format", "json", "--shear-tolerance", "0.5")).values()) == {False}  # other options


def test_a_changed_layer_rechecks_exactly_the_files_composing_it(library, _result_cache):
    check(library, "--format", "json")
    mark_entries(_result_cache)
    write_stage(library / "base.usda", {"/Base": NEG, "/Other": NEG})
    assert served(check(library, "--format", "json")) == {
        "base.usda": False, "uses_base.usda": False, "stack.usda": False, "alone.usdc": True, "later.usda": True}


def test_adding_the_missing_layer_invalidates(library, _result_cache):
    first = check(library, "--format", "json")
    assert "missing.usda" in first.stdout  # XF019
    mark_entries(_result_cache)
    write_stage(library / "missing.usda", {"/M": (1.0, 1.0, 1.0)})
    proc = check(library, "--format", "json")
    assert served(proc)["later.usda"] is False and "missing.usda" not in proc.stdout
    assert served(proc)["alone.usdc"] is True


def test_corrupt_entries_are_recomputed_and_replaced(library, _result_cache):
    cold = check(library, "--format", "json")
    corruptions = [b"", b"{\"format\": 1", b"\x00\xff garbage", b"[]",
                   json.dumps({"format": 1, "sha256": "0", "dependencies": [], "unresolved": []}).encode()]
    for entry, bad in zip(entries(_result_cache), corruptions):
        entry.write_bytes(bad)
    warm = check(library, "--format", "json")
    assert (warm.returncode, warm.stdout) == (cold.returncode, cold.stdout)
    for entry in entries(_result_cache):
        assert json.loads(entry.read_text())["format"] == ENTRY_FORMAT  # rewritten whole


def test_an_entry_with_broken_rows_is_not_trusted(library, _result_cache):
    cold = check(library, "--format", "json")
    for entry in entries(_result_cache):
        data = json.loads(entry.read_text())
        data["report"]["findings"]["where"] = [[7, 9]]
        entry.write_text(json.dumps(data))
    assert check(library, "--format", "json").stdout == cold.stdout


def test_concurrent_writers_leave_whole_entries(library, _result_cache):
    runs = [subprocess.Popen([sys.executable, "-m", "usd_xform", "check", library, "--format", "json", "--jobs", "2"],
                             cwd=library, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(4)]
    outputs = [run.communicate(timeout=300) for run in runs]
    assert len({out for out, _ in outputs}) == 1 and all(err == "" for _, err in outputs)
    assert len(entries(_result_cache)) == 5
    assert not [p for p in _result_cache.rglob("*") if p.is_file() and p.suffix != ".json"]  # no work file left
    warm = check(library, "--format", "json")
    assert warm.stdout == outputs[0][0]


def test_unreadable_files_are_never_cached_and_no_cache_writes_nothing(library, _result_cache):
    (library / "broken.usda").write_text('#usda 1.0\ndef Xform "A" {\n')
    proc = check(library, "--format", "json")
    assert proc.returncode == 2
    assert len(entries(_result_cache)) == 5  # not the broken file
    assert check(library, "--format", "json").stderr == proc.stderr  # still named as unreadable
    other = _result_cache.parent / "other-cache"
    env = {**os.environ, "USD_XFORM_CACHE_DIR": str(other)}
    check(library, "--no-cache", env=env)
    assert not other.exists()


def test_fixes_are_never_served_from_the_cache(library, _result_cache):
    check(library)
    mark_entries(_result_cache)
    out = library.parent / "fixed.usda"
    proc = usd_xform("check", "base.usda", "--fix", "--unsafe-fixes", "-o", out, "--format", "json", cwd=library)
    assert MARK not in proc.stdout
    assert out.is_file()


def test_cache_beside_the_config_else_xdg(library, tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "USD_XFORM_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path / "xdg")
    check(library, env=env)
    assert len(entries(tmp_path / "xdg" / "usd-xform")) == 5
    (library / "usd-xform.toml").write_text('fail-on = "never"\n')
    assert check(library, env=env).returncode == 0
    assert len(entries(library / ".usd-xform-cache")) == 5
    assert "result cache: " + str(library / ".usd-xform-cache") in usd_xform("config", cwd=library, env=env).stdout


def test_a_rescan_on_a_scheduler_rechecks_nothing(library, _result_cache):
    cold = check(library, "--format", "json", "--scheduler", "local:1")
    assert cold.returncode == 1, cold.stderr
    assert len(entries(_result_cache)) == 5  # written by the Dask workers
    mark_entries(_result_cache)
    warm = check(library, "--format", "json", "--scheduler", "local:1")
    assert set(served(warm).values()) == {True}
