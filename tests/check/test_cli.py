"""``usd-xform check`` and ``usd-xform rules`` as real subprocesses."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest

from usd_xform.check import all_rules, select_rules

from .cases import CASES

SCHEMA = Path("/work/shared/schemas/sarif-schema-2.1.0.json")
BAD = {c.slug: c.bad for c in CASES}
CLEAN = "".join(c.clean.replace('def Xform "', f'def Xform "{c.slug.replace("-", "_")}_') for c in CASES
                if c.slug not in ("xform-common-api-incompatible", "negative-determinant"))


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "usd_xform", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


@pytest.fixture
def assets(write_usda):
    return {
        "clean": write_usda("assets/clean.usda", CLEAN),
        "neg": write_usda("assets/sub/neg.usda", BAD["negative-determinant"]),  # a warning only
        "shear": write_usda("assets/sub/shear.usda", BAD["sheared-local"]),  # errors
    }


def test_exit_codes_follow_fail_on(assets):
    assert run("check", assets["clean"]).returncode == 0
    assert run("check", assets["neg"]).returncode == 0  # a warning, default --fail-on error
    assert run("check", assets["neg"], "--fail-on", "warning").returncode == 1


def test_text_report_lines_and_summary(assets):
    proc = run("check", assets["shear"])
    assert proc.returncode == 1
    lines = proc.stdout.splitlines()
    assert f"{assets['shear']}: /Sheared: XF001 sheared-local: local matrix (xformOp:transform) is sheared: basis rows 26.57 deg from orthogonal" in lines
    assert any(line.startswith(f"{assets['shear']}: /Animated @2: XF001 sheared-local:") for line in lines)
    assert "Checked 1 file: 2 error(s)" in proc.stdout
    assert proc.stderr == ""  # not a terminal: no progress


def test_directories_walked_in_parallel_and_unreadable_files_named_once(assets, tmp_path):
    broken = tmp_path / "assets" / "broken.usda"
    broken.write_text("#usda 1.0\ndef Xform \"A\" {\n")
    missing = tmp_path / "nope.usda"
    args = ("check", tmp_path / "assets", missing, "--format", "json", "--ignore", "XF013")
    proc = run(*args)
    assert proc.returncode == 2
    errors = proc.stderr.strip().splitlines()
    assert len(errors) == 2
    assert errors[0].startswith(f"usd-xform check: {broken}: ")
    assert errors[1].startswith(f"usd-xform check: {missing}: ")
    data = json.loads(proc.stdout)
    assert data["summary"]["files"] == 5
    assert {f["file"] for f in data["findings"]} == {str(assets["neg"]), str(assets["shear"])}
    parallel = run(*args, "--jobs", "2")
    assert (parallel.returncode, json.loads(parallel.stdout)) == (2, data)


def test_select_ignore_time_and_bad_slug(assets, write_usda):
    path = write_usda("t.usda", BAD["singular"] + BAD["sheared-local"])
    data = json.loads(run("check", path, "--select", "XF004,sheared-local", "--ignore", "XF001", "--time", "2",
                          "--format", "json").stdout)
    assert [(f["code"], f["time"]) for f in data["findings"]] == [("XF004", 2.0)]
    proc = run("check", assets["shear"], "--select", "sheard-local")
    assert proc.returncode == 2
    assert proc.stderr.startswith("usd-xform check: unknown rule 'sheard-local'; valid rules: XF001 sheared-local")
    assert len(proc.stderr.splitlines()) == 1


def test_usage_errors_exit_2_with_one_line(assets, tmp_path):
    for args in (["--fix"], ["--fix", "-o", tmp_path / "o.usda"]):
        proc = run("check", assets["shear"], assets["neg"], *args)
        assert proc.returncode == 2, args
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert not (tmp_path / "o.usda").exists()


def test_sarif_output_validates(assets):
    proc = run("check", assets["shear"], assets["neg"], "--format", "sarif", "--fail-on", "never")
    assert proc.returncode == 0
    log = json.loads(proc.stdout)
    jsonschema.validate(log, json.loads(SCHEMA.read_text()))
    run_ = log["runs"][0]
    assert [r["id"] for r in run_["tool"]["driver"]["rules"]] == [r.code for r in select_rules()]
    assert {r["ruleId"] for r in run_["results"]} >= {"XF001", "XF003"}


def test_rules_command_lists_every_rule():
    data = json.loads(run("rules", "--format", "json").stdout)
    assert [r["code"] for r in data][:3] == ["XF001", "XF002", "XF003"]
    assert set(data[0]) == {"code", "slug", "severity", "summary", "fix", "fix_title", "default", "doc"}
    assert {r["code"] for r in data if not r["default"]} == {"XF013"}
    one = run("rules", "euler-discontinuity")
    assert one.stdout.startswith("XF014 euler-discontinuity (warning, fix: unsafe, default: on)") and "## Fix safety" in one.stdout
    assert run("rules", "XF013").stdout.startswith("XF013 xform-common-api-incompatible (info, fix: none, default: off)")
    table = run("rules").stdout.splitlines()
    assert [line.split()[4] for line in table if line.startswith("XF")] == ["on" if r.default else "off" for r in all_rules()]


def test_default_selection_is_quiet_and_xf013_can_be_selected(write_usda):
    path = write_usda("m.usda", BAD["xform-common-api-incompatible"])
    quiet = run("check", path, "--format", "json", "--fail-on", "info")
    assert (quiet.returncode, json.loads(quiet.stdout)["findings"]) == (0, [])
    for flags in (("--select", "XF013"), ("--extend-select", "XF013"), ("--select", "ALL"),
                  ("--select", "XF001", "--extend-select", "xform-common-api-incompatible")):
        proc = run("check", path, "--format", "json", "--fail-on", "info", *flags)
        assert proc.returncode == 1, flags
        assert [f["code"] for f in json.loads(proc.stdout)["findings"]] == ["XF013"], flags
    ignored = run("check", path, "--select", "ALL", "--ignore", "XF013", "--fail-on", "info")
    assert ignored.returncode == 0
    bad = run("check", path, "--extend-select", "XF0133")
    assert bad.returncode == 2 and bad.stderr.startswith("usd-xform check: unknown rule 'XF0133'")


def test_progress_on_stderr_only_for_a_terminal(assets, tmp_path):
    import os
    import pty

    leader, follower = pty.openpty()
    proc = subprocess.run([sys.executable, "-m", "usd_xform", "check", str(tmp_path / "assets"), "--format", "json"],
                          stdout=subprocess.PIPE, stderr=follower, text=True, timeout=120)
    os.close(follower)
    progress = os.read(leader, 65536).decode()
    os.close(leader)
    assert "[3/3]" in progress and str(assets["shear"]) in progress
    assert json.loads(proc.stdout)["summary"]["files"] == 3  # stdout stays clean
