"""Units and up axis across composition (XF021 layer-units-mismatch, XF022
layer-up-axis-mismatch, XF023 invalid-stage-metrics) on generated shots: what each
scene gives before, what ``--fix --unsafe-fixes`` writes, and that afterwards
``UsdGeom.BBoxCache`` puts every asset at its own size in metres with its up axis up
(within 1e-9 relative), placements unchanged, and a second fix finds nothing."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom

from usd_xform.check import CheckOptions, FixOptions, check_file
from usd_xform.xmath import up_axis_rotation, up_vector

from .units_scenes import (
    corrective,
    layer_with_metrics,
    own_bounds_m,
    place,
    translate,
    world_bounds_m,
    write_asset,
    write_shot,
)

RULES = ["layer-units-mismatch", "layer-up-axis-mismatch", "invalid-stage-metrics"]
CODES = {"layer-units-mismatch": "XF021", "layer-up-axis-mismatch": "XF022", "invalid-stage-metrics": "XF023"}


def _check(path, fix=None):
    return check_file(path, CheckOptions(select=RULES), fix)


def _found(report) -> list[tuple[str, str]]:
    return [(f.code, f.prim) for f in report.findings]


def _fix(path, out, mode="output"):
    report = _check(path, FixOptions(mode=mode, output=None if mode == "in_place" else str(out), unsafe=True))
    assert report.error is None, report.error
    return report


def _expected_bounds(asset, shot_up: str, offset_m) -> np.ndarray:
    """The asset's own box in metres turned so its up axis is ``shot_up``, moved by ``offset_m``."""
    box, asset_up = own_bounds_m(asset)
    lo, hi = np.array(box.GetMin()), np.array(box.GetMax())
    corners = np.array([[(lo, hi)[i >> k & 1][k] for k in range(3)] for i in range(8)])
    turned = corners @ up_axis_rotation(asset_up, shot_up) + np.asarray(offset_m, dtype=float)
    return np.array([turned.min(axis=0), turned.max(axis=0)])


