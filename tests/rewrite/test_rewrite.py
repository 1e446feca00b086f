"""rewrite_file on generated scenes: usd-core's XformCache world of every target equals the
request, and every untouched prim keeps its world."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pxr import Gf, Sdf, Usd, UsdGeom

from tests.rewrite.scenes import (
    animated_scene,
    deep_scene,
    nested_scene,
    rigid,
    scaled_rigid,
    sheared_scene,
    world,
    worlds,
)
from usd_xform.errors import TargetError, UsageError
from usd_xform.rewrite import RewriteReport, TargetsSpec, rewrite_file, rewrite_stage

TOL = 1e-9


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _followers(paths, targets) -> set[str]:
    """Prims that move with a target (the targets and their descendants)."""
    return {p for p in paths if any(p == t or p.startswith(t + "/") for t in targets)}


def _assert_unchanged(before: dict, after: dict, skip: set[str], tolerance: float = 1e-12) -> None:
    for path, old in before.items():
        if path not in skip:
            assert np.max(np.abs(after[path] - old)) <= tolerance, f"{path} moved"


def test_deep_scene_mixed_stacks_parent_and_descendant_targets(tmp_path):
    stage, chain = deep_scene(tmp_path / "deep.usda")
    before = worlds(stage)
    rng = np.random.default_rng(7)
    picks = [chain[1], chain[3], chain[4], chain[7], "/World/L0/L1/L2/Group/InScope"]
    requested = {p: scaled_rigid(rng) for p in picks}
    spec = {"targets": [{"prim": p, "world": m.tolist()} for p, m in reversed(requested.items())]}
    out = tmp_path / "out.usda"
    report = rewrite_file(tmp_path / "deep.usda", spec, output=out)
    assert isinstance(report, RewriteReport)
    assert [t.prim for t in report.targets] == sorted(picks), "parents are solved first"
    result = Usd.Stage.Open(str(out))
    after = worlds(result)
    for path, m in requested.items():
        assert np.max(np.abs(after[path] - m)) <= TOL * 50, path
    for t in report.targets:
        original = [str(x) for x in UsdGeom.Xformable(stage.GetPrimAtPath(t.prim)).GetXformOpOrderAttr().Get()]
        assert t.op_form == "preserve" and t.fallback is None, (t.prim, t.fallback)
        if any("scale" in op or "transform" in op for op in original):
            assert t.ops == original
        else:  # a scaled target needs a scale op: added after the rotation
            assert [op for op in t.ops if op != "xformOp:scale"] == original and t.ops[-1] == "xformOp:scale"
        assert t.residual_world_error <= TOL * 50
    _assert_unchanged(before, after, _followers(before, picks))
    assert report.max_residual_world_error == max(t.residual_world_error for t in report.targets)


def test_keep_children_keeps_every_descendant_in_place(tmp_path):
    stage, chain = deep_scene(tmp_path / "deep.usda", seed=3)
    before = worlds(stage)
    target = rigid(np.random.default_rng(1))
    spec = {"targets": [{"prim": chain[2], "world": target.tolist()}]}
    out = tmp_path / "kept.usdc"
    report = rewrite_file(tmp_path / "deep.usda", spec, output=out, keep_children=True)
    after = worlds(Usd.Stage.Open(str(out)))
    assert np.max(np.abs(after[chain[2]] - target)) <= TOL * 50
    _assert_unchanged(before, after, {chain[2]}, tolerance=1e-9)
    kept = {c.prim for c in report.children}
    assert kept == {chain[3], f"{chain[2]}/Sib3", f"{chain[2]}/Group/InScope"}, "nearest Xformables, through Scopes"
    assert all(c.residual_world_error <= TOL * 50 for c in report.children)


def test_children_follow_by_default(tmp_path):
    stage, chain = deep_scene(tmp_path / "deep.usda", seed=4)
    before = worlds(stage)
    target = rigid(np.random.default_rng(2))
    delta = np.linalg.inv(before[chain[2]]) @ target
    report = rewrite_file(tmp_path / "deep.usda", {"targets": [{"prim": chain[2], "world": target.tolist()}]},
                          output=tmp_path / "o.usda")
    after = worlds(Usd.Stage.Open(str(tmp_path / "o.usda")))
    for path in _followers(before, [chain[2]]) - {chain[2]}:
        # a descendant's world is (its world relative to the target) @ the target's new world
        assert np.max(np.abs(after[path] - before[path] @ delta)) <= 1e-8, path
    assert not report.children


def test_non_uniform_parent_shear_falls_back_to_matrix(tmp_path):
    sheared_scene(tmp_path / "s.usda")
    target = np.eye(4)
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    target[:2, :2] = [[c, s], [-s, c]]
    target[3, :3] = (2, 2, 2)
    report = rewrite_file(tmp_path / "s.usda", {"targets": [{"prim": "/Parent/Child", "world": target.tolist()}]},
                          output=tmp_path / "o.usda")
    (result,) = report.targets
    assert result.op_form == "matrix" and "shear" in result.fallback
    assert result.ops == ["xformOp:transform"]
    stage = Usd.Stage.Open(str(tmp_path / "o.usda"))
    assert np.max(np.abs(world(stage, "/Parent/Child") - target)) <= TOL


def test_non_uniform_parent_without_rotation_keeps_the_stack(tmp_path):
    sheared_scene(tmp_path / "s.usda")
    target = np.eye(4)
    target[3, :3] = (4, 5, 6)
    report = rewrite_file(tmp_path / "s.usda", {"targets": [{"prim": "/Parent/Child", "world": target.tolist()}]},
                          output=tmp_path / "o.usda")
    assert report.targets[0].op_form == "preserve"
    stage = Usd.Stage.Open(str(tmp_path / "o.usda"))
    assert np.max(np.abs(world(stage, "/Parent/Child") - target)) <= TOL
    np.testing.assert_allclose(stage.GetPrimAtPath("/Parent/Child").GetAttribute("xformOp:scale").Get(),
                               (1, 1 / 3, 1), atol=1e-12)


def test_reset_xform_stack_local_is_world(tmp_path):
    sheared_scene(tmp_path / "s.usda")
    target = rigid(np.random.default_rng(9))
    report = rewrite_file(tmp_path / "s.usda", {"targets": [{"prim": "/Parent/Reset", "world": target.tolist()}]},
                          output=tmp_path / "o.usda")
    (result,) = report.targets
    assert result.op_form == "preserve" and result.ops[0] == "!resetXformStack!"
    assert np.max(np.abs(np.array(result.new_local) - target)) <= TOL
    stage = Usd.Stage.Open(str(tmp_path / "o.usda"))
    assert np.max(np.abs(world(stage, "/Parent/Reset") - target)) <= TOL


def test_animated_times_write_samples_and_leave_the_others(tmp_path):
    stage = animated_scene(tmp_path / "a.usda")
    times = [0.0, 5.0, 10.0, 15.0, 20.0]
    before = {t: worlds(stage, t) for t in times}
    target = rigid(np.random.default_rng(5))
    spec = {"targets": [{"prim": "/Root/Arm", "world": target.tolist()}], "time": [5, 15]}
    report = rewrite_file(tmp_path / "a.usda", spec, output=tmp_path / "o.usda")
    assert [t.time for t in report.targets] == [5.0, 15.0]
    result = Usd.Stage.Open(str(tmp_path / "o.usda"))
    for t in (5.0, 15.0):
        assert np.max(np.abs(world(result, "/Root/Arm", t) - target)) <= TOL
    for t in (0.0, 20.0):  # the arm's own samples
        _assert_unchanged(before[t], worlds(result, t), set())
    # between the new samples the arm interpolates towards them; nothing else moves
    _assert_unchanged(before[10.0], worlds(result, 10.0), {"/Root/Arm", "/Root/Arm/Hand"})
    arm = result.GetPrimAtPath("/Root/Arm")
    assert arm.GetAttribute("xformOp:rotateXYZ").GetTimeSamples() == [0, 5, 15, 20]
    assert arm.GetAttribute("xformOp:translate").GetTimeSamples() == [0, 5, 15, 20], "static op keyed, old value kept"


def test_time_all_uses_the_samples_of_the_prim_and_its_ancestors(tmp_path):
    stage = animated_scene(tmp_path / "a.usda")
    target = rigid(np.random.default_rng(6))
    spec = {"targets": [{"prim": "/Root/Arm/Hand", "world": target.tolist(), "time": "all"},
                        {"prim": "/Other", "world": target.tolist()}], "time": "all"}
    report = rewrite_file(tmp_path / "a.usda", spec, output=tmp_path / "o.usda")
    assert [(t.prim, t.time) for t in report.targets] == [
        ("/Other", None), ("/Root/Arm/Hand", 0.0), ("/Root/Arm/Hand", 10.0), ("/Root/Arm/Hand", 20.0)]
    result = Usd.Stage.Open(str(tmp_path / "o.usda"))
    for t in (0.0, 10.0, 20.0):
        assert np.max(np.abs(world(result, "/Root/Arm/Hand", t) - target)) <= TOL
    assert np.max(np.abs(world(result, "/Other") - target)) <= TOL


def test_animated_keep_children(tmp_path):
    stage = animated_scene(tmp_path / "a.usda")
    before = {t: world(stage, "/Root/Arm/Hand", t) for t in (0.0, 10.0, 20.0)}
    spec = {"targets": [{"prim": "/Root/Arm", "world": rigid(np.random.default_rng(8)).tolist()}], "time": "all"}
    report = rewrite_file(tmp_path / "a.usda", spec, output=tmp_path / "o.usda", keep_children=True)
    assert {(c.prim, c.time) for c in report.children} == {("/Root/Arm/Hand", t) for t in (0.0, 10.0, 20.0)}
    result = Usd.Stage.Open(str(tmp_path / "o.usda"))
    for t, old in before.items():
        assert np.max(np.abs(world(result, "/Root/Arm/Hand", t) - old)) <= TOL


def test_match_and_aim(tmp_path):
    stage, chain = deep_scene(tmp_path / "deep.usda", seed=5)
    before = worlds(stage)
    spec = {"targets": [
        {"prim": chain[5], "match": "/World/Sib0"},
        {"prim": "/World/L0/Sib1", "aim": {"at": chain[6], "aim_axis": "-Z", "up_axis": "+Y",
                                           "up": {"mode": "vector", "vector": [0, 0, 1]}}},
    ]}
    report = rewrite_file(tmp_path / "deep.usda", spec, output=tmp_path / "o.usda")
    result = Usd.Stage.Open(str(tmp_path / "o.usda"))
    after = worlds(result)
    assert np.max(np.abs(after[chain[5]] - before["/World/Sib0"])) <= TOL * 50
    aimed = after["/World/L0/Sib1"]
    direction = after[chain[6]][3, :3] - aimed[3, :3]
    minus_z = -aimed[2, :3] / np.linalg.norm(aimed[2, :3])
    assert np.allclose(minus_z, direction / np.linalg.norm(direction), atol=1e-9)
    assert np.allclose(aimed[3, :3], before["/World/L0/Sib1"][3, :3], atol=1e-9), "aim keeps the position"
    assert np.allclose(np.linalg.norm(aimed[:3, :3], axis=1), np.linalg.norm(before["/World/L0/Sib1"][:3, :3], axis=1))
    assert aimed[1, :3] @ np.array([0, 0, 1]) > 0, "up axis leans to the up vector"
    assert {t.kind for t in report.targets} == {"match", "aim"}


def test_match_sees_the_new_place_of_a_matched_target(tmp_path):
    stage, chain = deep_scene(tmp_path / "deep.usda", seed=6)
    target = rigid(np.random.default_rng(3))
    spec = {"targets": [{"prim": "/World/Sib0", "match": chain[4]},
                        {"prim": chain[1], "world": target.tolist()}]}
    report = rewrite_file(tmp_path / "deep.usda", spec, output=tmp_path / "o.usda")
    assert [t.prim for t in report.targets] == [chain[1], "/World/Sib0"]
    result = Usd.Stage.Open(str(tmp_path / "o.usda"))
    assert np.max(np.abs(world(result, "/World/Sib0") - world(result, chain[4]))) <= TOL * 50


@pytest.mark.parametrize("ops, expected", [("common", "common"), ("matrix", "matrix")])
def test_op_forms(tmp_path, ops, expected):
    stage, chain = deep_scene(tmp_path / "deep.usda", seed=8)
    target = rigid(np.random.default_rng(4))
    report = rewrite_file(tmp_path / "deep.usda", {"targets": [{"prim": chain[3], "world": target.tolist()}]},
                          output=tmp_path / "o.usda", ops=ops)
    assert report.targets[0].op_form == expected and report.ops == ops
    result = Usd.Stage.Open(str(tmp_path / "o.usda"))
    tolerance = 1e-4 if ops == "common" else TOL * 50  # XformCommonAPI's float3 rotate and scale
    assert np.max(np.abs(world(result, chain[3]) - target)) <= tolerance
    if ops == "common":
        assert report.targets[0].float_error is not None


def test_overlay_and_in_place(tmp_path):
    src = tmp_path / "a.usda"
    sheared_scene(src)
    digest = _digest(src)
    target = np.eye(4)
    target[3, :3] = (9, 9, 9)
    spec = TargetsSpec.model_validate({"targets": [{"prim": "/Parent/Child", "world": target.tolist()}]})
    report = rewrite_file(src, spec, output=tmp_path / "fix.usda", mode="overlay")
    assert _digest(src) == digest and report.mode == "overlay"
    layer = Sdf.Layer.FindOrOpen(str(tmp_path / "fix.usda"))
    assert list(layer.subLayerPaths) == ["./a.usda"]
    assert np.max(np.abs(world(Usd.Stage.Open(str(tmp_path / "fix.usda")), "/Parent/Child") - target)) <= TOL
    rewrite_file(src, spec, mode="in_place")
    assert np.max(np.abs(world(Usd.Stage.Open(Sdf.Layer.OpenAsAnonymous(str(src))), "/Parent/Child") - target)) <= TOL


def test_targets_from_a_json_file(tmp_path):
    sheared_scene(tmp_path / "a.usda")
    (tmp_path / "t.json").write_text(json.dumps({"targets": [{"prim": "/Parent", "match": "/Parent/Reset"}]}))
    report = rewrite_file(tmp_path / "a.usda", tmp_path / "t.json", output=tmp_path / "o.usda")
    assert report.targets[0].kind == "match"


@pytest.mark.parametrize("spec, match", [
    ({"targets": [{"prim": "/Nope", "world": np.eye(4).tolist()}]}, r"target 0: no prim at /Nope"),
    ({"targets": [{"prim": "/Parent/Child/Geo", "world": np.eye(4).tolist()}]}, r"target 0 \(/Parent/Child/Geo\): not an Xformable"),
    ({"targets": [{"prim": "/Parent", "match": "/Parent/Child"}]}, r"match target /Parent/Child is a descendant"),
    ({"targets": [{"prim": "/Parent", "aim": {"at": "/Parent"}}]}, r"aim target /Parent is the prim itself"),
    ({"targets": [{"prim": "/Flat/Child", "world": np.eye(4).tolist()}]}, r"target 0 \(/Flat/Child\).*parent world at time default is singular"),
    ({"targets": [{"prim": "/Parent", "world": np.eye(4).tolist()}, {"prim": "/Parent", "match": "/Flat"}]},
     r"already targeted at time default"),
    ({"targets": [{"prim": "relative", "world": np.eye(4).tolist()}]}, r"not an absolute prim path"),
])
def test_target_errors_name_the_target_and_edit_nothing(tmp_path, spec, match):
    src = tmp_path / "a.usda"
    stage = sheared_scene(src)
    UsdGeom.Scope.Define(stage, "/Parent/Child/Geo")
    flat = UsdGeom.Xform.Define(stage, "/Flat")
    flat.AddScaleOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(1, 0, 1))
    UsdGeom.Xform.Define(stage, "/Flat/Child")
    stage.GetRootLayer().Save()
    digest = _digest(src)
    with pytest.raises(TargetError, match=match):
        rewrite_file(src, spec, output=tmp_path / "o.usda")
    assert not (tmp_path / "o.usda").exists()
    assert _digest(src) == digest


def test_cycles_are_refused(tmp_path):
    stage, chain = deep_scene(tmp_path / "deep.usda")
    spec = {"targets": [{"prim": "/World/Sib0", "match": chain[1]}, {"prim": chain[0], "match": "/World/Sib0"}]}
    with pytest.raises(TargetError, match="cycle"):
        rewrite_stage(stage, spec)


@pytest.mark.parametrize("data, match", [
    ({"targets": []}, r"targets: .*at least 1"),
    ({"targets": [{"prim": "/A"}]}, r"targets\[0\]: .*exactly one of world, match, aim"),
    ({"targets": [{"prim": "/A", "world": [[1, 0, 0, 1], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}]}, "affine"),
    ({"targets": [{"prim": "/A", "world": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}]}, r"targets\[0\]\.world"),
    ({"targets": [{"prim": "/A", "match": "/B", "time": "some"}]}, r"targets\[0\]\.time"),
    ({"targets": [{"prim": "/A", "aim": {"at": [0, 0, 0], "aim_axis": "+Y", "up_axis": "-Y"}}]}, "different axes"),
    ({"targets": [{"prim": "/A", "aim": {"at": [0, 0, 0], "up": {"mode": "object"}}}]}, "needs 'object'"),
    ({"targets": [{"prim": "/A", "match": "/B", "colour": 1}]}, r"colour.*Extra inputs"),
])
def test_bad_targets_documents(tmp_path, data, match):
    sheared_scene(tmp_path / "a.usda")
    with pytest.raises(UsageError, match=match):
        rewrite_file(tmp_path / "a.usda", data, output=tmp_path / "o.usda")
    assert not (tmp_path / "o.usda").exists()


def test_usdz_input(tmp_path):
    from pxr import UsdUtils

    sheared_scene(tmp_path / "src.usda")
    assert UsdUtils.CreateNewUsdzPackage(str(tmp_path / "src.usda"), str(tmp_path / "pkg.usdz"))
    target = rigid(np.random.default_rng(10))
    report = rewrite_file(tmp_path / "pkg.usdz", {"targets": [{"prim": "/Parent/Reset", "world": target.tolist()}]},
                          output=tmp_path / "out.usdc")
    assert report.targets[0].op_form == "preserve"
    assert np.max(np.abs(world(Usd.Stage.Open(str(tmp_path / "out.usdc")), "/Parent/Reset") - target)) <= TOL


@pytest.mark.parametrize("up", [{"mode": "scene"}, {"mode": "object", "object": "/Other"},
                                {"mode": "object-rotation", "object": "/Other", "vector": [1, 0, 0]},
                                {"mode": "none"}])
def test_aim_up_modes_point_the_aim_axis_at_the_target(tmp_path, up):
    stage = animated_scene(tmp_path / "a.usda")
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    stage.GetRootLayer().Save()
    spec = {"targets": [{"prim": "/Root/Arm/Hand", "aim": {"at": [4, -6, 2], "aim_axis": "+Y", "up_axis": "+Z", "up": up}}],
            "time": 10}
    report = rewrite_file(tmp_path / "a.usda", spec, output=tmp_path / "o.usda")
    result = Usd.Stage.Open(str(tmp_path / "o.usda"))
    hand = world(result, "/Root/Arm/Hand", 10)
    direction = np.array([4, -6, 2]) - hand[3, :3]
    assert np.allclose(hand[1, :3] / np.linalg.norm(hand[1, :3]), direction / np.linalg.norm(direction), atol=1e-9)
    assert report.targets[0].residual_world_error <= TOL and not report.targets[0].aim_fallback
    if up["mode"] == "scene":
        assert hand[2, 2] > 0, "+Z leans to the stage's Z up"


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**31), keep_children=st.booleans(), picks=st.sets(st.integers(0, 5), min_size=1, max_size=4))
def test_random_hierarchies_and_targets(tmp_path_factory, seed, keep_children, picks):
    """Any subset of a mixed-stack chain, on rigid + uniformly scaled targets: usd-core's
    worlds match, and every prim that should not move does not."""
    directory = tmp_path_factory.mktemp("random")
    stage, chain = deep_scene(directory / "s.usda", depth=6, seed=seed)
    before = worlds(stage)
    rng = np.random.default_rng(seed)
    requested = {chain[i]: scaled_rigid(rng) for i in sorted(picks)}
    spec = {"targets": [{"prim": p, "world": m.tolist()} for p, m in requested.items()]}
    report = rewrite_file(directory / "s.usda", spec, output=directory / "o.usdc", keep_children=keep_children)
    after = worlds(Usd.Stage.Open(str(directory / "o.usdc")))
    for path, m in requested.items():
        assert np.max(np.abs(after[path] - m)) <= 1e-8, path
    assert all(t.fallback is None for t in report.targets)
    movers = set(requested) if keep_children else _followers(before, requested)
    _assert_unchanged(before, after, movers, tolerance=1e-8)


def test_overlay_with_a_shape_change_composes_to_the_target(tmp_path):
    src = tmp_path / "a.usda"
    sheared_scene(src)
    digest = _digest(src)
    target = np.eye(4)
    c, s = np.cos(np.radians(40)), np.sin(np.radians(40))
    target[:2, :2] = [[c, s], [-s, c]]
    report = rewrite_file(src, {"targets": [{"prim": "/Parent/Child", "world": target.tolist()}]},
                          output=tmp_path / "fix.usdc", mode="overlay")
    assert report.targets[0].op_form == "matrix" and "shear" in report.targets[0].fallback
    overlay = Sdf.Layer.FindOrOpen(str(tmp_path / "fix.usdc"))
    spec = overlay.GetPrimAtPath("/Parent/Child")
    assert spec.specifier == Sdf.SpecifierOver and set(spec.attributes.keys()) == {"xformOp:transform", "xformOpOrder"}
    assert np.max(np.abs(world(Usd.Stage.Open(str(tmp_path / "fix.usdc")), "/Parent/Child") - target)) <= TOL
    assert _digest(src) == digest


@pytest.mark.parametrize("mode", ["output", "overlay"])
def test_every_tenth_prim_of_a_deep_stage(tmp_path, mode):
    """Targets on every 10th prim of a randomly nested stage, so that many have targeted
    ancestors (whose new stacks, some of them transform ops added after a weaker
    layer's ops, are the parents the targets below are solved against): usd-core's
    world of every target is its request, and every authored matrix is exactly affine."""
    stage, paths = nested_scene(tmp_path / "s.usdc")
    rng = np.random.default_rng(5)
    requested = {p: scaled_rigid(rng) for p in paths[::10]}
    spec = {"targets": [{"prim": p, "world": m.tolist()} for p, m in requested.items()]}
    out = tmp_path / "o.usdc"
    report = rewrite_file(tmp_path / "s.usdc", spec, output=out, mode=mode)
    targeted_above = [p for p in requested if any(p.startswith(q + "/") for q in requested)]
    assert len(targeted_above) >= len(requested) // 3
    assert {r.op_form for r in report.targets} >= {"preserve", "matrix"}
    result = Usd.Stage.Open(str(out))
    cache = UsdGeom.XformCache()
    for path, m in requested.items():
        got = np.array(cache.GetLocalToWorldTransform(result.GetPrimAtPath(path)))
        assert np.max(np.abs(got - m)) <= 1e-9 * max(1.0, np.abs(m).max()), path
    layer = Sdf.Layer.FindOrOpen(str(out))
    for path in requested:
        for name in ("xformOp:transform", "xformOp:transform:remainder"):
            attr = layer.GetAttributeAtPath(f"{path}.{name}")
            if attr is not None and attr.default is not None:
                assert np.array(attr.default)[:, 3].tolist() == [0, 0, 0, 1], f"{path}.{name}"
