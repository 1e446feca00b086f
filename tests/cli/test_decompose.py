"""`usd-xform decompose`: real subprocesses on generated stages, usd-core as the oracle."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom

from usd_xform.xmath import compose_matrix


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "usd_xform", "decompose", *args], capture_output=True, text=True, timeout=120
    )


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> str:
    path = str(tmp_path_factory.mktemp("decompose") / "scene.usda")
    stage = Usd.Stage.CreateNew(path)
    root = UsdGeom.Xform.Define(stage, "/Root")
    root.AddScaleOp().Set((1, 3, 1))
    a = UsdGeom.Xform.Define(stage, "/Root/A")
    a.AddTranslateOp().Set((1, 2, 3))
    a.AddRotateZXYOp().Set((10, 20, 30))
    a.AddScaleOp().Set((2, 0.5, 1.5))
    b = UsdGeom.Xform.Define(stage, "/Root/A/B")
    b.AddOrientOp().Set(Gf.Quatf(0.9238795, 0, 0.3826834, 0))
    b.AddScaleOp().Set((-1, 1, 1))
    c = UsdGeom.Xform.Define(stage, "/Root/C")
    sheared = Gf.Matrix4d(1, 0, 0, 0, 0.5, 1, 0, 0, 0, 0, 1, 0, 4, 5, 6, 1)
    c.AddTransformOp().Set(sheared)
    d = UsdGeom.Xform.Define(stage, "/Root/D")
    op = d.AddRotateYOp()
    op.Set(0.0, 1)
    op.Set(90.0, 10)
    UsdGeom.Scope.Define(stage, "/Root/Scope")
    stage.GetRootLayer().Save()
    return path


def oracle(path: str, time=None):
    stage = Usd.Stage.Open(path)
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    cache = UsdGeom.XformCache(code)
    out = {}
    for prim in stage.Traverse():
        if prim.IsA(UsdGeom.Xformable):
            out[str(prim.GetPath())] = (
                np.array(UsdGeom.Xformable(prim).GetLocalTransformation(code)),
                np.array(cache.GetLocalToWorldTransform(prim)),
            )
    return out


def test_json_matches_usd_core_and_recomposes(scene):
    result = run_cli(scene, "--format", "json")
    assert result.returncode == 0, result.stderr
    records = json.loads(result.stdout)
    truth = oracle(scene)
    assert [r["prim"] for r in records] == list(truth)
    for rec in records:
        local, world = truth[rec["prim"]]
        np.testing.assert_allclose(rec["local"], local, atol=1e-12)
        np.testing.assert_allclose(rec["world"], world, atol=1e-12)
        recomposed = compose_matrix(
            translate=np.array(rec["translate"]),
            rotate=np.array(rec["rotate"]),
            order=rec["rotation_order"],
            scale=np.array(rec["scale"]),
            shear=np.array(rec["shear"]),
        )
        np.testing.assert_allclose(recomposed, local, atol=1e-9)
        np.testing.assert_allclose(rec["determinant"], np.linalg.det(local[:3, :3]), atol=1e-9)
        q = np.array(rec["quaternion"])
        assert abs(np.linalg.norm(q) - 1) < 1e-12
    by_prim = {r["prim"]: r for r in records}
    assert by_prim["/Root/A"]["rotation_order"] == "ZXY"
    np.testing.assert_allclose(by_prim["/Root/A"]["rotate"], [10, 20, 30], atol=1e-9)
    np.testing.assert_allclose(by_prim["/Root/A"]["scale"], [2, 0.5, 1.5], atol=1e-9)
    assert by_prim["/Root/A/B"]["determinant"] < 0
    assert by_prim["/Root/C"]["shear_angle"] > 20
    assert by_prim["/Root"]["shear_angle"] == pytest.approx(0, abs=1e-9)


def test_prim_order_and_time(scene):
    result = run_cli(scene, "--prim", "/Root/D", "--prim", "/Root/A", "--order", "xyz", "--time", "10", "--format", "json")
    assert result.returncode == 0, result.stderr
    records = json.loads(result.stdout)
    assert [r["prim"] for r in records] == ["/Root/D", "/Root/A"]
    assert all(r["rotation_order"] == "XYZ" and r["time"] == 10 for r in records)
    truth = oracle(scene, 10)
    np.testing.assert_allclose(records[0]["local"], truth["/Root/D"][0], atol=1e-12)
    np.testing.assert_allclose(records[0]["rotate"], [0, 90, 0], atol=1e-9)


def test_text_is_aligned_blocks(scene):
    result = run_cli(scene, "--prim", "/Root/A")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0].startswith("/Root/A  @default")
    assert any(line.strip().startswith("rotateZXY") for line in lines)
    three_vectors = [line for line in lines if line.split() and line.split()[0] in {"translate", "rotateZXY", "scale"}]
    assert len(three_vectors) == 3
    assert len({len(line) for line in three_vectors}) == 1  # right-aligned columns
    assert "-0 " not in result.stdout and "e-15" not in result.stdout  # no rounding noise


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["/nonexistent/file.usda"], "file.usda"),
        (["{scene}", "--prim", "/Nope"], "/Nope: no such prim"),
        (["{scene}", "--prim", "/Root/Scope"], "/Root/Scope: prim of type Scope is not Xformable"),
        (["{scene}", "--order", "ABC"], "invalid choice"),
    ],
)
def test_errors_exit_2_with_one_line(scene, args, needle):
    result = run_cli(*[a.format(scene=scene) for a in args])
    assert result.returncode == 2
    assert needle in result.stderr
    assert "Traceback" not in result.stderr
    assert result.stdout == ""


def test_unreadable_file(tmp_path):
    bad = tmp_path / "garbage.usda"
    bad.write_bytes(b"\x00\x01 not usd at all \xff")
    result = run_cli(str(bad))
    assert result.returncode == 2
    assert str(bad) in result.stderr and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
