"""``usd-xform units``: an asset's own metrics converted, every world-space point kept in
place in metres (BBoxCache before and after, within 1e-9 relative), as a real subprocess."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom

from tests.check.units_scenes import write_asset, write_shot, translate
from usd_xform.xmath import up_axis_rotation


def _units(*args):
    return subprocess.run([sys.executable, "-m", "usd_xform", "units", *map(str, args)], capture_output=True, text=True,
                          timeout=120)


def _box_m(path, prim):
    stage = Usd.Stage.Open(str(path))
    box = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_]).ComputeWorldBound(
        stage.GetPrimAtPath(prim)).ComputeAlignedRange()
    mpu = UsdGeom.GetStageMetersPerUnit(stage)
    return np.array([box.GetMin(), box.GetMax()]) * mpu, UsdGeom.GetStageUpAxis(stage)


def _turned(box, R):
    corners = np.array([[box[i >> k & 1][k] for k in range(3)] for i in range(8)]) @ R
    return np.array([corners.min(axis=0), corners.max(axis=0)])


@pytest.mark.parametrize("mpu, up", [(1.0, "Y"), (0.01, "Z"), (1.0, "Z")])
def test_every_point_keeps_its_place_in_metres(tmp_path, mpu, up):
    def ops(root):
        root.AddTranslateOp().Set(Gf.Vec3d(30, 40, 50))
        root.AddRotateYOp().Set(20.0)
    asset = write_asset(tmp_path / "asset.usda", 0.01, "Y", root_ops=ops)
    source = asset.read_bytes()
    before, _ = _box_m(asset, "/Asset")
    out = tmp_path / "converted.usdc"
    run = _units(asset, "--meters-per-unit", mpu, "--up-axis", up, "-o", out, "--format", "json")
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout)
    assert report["before"] == {"meters_per_unit": 0.01, "up_axis": "Y"}
    assert report["after"] == {"meters_per_unit": mpu, "up_axis": up}
    assert [c["prim"] for c in report["corrected"]] == ["/Asset"]
    assert asset.read_bytes() == source
    after, got_up = _box_m(out, "/Asset")
    assert got_up == up
    want = _turned(before, up_axis_rotation("Y", up))
    np.testing.assert_allclose(after, want, rtol=0, atol=1e-9 * np.abs(want).max())
    stage = Usd.Stage.Open(str(out))
    order = list(UsdGeom.Xformable(stage.GetPrimAtPath("/Asset")).GetXformOpOrderAttr().Get())
    assert order[-2:] == ["xformOp:translate", "xformOp:rotateY"] and order[0].endswith(":unitsResolve")


def test_a_converted_asset_referenced_into_its_old_units_needs_the_corrective(tmp_path):
    asset = write_asset(tmp_path / "asset.usda", 0.01, "Y")
    converted = tmp_path / "asset_m.usda"
    assert _units(asset, "--meters-per-unit", 1, "--up-axis", "Y", "-o", converted).returncode == 0
    shot = write_shot(tmp_path / "shot.usda", 0.01, "Y", [("/Shot/A", converted, "reference", translate(0, 0, 0))])
    check = subprocess.run([sys.executable, "-m", "usd_xform", "check", str(shot), "--select", "XF021", "--format", "json"],
                           capture_output=True, text=True, timeout=120)
    (finding,) = json.loads(check.stdout)["findings"]
    assert finding["data"]["corrective"] == {"xformOp:scale:unitsResolve": [100.0, 100.0, 100.0]}


def test_overlay_and_in_place_and_bad_input(tmp_path):
    asset = write_asset(tmp_path / "asset.usda", 1.0, "Z")
    overlay = tmp_path / "overlay.usda"
    assert _units(asset, "--meters-per-unit", 0.01, "--up-axis", "Y", "--overlay", overlay).returncode == 0
    assert _box_m(overlay, "/Asset")[1] == "Y"
    before, _ = _box_m(asset, "/Asset")
    assert _units(asset, "--meters-per-unit", 0.01, "--up-axis", "Y", "--in-place").returncode == 0
    after, _ = _box_m(asset, "/Asset")
    np.testing.assert_allclose(after, _turned(before, up_axis_rotation("Z", "Y")), atol=1e-9 * np.abs(before).max())
    for args, message in (((asset, "--meters-per-unit", 0, "--up-axis", "Y", "-o", tmp_path / "x.usda"), "finite number > 0"),
                          ((asset, "--meters-per-unit", 1, "--up-axis", "Y"), "needs where to write"),
                          ((tmp_path / "missing.usda", "--meters-per-unit", 1, "--up-axis", "Y", "-o", tmp_path / "x.usda"),
                           "no such file")):
        run = _units(*args)
        assert run.returncode == 2 and message in run.stderr and "Traceback" not in run.stderr
        assert len(run.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.usda").exists()
    invalid = tmp_path / "invalid.usda"
    invalid.write_text('#usda 1.0\n(\n    upAxis = "X"\n)\ndef Xform "R"\n{\n}\n')
    run = _units(invalid, "--meters-per-unit", 1, "--up-axis", "Y", "-o", tmp_path / "y.usda")
    assert run.returncode == 2 and "are invalid" in run.stderr and not (tmp_path / "y.usda").exists()