def _assert_lands(out, prim, asset, offset_m):
    """``prim`` of the fixed stage ``out``: the asset's own bounds in metres, turned up, at ``offset_m``,
    and the asset's up axis along the stage's."""
    stage = Usd.Stage.Open(str(out))
    shot_up = UsdGeom.GetStageUpAxis(stage)
    got = world_bounds_m(stage, prim)
    want = _expected_bounds(asset, shot_up, offset_m)
    size = float(np.abs(want[1] - want[0]).max())
    np.testing.assert_allclose(np.array([got.GetMin(), got.GetMax()]), want, rtol=0, atol=1e-9 * size)
    world = np.array(UsdGeom.Xformable(stage.GetPrimAtPath(prim)).ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
    asset_up = UsdGeom.GetStageUpAxis(Usd.Stage.Open(str(asset)))
    pointing = up_vector(asset_up) @ world[:3, :3]
    np.testing.assert_allclose(pointing / np.linalg.norm(pointing), up_vector(shot_up), atol=1e-9)


def _translation(path, prim):
    stage = Usd.Stage.Open(str(path))
    return np.array(UsdGeom.Xformable(stage.GetPrimAtPath(prim)).ComputeLocalToWorldTransform(Usd.TimeCode.Default()))[3, :3]


@pytest.fixture
def assets(tmp_path):
    return {
        "m_y": write_asset(tmp_path / "chair_m.usda", 1.0, "Y"),
        "cm_y": write_asset(tmp_path / "lamp_cm.usda", 0.01, "Y"),
        "cm_z": write_asset(tmp_path / "robot_z.usda", 0.01, "Z"),
        "m_z": write_asset(tmp_path / "crate_m_z.usda", 1.0, "Z"),
        "bare": write_asset(tmp_path / "bare.usda", None, None),
    }


def test_metre_asset_in_a_centimetre_shot_uncorrected_corrected_and_wrongly_corrected(tmp_path, assets):
    shot = write_shot(tmp_path / "shot.usda", 0.01, "Y", [
        ("/Shot/Plain", assets["m_y"], "reference", translate(100, 0, 0)),
        ("/Shot/Done", assets["m_y"], "reference", corrective(100.0, t=(0, 0, 300))),
        ("/Shot/Wrong", assets["m_y"], "reference", corrective(0.01, t=(0, 50, 0))),
        ("/Shot/Same", assets["cm_y"], "reference", translate(1, 2, 3)),
    ])
    before = _check(shot)
    assert _found(before) == [("XF021", "/Shot/Plain"), ("XF021", "/Shot/Wrong")]
    plain, wrong = before.findings
    assert "is in 1 m/unit" in plain.message and "0.01 m/unit (not authored" not in plain.message
    assert "0.01 times its real size" in plain.message and "0.0001 times" in wrong.message
    assert plain.data["target_meters_per_unit"] == 1.0 and plain.data["introducing_meters_per_unit"] == 0.01
    assert plain.data["corrective"] == {"xformOp:scale:unitsResolve": [100.0, 100.0, 100.0]}
    assert plain.data["arc"] == "reference" and plain.data["asset"] == str(assets["m_y"])
    assert plain.layer == str(shot)
    placed = {p: _translation(shot, p) for p in ("/Shot/Plain", "/Shot/Done", "/Shot/Wrong")}

    out = tmp_path / "fixed.usda"
    fixed = _fix(shot, out)
    assert [(f.code, f.prim) for f in fixed.fixed] == _found(before) and fixed.findings == []
    stage = Usd.Stage.Open(str(out))
    order = UsdGeom.Xformable(stage.GetPrimAtPath("/Shot/Wrong")).GetXformOpOrderAttr().Get()
    assert list(order) == ["xformOp:translate", "xformOp:scale:unitsResolve"]  # replaced, not stacked
    for prim, offset in (("/Shot/Plain", (1, 0, 0)), ("/Shot/Done", (0, 0, 3)), ("/Shot/Wrong", (0, 0.5, 0))):
        _assert_lands(out, prim, assets["m_y"], offset)
        np.testing.assert_array_equal(_translation(out, prim), placed[prim])
    assert _check(out).findings == []
    again = _fix(out, tmp_path / "again.usda")
    assert again.fixed == [] and again.findings == []


@pytest.mark.parametrize("asset_key, shot_up, angle", [("cm_z", "Y", -90.0), ("cm_y", "Z", 90.0)])
def test_up_axis_into_the_other_and_back(tmp_path, assets, asset_key, shot_up, angle):
    turn = place((10, 20, 30), 30.0, shot_up)
    shot = write_shot(tmp_path / "shot.usda", 0.01, shot_up, [
        ("/Shot/Placed", assets[asset_key], "reference", translate(10, 20, 30)),
        ("/Shot/Turned", assets[asset_key], "reference", turn),
    ])
    before = _check(shot)
    assert _found(before) == [("XF022", "/Shot/Placed"), ("XF022", "/Shot/Turned")]
    assert before.findings[0].data["corrective"] == {"xformOp:rotateX:unitsResolve": angle}
    assert "lies on its side" in before.findings[0].message
    out = tmp_path / "fixed.usdc"
    fixed = _fix(shot, out)
    assert len(fixed.fixed) == 2 and fixed.findings == []
    _assert_lands(out, "/Shot/Placed", assets[asset_key], (0.1, 0.2, 0.3))
    stage = Usd.Stage.Open(str(out))
    turned = UsdGeom.Xformable(stage.GetPrimAtPath("/Shot/Turned"))
    assert list(turned.GetXformOpOrderAttr().Get())[-1] == "xformOp:rotateX:unitsResolve"
    world = np.array(turned.ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
    up = up_vector("Z" if shot_up == "Y" else "Y") @ world[:3, :3]
    np.testing.assert_allclose(up, up_vector(shot_up), atol=1e-12)  # its up axis up, its turn about up kept
    np.testing.assert_allclose(world[3, :3], (10, 20, 30), atol=1e-12)
    assert _fix(out, tmp_path / "again.usdc").fixed == []


def test_payloads_and_both_metrics_at_once_in_an_overlay(tmp_path, assets):
    shot = write_shot(tmp_path / "shot.usda", 1.0, "Y", [("/Shot/Robot", assets["cm_z"], "payload", translate(1, 0, 2))])
    before = _check(shot)
    assert _found(before) == [("XF021", "/Shot/Robot"), ("XF022", "/Shot/Robot")]
    assert all(f.data["arc"] == "payload" for f in before.findings)
    source = shot.read_bytes()
    overlay = tmp_path / "overlay.usda"
    fixed = _fix(shot, overlay, mode="overlay")
    assert len(fixed.fixed) == 2 and fixed.findings == [] and shot.read_bytes() == source
    _assert_lands(overlay, "/Shot/Robot", assets["cm_z"], (1, 0, 2))
    stage = Usd.Stage.Open(str(overlay))
    order = stage.GetPrimAtPath("/Shot/Robot").GetAttribute("xformOpOrder").Get()
    assert list(order) == ["xformOp:translate", "xformOp:scale:unitsResolve", "xformOp:rotateX:unitsResolve"]
    assert _check(overlay).findings == []


def _nested_asset(tmp_path, part, with_corrective: bool):
    """An asset in metres (Y-up) whose /Asset/Part references a centimetre part."""
    def extra(stage):
        xform = UsdGeom.Xform.Define(stage, "/Asset/Part")
        xform.GetPrim().GetReferences().AddReference(str(part))
        xform.AddTranslateOp().Set(Gf.Vec3d(0.5, 0, 0))
        if with_corrective:
            xform.AddScaleOp(UsdGeom.XformOp.PrecisionDouble, "unitsResolve").Set(Gf.Vec3d(0.01, 0.01, 0.01))
    name = "set_ok.usda" if with_corrective else "set_bad.usda"
    return write_asset(tmp_path / name, 1.0, "Y", extra=extra)


def test_nested_arcs_are_judged_against_the_stack_that_introduced_them(tmp_path, assets):
    good = _nested_asset(tmp_path, assets["cm_y"], with_corrective=True)
    bad = _nested_asset(tmp_path, assets["cm_y"], with_corrective=False)
    shot = write_shot(tmp_path / "shot.usda", 1.0, "Y", [
        ("/Shot/Good", good, "reference", translate(0, 0, 4)),
        ("/Shot/Bad", bad, "reference", translate(0, 0, 8)),
    ])
    before = _check(shot)
    assert _found(before) == [("XF021", "/Shot/Bad/Part")]
    (nested,) = before.findings
    assert nested.layer == str(bad) and nested.data["introduced_by"] == str(bad)
    assert nested.data["introducing_layer_stack"] == str(bad) and nested.data["corrective"] == {
        "xformOp:scale:unitsResolve": [0.01, 0.01, 0.01]}
    out = tmp_path / "fixed.usda"
    fixed = _fix(shot, out)
    assert len(fixed.fixed) == 1 and fixed.findings == []
    _assert_lands(out, "/Shot/Bad/Part", assets["cm_y"], (0.5, 0, 8))
    _assert_lands(out, "/Shot/Good/Part", assets["cm_y"], (0.5, 0, 4))
    stage = Usd.Stage.Open(str(out))
    spec = stage.GetRootLayer().GetPrimAtPath("/Shot/Bad/Part")
    assert spec.specifier.displayName == "Over" and bad.read_text().count("unitsResolve") == 0  # asset untouched
    assert _fix(out, tmp_path / "again.usda").fixed == []


def test_fallback_metrics_count_and_the_message_says_so(tmp_path, assets):
    shot = write_shot(tmp_path / "shot.usda", 1.0, "Z", [("/Shot/Bare", assets["bare"], "reference", None)])
    before = _check(shot)
    assert _found(before) == [("XF021", "/Shot/Bare"), ("XF022", "/Shot/Bare")]
    units, up = before.findings
    assert "0.01 m/unit (not authored: USD's fallback)" in units.message
    assert "Y-up (not authored: USD's fallback)" in up.message
    assert units.data["target_meters_per_unit_authored"] is False and units.data["introducing_meters_per_unit_authored"]
    fixed = _fix(shot, tmp_path / "fixed.usda")
    assert fixed.findings == []
    _assert_lands(tmp_path / "fixed.usda", "/Shot/Bare", assets["bare"], (0, 0, 0))
    # both sides unauthored: the same fallbacks, nothing to report
    same = write_shot(tmp_path / "same.usda", None, None, [("/Shot/Bare", assets["bare"], "reference", None)])
    assert _check(same).findings == []


def test_instanceable_references_group_into_one_finding_and_are_all_fixed(tmp_path, assets):
    arcs = [(f"/Shot/Tree_{i}", assets["m_y"], "instanceable", translate(100 * i, 0, 0)) for i in range(7)]
    shot = write_shot(tmp_path / "shot.usda", 0.01, "Y", arcs)
    (grouped,) = _check(shot).findings
    assert grouped.prim == "/Shot/Tree_0" and grouped.data["instances"] == 7
    assert grouped.data["instance_paths"] == [f"/Shot/Tree_{i}" for i in range(5)]
    assert grouped.data["arc_prims"] == [f"/Shot/Tree_{i}" for i in range(7)]
    out = tmp_path / "fixed.usda"
    assert len(_fix(shot, out).fixed) == 1
    for i in range(7):
        _assert_lands(out, f"/Shot/Tree_{i}", assets["m_y"], (i, 0, 0))
    assert _check(out).findings == []


def test_a_sublayer_in_other_units_is_reported_on_the_layer_without_a_fix(tmp_path):
    metres = layer_with_metrics(tmp_path / "layout_m.usda", 1.0, "Y", 'def Xform "Shot"\n{\n}\n')
    decimetres = layer_with_metrics(tmp_path / "fx_dm.usda", 0.1, "Y")
    shot = layer_with_metrics(tmp_path / "shot.usda", 0.01, "Y")
    shot.write_text(shot.read_text().replace(")\n", f"    subLayers = [@{metres.name}@, @{decimetres.name}@]\n)\n", 1))
    before = _check(shot)
    assert _found(before) == [("XF021", "/"), ("XF021", "/")]
    assert {f.data["asset"] for f in before.findings} == {str(metres), str(decimetres)}
    assert all("no prim can hold a corrective" in f.message for f in before.findings)
    after = _fix(shot, tmp_path / "fixed.usda")
    assert after.fixed == [] and len(after.findings) == 2


@pytest.mark.parametrize("mpu, up, problem", [
    (None, "X", "upAxis 'X' is neither"),
    (None, "invalid", "upAxis 'invalid'"),
    (0, None, "metersPerUnit 0"),
    (-1, "Z", "metersPerUnit -1"),
])
def test_invalid_metadata_of_the_stage(tmp_path, mpu, up, problem):
    stage = layer_with_metrics(tmp_path / "bad.usda", mpu, up, 'def Xform "Root"\n{\n}\n')
    (finding,) = _check(stage).findings
    assert finding.code == "XF023" and finding.prim == "/" and problem in finding.message


def test_invalid_metadata_of_a_referenced_asset_is_reported_at_the_arc_not_compared(tmp_path):
    asset = layer_with_metrics(tmp_path / "asset.usda", float("inf"), "Y", 'def Xform "A"\n{\n}\n')
    asset.write_text(asset.read_text().replace("inf", "inf\n    defaultPrim = \"A\""))
    shot = write_shot(tmp_path / "shot.usda", 1.0, "Y", [(f"/Shot/R{i}", asset, "reference", None) for i in range(3)])
    before = _check(shot)
    assert [(f.code, f.prim) for f in before.findings] == [(c, f"/Shot/R{i}") for i in range(3) for c in ["XF023"]]
    assert "metersPerUnit inf is not a finite number" in before.findings[0].message


def test_cli_fix_reports_and_exit_codes(tmp_path, assets):
    shot = write_shot(tmp_path / "shot.usda", 0.01, "Y", [("/Shot/Plain", assets["m_z"], "reference", translate(100, 0, 0))])
    run = subprocess.run([sys.executable, "-m", "usd_xform", "check", str(shot), "--select", ",".join(CODES.values())],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 1 and "XF021" in run.stdout and "XF022" in run.stdout and "Traceback" not in run.stderr
    out = tmp_path / "out.usda"
    safe_only = subprocess.run([sys.executable, "-m", "usd_xform", "check", str(shot), "--fix", "-o", str(out)],
                               capture_output=True, text=True, timeout=120)
    assert safe_only.returncode == 1 and "XF021" in safe_only.stdout  # an unsafe fix needs --unsafe-fixes
    fixed = subprocess.run([sys.executable, "-m", "usd_xform", "check", str(shot), "--fix", "--unsafe-fixes", "-o", str(out)],
                           capture_output=True, text=True, timeout=120)
    assert fixed.returncode == 0, fixed.stdout + fixed.stderr
    assert "fixed 2 finding(s)" in fixed.stderr
    _assert_lands(out, "/Shot/Plain", assets["m_z"], (1, 0, 0))


@pytest.mark.corpus
def test_the_corpus_mixes_no_metrics(corpus):
    """Every arc of the corpus (usd-wg's simpleAssetScene: 539 references, each asset's payload,
    sublayer and nested reference; maya-usd's point-instanced CubeModel references; the usd-wg
    transform tests' axis.usda) joins two layer stacks that both author 0.01 m/unit and the same
    up axis: the walk sees them, and none is reported."""
    from usd_xform.read import open_stage
    from usd_xform.read.metrics import read_metrics

    scene = corpus / "usdwg/intent-vfx/scenes/simpleAssetScene.usd"
    metrics = read_metrics(open_stage(str(scene)))
    kinds = [a.kind for a in metrics.arcs]
    assert kinds.count("reference") == 2 * 539 and kinds.count("payload") == 539 and kinds.count("sublayer") == 539
    assert all(a.target.meters_per_unit == a.introducing.meters_per_unit == 0.01 for a in metrics.arcs)
    assert all(a.target.authored_meters_per_unit is not None for a in metrics.arcs)
    run = subprocess.run([sys.executable, "-m", "usd_xform", "check", str(corpus), "--select", ",".join(CODES.values()),
                          "--format", "json", "--jobs", "2"], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert '"findings":[]' in run.stdout.replace(" ", "")


def _arcs(stage_path, traverse):
    from usd_xform.read import open_stage
    from usd_xform.read.metrics import read_metrics

    return read_metrics(open_stage(str(stage_path)), traverse=traverse).arcs


def test_the_arcs_found_from_the_specs_are_those_of_a_traversal(tmp_path, assets, corpus):
    """The specs' walk (mapped through each arc) and the traversal of every prim find the same
    arcs: nested, instanced, payloads, variants, and the corpus's scenes."""
    nested = _nested_asset(tmp_path, assets["cm_y"], with_corrective=False)
    shot = write_shot(tmp_path / "shot.usda", 1.0, "Y", [
        ("/Shot/N", nested, "reference", None), ("/Shot/P", assets["cm_z"], "payload", None),
        *[(f"/Shot/I{i}", nested, "instanceable", None) for i in range(3)]])
    stage = Usd.Stage.Open(str(shot))
    variants = stage.GetPrimAtPath("/Shot/N").GetVariantSets().AddVariantSet("look")
    variants.AddVariant("big")
    variants.SetVariantSelection("big")
    with variants.GetVariantEditContext():
        UsdGeom.Xform.Define(stage, "/Shot/N/V").GetPrim().GetReferences().AddReference(str(assets["m_z"]))
    stage.GetRootLayer().Save()
    files = [shot, corpus / "usdwg/intent-vfx/scenes/simpleAssetScene.usd",
             corpus / "mayausd/test/testSamples/pointInstances/PointInstancer_Grid_14.usda"]
    for path in files:
        fast = _arcs(path, traverse=False)
        assert fast and fast == _arcs(path, traverse=True), path
    assert {a.prim for a in _arcs(shot, False)} >= {"/Shot/N", "/Shot/N/Part", "/Shot/N/V", "/Shot/I2/Part"}


def test_inherited_arcs_are_found_by_the_traversal(tmp_path, assets):
    shot = write_shot(tmp_path / "shot.usda", 1.0, "Y", [])
    stage = Usd.Stage.Open(str(shot))
    klass = stage.CreateClassPrim("/_Tree")
    klass.GetReferences().AddReference(str(assets["cm_y"]))
    tree = UsdGeom.Xform.Define(stage, "/Shot/Tree").GetPrim()
    tree.GetInherits().AddInherit("/_Tree")
    stage.GetRootLayer().Save()
    assert "/Shot/Tree" in {f.prim for f in _check(shot).findings}


def test_a_value_clip_in_other_units_is_reported_at_its_prim_without_a_fix(tmp_path):
    clip = Usd.Stage.CreateNew(str(tmp_path / "clip_m.usda"))
    clip.SetMetadata("metersPerUnit", 1.0)
    UsdGeom.Xform.Define(clip, "/Clip").AddTranslateOp().Set(Gf.Vec3d(1, 0, 0), 1.0)
    clip.GetRootLayer().Save()
    shot = write_shot(tmp_path / "shot.usda", 0.01, "Y", [])
    stage = Usd.Stage.Open(str(shot))
    prim = UsdGeom.Xform.Define(stage, "/Shot/Animated").GetPrim()
    clips = Usd.ClipsAPI(prim)
    clips.SetClipAssetPaths([Sdf.AssetPath("./clip_m.usda")])
    clips.SetClipPrimPath("/Clip")
    clips.SetClipActive([(1.0, 0)])
    clips.SetClipTimes([(1.0, 1.0)])
    stage.GetRootLayer().Save()
    (finding,) = _check(shot).findings
    assert (finding.code, finding.prim, finding.data["arc"]) == ("XF021", "/Shot/Animated", "clip")
    assert finding.data["asset"] == str(tmp_path / "clip_m.usda") and "value clip" in finding.message
    assert _fix(shot, tmp_path / "fixed.usda").fixed == []


def test_a_nested_arc_inside_instanceable_assets_is_one_finding_the_asset_must_fix(tmp_path, assets):
    bad = _nested_asset(tmp_path, assets["cm_y"], with_corrective=False)
    shot = write_shot(tmp_path / "shot.usda", 1.0, "Y", [(f"/Shot/I{i}", bad, "instanceable", None) for i in range(4)])
    (finding,) = _check(shot).findings
    assert (finding.code, finding.prim) == ("XF021", "/Shot/I0/Part") and finding.data["instances"] == 4
    assert finding.layer == str(bad)
    after = _fix(shot, tmp_path / "fixed.usda")
    assert after.fixed == [] and [(f.code, f.prim) for f in after.findings] == [("XF021", "/Shot/I0/Part")]
