"""``usd-xform diff`` on generated versions with planted changes (usda and usdc written
by usd-core): the library's JSON report (what ``--format json`` prints), and the
command line itself (real subprocesses) for exit codes, text, HTML and errors.  Every
world a report gives is usd-core's (XformCache, UsdSkel queries, the instancer's own)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from usd_xform.diff import DiffOptions, diff_files

from .scenes import ANIM_TIMES, INSTANCES, NUDGED, assert_worlds_match_usd_core, build


def run_diff(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "usd_xform", "diff", *args], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module", params=["usda", "usdc"])
def versions(request, tmp_path_factory):
    """A factory ``planted(**change) -> (base file, changed file)``, in one encoding."""
    folder = tmp_path_factory.mktemp(f"diff-{request.param}")
    base = build(str(folder / f"base.{request.param}"))
    made: dict[str, str] = {}

    def planted(**change) -> tuple[str, str]:
        name = "_".join(f"{k}-{v}" for k, v in sorted(change.items())) or "same"
        if name not in made:
            made[name] = build(str(folder / f"{name}.{request.param}"), **change)
        return base, made[name]

    return planted


def diff_json(old: str, new: str, expect: int, **options) -> dict:
    """The JSON report of ``old`` -> ``new`` (read in this process), checked against usd-core;
    ``expect``: 1 when something changed, else 0 (the exit code)."""
    report = json.loads(diff_files(old, new, DiffOptions(**options), isolated=False).model_dump_json())
    assert report["changed"] == bool(expect), report["changes"]
    assert_worlds_match_usd_core(report, old, new)
    return report


def test_a_parent_moved_with_ten_children_is_one_change(versions):
    old, new = versions(parent_move=0.25)
    report = diff_json(old, new, 1)
    [change] = report["changes"]
    assert change["prim"] == "/World/Parent" and change["time"] is None
    assert change["kinds"] == ["translated"] and change["descendants"] == 10
    np.testing.assert_allclose(change["delta"]["translation"], [0.25, 0, 0], atol=1e-12)
    assert change["delta"]["rotation_angle"] == pytest.approx(0, abs=1e-9)
    np.testing.assert_allclose(change["delta"]["scale"], [1, 1, 1], atol=1e-12)
    assert report["restacked"] == []


def test_rotation_scale_added_and_removed(versions):
    old, new = versions(rotate=5.0, scale=1.5, added=True, removed=True)
    report = diff_json(old, new, 1)
    by_prim = {c["prim"]: c for c in report["changes"]}
    assert set(by_prim) == {"/World/Rot", "/World/Scaled", "/World/New", "/World/Gone"}
    rot = by_prim["/World/Rot"]
    assert rot["kinds"] == ["rotated"]
    assert rot["delta"]["rotation_angle"] == pytest.approx(5.0, abs=1e-6)
    scaled = by_prim["/World/Scaled"]
    assert scaled["kinds"] == ["scaled"]
    np.testing.assert_allclose(scaled["delta"]["scale"], [1.5, 1, 1], atol=1e-12)
    assert by_prim["/World/New"]["kinds"] == ["added"] and by_prim["/World/New"]["old"] is None
    gone = by_prim["/World/Gone"]
    assert gone["kinds"] == ["removed"] and gone["new"] is None and gone["descendants"] == 1  # its child
    # World, Parent and 10, Rot, Scaled, Gone and child, New, Anim and kid, Many and NUDGED, Stack, Rig and Skel, Inst and Proto
    assert report["compared"]["prims"] == 1 + 11 + 1 + 1 + 2 + 1 + 2 + 1 + NUDGED + 1 + 2 + 2


def test_one_time_sample_changed(versions):
    old, new = versions(sample=0.5)
    report = diff_json(old, new, 1)
    [change] = report["changes"]
    assert (change["prim"], change["time"], change["kinds"], change["descendants"]) == ("/World/Anim", 2.0, ["translated"], 1)
    assert report["compared"]["times"] == [None, *ANIM_TIMES]
    only = diff_json(old, new, 0, time=3.0)  # that time only: nothing there
    assert only["compared"]["times"] == [3.0] and only["changes"] == []
    at_two = diff_json(old, new, 1, time=2.0)
    assert [(c["prim"], c["time"]) for c in at_two["changes"]] == [("/World/Anim", 2.0)]


def test_one_joint_bind_changed(versions):
    old, new = versions(bind_move=0.3)
    report = diff_json(old, new, 1)
    [change] = report["changes"]
    assert (change["prim"], change["joint"], change["pose"], change["time"]) == ("/World/Rig/Skel", "Hips/Spine/Head", "bind", None)
    np.testing.assert_allclose(change["delta"]["translation"], [0, 0.3, 0], atol=1e-12)
    assert report["compared"]["joints"] == 5


def test_an_animated_joint_moved_at_one_sample(versions):
    old, new = versions(anim_move=0.2)
    report = diff_json(old, new, 1)
    [change] = report["changes"]
    assert (change["joint"], change["pose"], change["time"]) == ("Hips/Spine/Head", "animation", 3.0)


def test_one_instance_of_a_thousand_moved(versions):
    old, new = versions(instance_move=0.75)
    report = diff_json(old, new, 1)
    [change] = report["changes"]
    assert (change["prim"], change["instance"], change["kinds"]) == ("/World/Inst", 600, ["translated"])
    np.testing.assert_allclose(change["delta"]["translation"], [0, 0.75, 0], atol=1e-6)
    assert report["compared"]["instances"] == INSTANCES


def test_a_thousand_prims_nudged_by_1e9_is_nothing(versions):
    old, new = versions(nudge=1e-9)
    report = diff_json(old, new, 0)
    assert report["changes"] == [] and report["restacked"] == []
    tight = diff_json(old, new, 1, position_tolerance=1e-12)  # an absolute tolerance below the nudge
    assert len(tight["changes"]) == NUDGED and all(c["descendants"] == 0 for c in tight["changes"])


def test_the_same_transforms_as_a_matrix_op_move_nothing_and_are_restacked(versions):
    old, new = versions(as_matrix=True)
    report = diff_json(old, new, 0)
    assert report["changes"] == []
    [restacked] = report["restacked"]
    assert restacked == {"prim": "/World/Stack", "old_ops": ["xformOp:translate", "xformOp:rotateXYZ", "xformOp:scale"],
                         "new_ops": ["xformOp:transform"], "moved": False}


@pytest.fixture(scope="module")
def cli_pair(tmp_path_factory) -> tuple[str, str]:
    """A base version and one with a moved parent and a rotation (the command line's tests: one encoding)."""
    folder = tmp_path_factory.mktemp("diff-cli")
    return build(str(folder / "base.usdc")), build(str(folder / "changed.usdc"), parent_move=0.25, rotate=5.0)


def test_the_command_line_exit_codes_text_json_and_html(cli_pair, tmp_path):
    old, new = cli_pair
    as_json = run_diff(old, new, "--format", "json")
    assert as_json.returncode == 1, as_json.stderr
    assert json.loads(as_json.stdout) == diff_json(old, new, 1) | {"old": old, "new": new}
    same = run_diff(old, old)
    assert same.returncode == 0 and "0 change(s)" in same.stdout, same.stderr
    text = run_diff(old, new)
    assert text.returncode == 1
    assert "/World/Parent: translated  (+10 moved with it)" in text.stdout
    assert "/World/Rot: rotated" in text.stdout and "rotation 5 deg" in text.stdout
    page = tmp_path / "diff.html"
    written = run_diff(old, new, "--report", str(page))
    assert written.returncode == 1 and written.stdout == ""
    html = page.read_text()
    assert html.count("<svg") == 4 and "old world" in html and "new world" in html and "10 moved with it" in html


def test_errors_are_one_line_and_exit_2(cli_pair, tmp_path):
    old, _ = cli_pair
    bad = tmp_path / "bad.usda"
    bad.write_text("#usda 1.0\n(\n  garbage\n")
    for args, needle in [((old, str(tmp_path / "missing.usda")), "missing.usda"), ((str(bad), old), "bad.usda"),
                         ((old,), "expected two files"), ((old, old, "--angle-tolerance", "-1"), "--angle-tolerance")]:
        result = run_diff(*args)
        assert result.returncode == 2, result
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0] and "Traceback" not in result.stderr, result.stderr
    report = tmp_path / "nowhere" / "r.json"
    result = run_diff(old, old, "--report", str(report))
    assert result.returncode == 2 and "does not exist" in result.stderr
