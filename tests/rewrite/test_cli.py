"""`usd-xform rewrite` as a real subprocess: outputs, reports, and every error (exit 2,
one line naming the target, nothing written, input byte-identical)."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom

from tests.rewrite.scenes import rigid, sheared_scene, world

TOL = 1e-9


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "usd_xform", "rewrite", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def scene(tmp_path) -> Path:
    src = tmp_path / "scene.usda"
    stage = sheared_scene(src)
    UsdGeom.Scope.Define(stage, "/Parent/Child/Geo")
    flat = UsdGeom.Xform.Define(stage, "/Flat")
    flat.AddScaleOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(0, 1, 1))
    UsdGeom.Xform.Define(stage, "/Flat/Child")
    stage.GetRootLayer().Save()
    return src


def _targets(tmp_path: Path, data) -> Path:
    path = tmp_path / "targets.json"
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


def test_output_text_report(tmp_path, scene):
    target = rigid(np.random.default_rng(1))
    t = _targets(tmp_path, {"targets": [{"prim": "/Parent/Reset", "world": target.tolist()},
                                        {"prim": "/Parent/Child", "match": "/Parent/Reset"}]})
    digest = _digest(scene)
    proc = _run("scene.usda", "--targets", str(t), "-o", "out.usdc", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "/Parent/Reset  [world]  time default  -> preserve" in proc.stdout
    assert "/Parent/Child  [match]" in proc.stdout and "fallback: the new local needs shear" in proc.stdout
    assert "old local" in proc.stdout and "new local" in proc.stdout and "residual world error" in proc.stdout
    stage = Usd.Stage.Open(str(tmp_path / "out.usdc"))
    assert np.max(np.abs(world(stage, "/Parent/Reset") - target)) <= TOL
    assert np.max(np.abs(world(stage, "/Parent/Child") - target)) <= TOL
    assert _digest(scene) == digest


def test_overlay_json_report(tmp_path, scene):
    target = np.eye(4)
    target[3, :3] = (1, 2, 3)
    t = _targets(tmp_path, {"targets": [{"prim": "/Parent/Child", "world": target.tolist()}], "time": 12})
    proc = _run("scene.usda", "--targets", str(t), "--overlay", "fix.usda", "--format", "json",
                "--keep-children", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["mode"] == "overlay" and report["keep_children"] is True
    (entry,) = report["targets"]
    assert entry["prim"] == "/Parent/Child" and entry["time"] == 12
    assert set(entry) >= {"old_local", "new_local", "op_form", "ops", "fallback", "float_error", "residual_world_error"}
    assert entry["residual_world_error"] <= TOL
    assert list(Sdf.Layer.FindOrOpen(str(tmp_path / "fix.usda")).subLayerPaths) == ["./scene.usda"]
    assert np.max(np.abs(world(Usd.Stage.Open(str(tmp_path / "fix.usda")), "/Parent/Child", 12) - target)) <= TOL


def test_in_place(tmp_path, scene):
    t = _targets(tmp_path, {"targets": [{"prim": "/Parent", "world": np.eye(4).tolist()}]})
    proc = _run("scene.usda", "--targets", str(t), "--in-place", "--ops", "matrix", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    layer = Sdf.Layer.OpenAsAnonymous(str(scene))
    stage = Usd.Stage.Open(layer)
    assert [str(x) for x in UsdGeom.Xformable(stage.GetPrimAtPath("/Parent")).GetXformOpOrderAttr().Get()] == [
        "xformOp:transform"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.usda", "targets.json"]


EYE = np.eye(4).tolist()


ERRORS = {
    "unknown prim": ({"targets": [{"prim": "/Nope", "world": EYE}]}, "out.usda", "target 0: no prim at /Nope"),
    "not xformable": ({"targets": [{"prim": "/Parent/Child/Geo", "world": EYE}]}, "out.usda",
                      "target 0 (/Parent/Child/Geo): not an Xformable prim"),
    "singular parent": ({"targets": [{"prim": "/Flat/Child", "world": EYE}]}, "out.usda",
                        "target 0 (/Flat/Child): the parent world at time default is singular"),
    "match descendant": ({"targets": [{"prim": "/Parent", "match": "/Parent/Child"}]}, "out.usda",
                         "target 0 (/Parent): match target /Parent/Child is a descendant of the prim"),
    "aim at descendant": ({"targets": [{"prim": "/Parent", "aim": {"at": "/Parent/Child"}}]}, "out.usda",
                          "target 0 (/Parent): aim target /Parent/Child is a descendant of the prim"),
    "bad json": ('{"targets": [', "out.usda", "targets.json: not JSON"),
    "bad document": ({"targets": [{"prim": "/Parent"}]}, "out.usda", "targets[0]: give exactly one of world, match, aim"),
    "output is input": ({"targets": [{"prim": "/Parent", "world": EYE}]}, "scene.usda", "the output is the input"),
    "missing output dir": ({"targets": [{"prim": "/Parent", "world": EYE}]}, "nowhere/out.usda", "does not exist"),
    "missing input": ({"targets": [{"prim": "/Parent", "world": EYE}]}, "out.usda", "missing.usda: no such file"),
}


def test_errors_exit_2_and_write_nothing(tmp_path, scene):
    """Every error case as its own process (run concurrently): exit 2, one line naming
    the target, no traceback, nothing written, the input byte-identical."""
    digest = _digest(scene)
    runs = {}
    for case, (targets, out, _) in ERRORS.items():
        work = tmp_path / case.replace(" ", "_")
        work.mkdir()
        (work / "scene.usda").write_bytes(scene.read_bytes())
        t = _targets(work, targets)
        source = "missing.usda" if case == "missing input" else "scene.usda"
        before = sorted(p.name for p in work.iterdir())
        proc = subprocess.Popen([sys.executable, "-m", "usd_xform", "rewrite", source, "--targets", str(t), "-o", out],
                                cwd=work, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        runs[case] = (proc, work, before)
    for case, (proc, work, before) in runs.items():
        stdout, stderr = proc.communicate(timeout=120)
        message = ERRORS[case][2]
        assert proc.returncode == 2, (case, stdout, stderr)
        lines = stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("usd-xform rewrite: "), (case, stderr)
        assert message in lines[0], (case, lines[0])
        assert "Traceback" not in stderr and stdout == "", case
        assert sorted(p.name for p in work.iterdir()) == before, f"{case}: nothing written"
        assert _digest(work / "scene.usda") == digest, case


def test_missing_targets_file(tmp_path, scene):
    proc = _run("scene.usda", "--targets", "nope.json", "-o", "out.usda", cwd=tmp_path)
    assert proc.returncode == 2 and "nope.json: no such targets file" in proc.stderr
    assert not (tmp_path / "out.usda").exists()


def test_an_output_flag_is_required(tmp_path, scene):
    t = _targets(tmp_path, {"targets": [{"prim": "/Parent", "world": EYE}]})
    proc = _run("scene.usda", "--targets", str(t), cwd=tmp_path)
    assert proc.returncode == 2 and "one of the arguments -o/--output --overlay --in-place is required" in proc.stderr
