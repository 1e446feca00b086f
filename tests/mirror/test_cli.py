"""``usd-xform mirror`` as a real subprocess: outputs, formats, one-line errors."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from .rigs import Layout, frames, skel_query, skel_spaces, write_skeleton_rig, reference_mirror


def _run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "usd_xform", "mirror", *map(str, args)], capture_output=True, text=True, cwd=cwd)


@pytest.fixture
def rig(tmp_path):
    """A reflection-convention skeleton (like Pixar's test rig) with a scrambled right rest pose."""
    rng = np.random.default_rng(4)
    layout = Layout("L/R")
    bind = layout.symmetric(rng, "yz", "reflection", 0.0)
    rest = layout.symmetric(rng, "yz", "reflection", 0.0)
    rest[layout.right] = frames(rng, rng.normal(size=(5, 3)))
    path = tmp_path / "rig.usda"
    write_skeleton_rig(path, layout, bind, rest)
    return layout, path


def test_output_json_and_input_untouched(rig, tmp_path):
    layout, path = rig
    original = path.read_bytes()
    out = tmp_path / "out.usdc"
    proc = _run(path, "-o", out, "--format", "json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    (r,) = report["rigs"]
    assert (r["kind"], r["mode"]["mode"], r["plane"]["plane"], report["output"]) == ("skeleton", "reflection", "yz", str(out))
    assert [p["left"].rsplit("/", 1)[-1] for p in r["pairs"]] == ["LShoulder", "LArm", "LHand", "LUpLeg", "LLeg"]
    assert {f["mode"] for f in r["mode"]["fits"]} == {"behavior", "orientation", "symmetric", "reflection"}
    assert path.read_bytes() == original
    stage_in, before = skel_query(path)
    stage_out, after = skel_query(out)
    rest_in, rest_out = skel_spaces(before, at_rest=True), skel_spaces(after, at_rest=True)
    np.testing.assert_allclose(rest_out[layout.right], reference_mirror(rest_in[layout.left], "yz", "reflection"), atol=1e-9)


def test_text_report_and_dry_run_write_nothing(rig, tmp_path):
    _, path = rig
    proc = _run(path, "--dry-run", "--mode", "symmetric", "--from", "right")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].endswith("(measured, nothing written)")
    assert "skeleton /Rig/Skel (skeleton space)" in lines[1]
    assert lines[2].startswith("  plane yz at 0 (fitted")
    assert "mode symmetric;" in lines[3] and "reflection 5/5" in lines[3]
    assert "direction right -> left" in proc.stdout and "5 pairs:" in proc.stdout
    assert re.search(r"Hips/Spine/LShoulder +<-> Hips/Spine/RShoulder  \[name:L/R\]  pos err 0 angle 180 deg", proc.stdout)
    assert "center (3): Hips, Hips/Spine, Hips/Spine/Head" in proc.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rig.usda"]


def test_in_place_and_overlay(rig, tmp_path):
    layout, path = rig
    overlay = tmp_path / "fix.usda"
    assert _run(path, "--overlay", overlay, "--swap").returncode == 0
    assert "subLayers" in overlay.read_text()
    proc = _run(path, "--in-place")
    assert proc.returncode == 0, proc.stderr
    assert "(in_place)" in proc.stdout.splitlines()[0]
    stage, query = skel_query(path)
    rest = skel_spaces(query, at_rest=True)
    np.testing.assert_allclose(rest[layout.right], reference_mirror(rest[layout.left], "yz", "reflection"), atol=1e-9)


@pytest.mark.parametrize(
    "args,message",
    [
        (["{missing}", "-o", "{out}"], "no such file"),
    ],
    ids=["missing-file"],
)
def test_user_errors_are_one_line_exit_2_and_write_nothing(rig, tmp_path, args, message):
    _, path = rig
    values = {"rig": path, "out": tmp_path / "out.usda", "missing": tmp_path / "missing.usda"}
    proc = _run(*[a.format(**values) for a in args])
    assert proc.returncode == 2
    assert proc.stderr.startswith("usd-xform mirror: ") and message in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert not (tmp_path / "out.usda").exists()


@pytest.mark.parametrize(
    "args,message",
    [
        (["--skeleton", "/Rig/Nope"], "--skeleton /Rig/Nope: not a Skeleton of the stage (skeletons: /Rig/Skel)"),
        (["--pair-pattern", "Lft"], "pair pattern 'Lft': expected LEFT=RIGHT"),
        (["--root", "/Rig/Skel/Nothing"], "--root /Rig/Skel/Nothing: no such prim"),
        (["--position-tolerance", "-1"], "--position-tolerance: Input should be greater than 0"),
    ],
)
def test_more_user_errors_through_the_dispatcher(rig, tmp_path, capsys, args, message):
    from usd_xform.cli import main

    _, path = rig
    assert main(["mirror", str(path), "-o", str(tmp_path / "out.usda"), *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("usd-xform mirror: ") and message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out.usda").exists()


def test_auto_refusal_lists_every_mode(tmp_path):
    rng = np.random.default_rng(8)
    layout = Layout("Left/Right")
    bind = layout.symmetric(rng, "yz", "behavior", 0.0)
    bind[layout.right] = frames(rng, bind[layout.right, 3, :3])  # right frames scrambled, positions kept
    path = tmp_path / "rig.usda"
    write_skeleton_rig(path, layout, bind, bind)
    proc = _run(path, "-o", tmp_path / "out.usda")
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "no mirror mode fits the rig's pairs" in proc.stderr
    for mode in ("behavior", "orientation", "symmetric", "reflection"):
        assert f"{mode} " in proc.stderr
    assert "pass --mode" in proc.stderr and not (tmp_path / "out.usda").exists()
