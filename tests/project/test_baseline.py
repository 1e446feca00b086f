"""Baselines: --write-baseline / --baseline round trips, the text, JSON and SARIF
marks, unreadable baselines."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import jsonschema
import pytest
from pxr import Gf, Usd, UsdGeom

from .conftest import usd_xform
from .stages import write_stage

SCHEMA = Path(__file__).resolve().parents[2].parent / "shared" / "schemas" / "sarif-schema-2.1.0.json"
NEG, ZERO = (-1.0, 1.0, 1.0), (0.0, 1.0, 1.0)


@pytest.fixture
def repo(tmp_path):
    write_stage(tmp_path / "repo" / "a.usda", {"/A": NEG, "/B": NEG})
    write_stage(tmp_path / "repo" / "props" / "p.usda", {"/P": ZERO})
    return tmp_path / "repo"


def check(repo, *args):
    return usd_xform("check", *args, cwd=repo)


def recorded(repo, *paths):
    proc = check(repo, *(paths or (".",)), "--write-baseline", "baseline.json")
    assert proc.returncode == 0, proc.stderr  # what is recorded is known: nothing is new
    return json.loads((repo / "baseline.json").read_text())


def test_round_trip_unrelated_edits_keep_findings_unchanged(repo):
    data = recorded(repo)
    assert [(f["file"], f["prim"], f["code"], f["count"]) for f in data["findings"]] == [
        ("a.usda", "/A", "XF003", 1), ("a.usda", "/B", "XF003", 1), ("props/p.usda", "/P", "XF004", 1)]
    # unrelated edits: a new clean prim, another negative scale value (another message), another op precision
    stage = Usd.Stage.Open(str(repo / "a.usda"))
    UsdGeom.Xform.Define(stage, "/New").AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    stage.GetPrimAtPath("/A").GetAttribute("xformOp:scale").Set(Gf.Vec3f(-3, 2, 2))
    stage.Save()
    proc = check(repo, ".", "--baseline", "baseline.json", "--format", "json", "--fail-on", "warning")
    assert proc.returncode == 0, proc.stdout  # every finding is known
    report = json.loads(proc.stdout)
    assert [f["baseline"] for f in report["findings"]] == ["unchanged"] * 3
    assert report["baseline"] == {"file": str(repo / "baseline.json"), "new": 0, "unchanged": 3, "absent": 0}


def test_new_finding_is_new_and_fails_a_fixed_one_is_gone(repo):
    recorded(repo)
    write_stage(repo / "a.usda", {"/A": NEG, "/C": ZERO})  # /B fixed, /C new (an error)
    proc = check(repo, ".", "--baseline", "baseline.json")
    assert proc.returncode == 1
    lines = proc.stdout.splitlines()
    assert [line for line in lines if ": XF0" in line] == [
        "./a.usda: /C: XF004 singular: local matrix (xformOp:scale) is singular (determinant 0)"]  # only the new one
    assert "  1 new, 2 known (baseline), 1 gone" in lines
    js = json.loads(check(repo, ".", "--baseline", "baseline.json", "--format", "json").stdout)
    assert {f["prim"]: f["baseline"] for f in js["findings"]} == {"/A": "unchanged", "/C": "new", "/P": "unchanged"}
    assert js["baseline"]["absent"] == 1


def test_known_findings_do_not_count_toward_fail_on(repo):
    recorded(repo)
    assert check(repo, ".").returncode == 1  # the XF004 error, without the baseline
    assert check(repo, ".", "--baseline", "baseline.json").returncode == 0


def test_the_same_problem_at_more_times_is_new(repo):
    stage = Usd.Stage.Open(str(repo / "props" / "p.usda"))
    scale = stage.GetPrimAtPath("/P").GetAttribute("xformOp:scale")
    scale.Set(Gf.Vec3f(0, 1, 1), 1.0)
    stage.Save()
    recorded(repo)
    scale.Set(Gf.Vec3f(0, 1, 1), 2.0)  # one more singular sample
    stage.Save()
    js = json.loads(check(repo, "props", "--baseline", "baseline.json", "--format", "json").stdout)
    assert [(f["time"], f["baseline"]) for f in js["findings"]] == [(None, "unchanged"), (1.0, "unchanged"), (2.0, "new")]


def test_a_run_over_some_files_leaves_the_others_entries(repo):
    recorded(repo)
    proc = check(repo, "a.usda", "--baseline", "baseline.json")
    assert proc.returncode == 0 and "0 new, 2 known (baseline), 0 gone" in proc.stdout  # props/ not checked: not gone
    write_stage(repo / "a.usda", {"/A": NEG})
    data = recorded(repo, "a.usda")  # rewritten from a.usda alone
    assert [(f["file"], f["prim"]) for f in data["findings"]] == [("a.usda", "/A"), ("props/p.usda", "/P")]


def test_fingerprints_follow_the_baseline_not_the_working_directory(repo, tmp_path):
    recorded(repo)
    moved = tmp_path / "clone"
    shutil.copytree(repo, moved)
    proc = usd_xform("check", moved, "--baseline", moved / "baseline.json", "--format", "json", cwd=tmp_path)
    assert proc.returncode == 0
    assert {f["baseline"] for f in json.loads(proc.stdout)["findings"]} == {"unchanged"}


def test_sarif_fingerprints_always_and_baseline_states(repo):
    plain = json.loads(check(repo, ".", "--format", "sarif").stdout)
    results = plain["runs"][0]["results"]
    assert all(set(r["partialFingerprints"]) == {"usdXformFinding/v1"} for r in results)
    assert len({r["partialFingerprints"]["usdXformFinding/v1"] for r in results}) == 3
    assert not any("baselineState" in r for r in results)
    recorded(repo)
    write_stage(repo / "a.usda", {"/A": NEG, "/C": ZERO})
    log = json.loads(check(repo, ".", "--format", "sarif", "--baseline", "baseline.json").stdout)
    jsonschema.validate(log, json.loads(SCHEMA.read_text()))
    states = {(r["locations"][0]["logicalLocations"][0]["fullyQualifiedName"], r["baselineState"])
              for r in log["runs"][0]["results"]}
    assert states == {("/A", "unchanged"), ("/C", "new"), ("/P", "unchanged"), ("/B", "absent")}
    before = {r["locations"][0]["logicalLocations"][0]["fullyQualifiedName"]: r["partialFingerprints"] for r in results}
    after = {r["locations"][0]["logicalLocations"][0]["fullyQualifiedName"]: r["partialFingerprints"]
             for r in log["runs"][0]["results"]}
    assert after["/A"] == before["/A"] and after["/B"] == before["/B"]  # the absent result keeps its fingerprint


def test_without_a_baseline_no_key_is_added(repo):
    js = json.loads(check(repo, ".", "--format", "json").stdout)
    assert set(js) == {"findings", "summary"}
    assert all("baseline" not in f for f in js["findings"])


@pytest.mark.parametrize("content, why", [
    (None, "cannot read it"),
    ("{not json", "invalid JSON"),
    ('{"findings": []}', "not a usd-xform baseline"),
    ('{"usd-xform-baseline": 1, "findings": [{"prim": "/A"}]}', "finding 0 is not an entry"),
])
def test_unreadable_baseline_is_one_line_exit_2(repo, content, why):
    if content is not None:
        (repo / "baseline.json").write_text(content)
    proc = check(repo, ".", "--baseline", "baseline.json")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and why in proc.stderr and "baseline.json" in proc.stderr
