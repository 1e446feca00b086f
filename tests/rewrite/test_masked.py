"""rewrite_file composes only the prims its targets name (a population mask) and
writes through a work file: the result is what a rewrite on the whole stage writes."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom

from tests.rewrite.scenes import _stack, scaled_rigid, worlds
from usd_xform.errors import TargetError
from usd_xform.rewrite import rewrite_file, rewrite_stage
from usd_xform.rewrite.engine import _prims_named
from usd_xform.rewrite.targets import parse_targets

GROUPS, PER_GROUP = 8, 12


def _wide_scene(path) -> None:
    """``/World/G<g>/P<i>`` with mixed op stacks, a child under every fourth prim, an
    animated group, an instance of ``/Proto`` and an inactive prim."""
    rng = np.random.default_rng(11)
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    for g in range(GROUPS):
        group = UsdGeom.Xform.Define(stage, f"/World/G{g}")
        translate = group.AddTranslateOp()
        if g == 3:
            for frame, x in ((1.0, 0.0), (10.0, 4.0)):
                translate.Set(Gf.Vec3d(x, 1, 0), frame)
        else:
            translate.Set(Gf.Vec3d(g, 0, 0))
        group.AddScaleOp().Set(Gf.Vec3d(1.5))
        for i in range(PER_GROUP):
            _stack(UsdGeom.Xform.Define(stage, f"/World/G{g}/P{i}"), (g + i) % 5, rng)
            if i % 4 == 0:
                _stack(UsdGeom.Xform.Define(stage, f"/World/G{g}/P{i}/C"), i % 3, rng)
    UsdGeom.Xform.Define(stage, "/Proto/Part").AddTranslateOp().Set(Gf.Vec3d(0, 1, 0))
    instance = UsdGeom.Xform.Define(stage, "/World/Inst").GetPrim()
    instance.GetReferences().AddInternalReference("/Proto")
    instance.SetInstanceable(True)
    stage.GetPrimAtPath("/World/G6/P2").SetActive(False)
    stage.GetRootLayer().Save()


def _spec() -> dict:
    rng = np.random.default_rng(5)
    return {"targets": [
        {"prim": "/World/G0/P0", "world": scaled_rigid(rng).tolist()},
        {"prim": "/World/G1/P4", "world": scaled_rigid(rng).tolist()},
        {"prim": "/World/G2/P1", "match": "/World/G5/P7"},
        {"prim": "/World/G4/P8", "aim": {"at": "/World/G7/P3", "up": {"mode": "object", "object": "/World/G6/P5"}}},
        {"prim": "/World/G3/P0", "match": "/World/G0/P0/C", "time": "all"},
    ]}


def _text(layer: Sdf.Layer) -> str:
    text = layer.ExportToString()
    return text[text.index("\n"):]


def _without_paths(report) -> list[dict]:
    return [r.model_dump() for r in report]


@pytest.mark.parametrize("name, mode", [("o.usdc", "output"), ("o.usda", "output"), (None, "in_place")])
@pytest.mark.parametrize("keep_children", [False, True])
def test_the_masked_rewrite_writes_what_a_whole_stage_rewrite_writes(tmp_path, name, mode, keep_children):
    src = tmp_path / ("s.usda" if name == "o.usda" else "s.usdc")
    _wide_scene(src)
    whole = Usd.Stage.Open(Sdf.Layer.OpenAsAnonymous(str(src)))
    before = worlds(whole)
    expected_targets, expected_children = rewrite_stage(whole, _spec(), keep_children=keep_children)
    out = None if name is None else tmp_path / name
    report = rewrite_file(src, _spec(), output=out, mode=mode, keep_children=keep_children)
    written = Sdf.Layer.OpenAsAnonymous(report.output)
    assert _text(written) == _text(whole.GetRootLayer())
    assert _without_paths(report.targets) == _without_paths(expected_targets)
    assert _without_paths(report.children) == _without_paths(expected_children)
    assert report.max_residual_world_error <= 1e-9
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted({src.name, *([name] if name else [])})
    # usd-core on the file written: targets where asked, kept children and every other prim where they were
    after = worlds(Usd.Stage.Open(report.output))
    for target in report.targets:
        if target.time is None:
            assert np.max(np.abs(after[target.prim] - np.array(target.requested_world))) <= 1e-9, target.prim
    moved = {t.prim for t in report.targets}
    for path, old in before.items():
        follows = any(path.startswith(m + "/") for m in moved)
        if path not in moved and (keep_children or not follows) and not path.startswith("/World/G3/"):
            assert np.max(np.abs(after[path] - old)) <= 1e-9, path


def test_the_mask_names_the_targets_and_the_prims_they_refer_to():
    spec = parse_targets(_spec() | {"targets": _spec()["targets"]
                                    + [{"prim": "/World/G1/P1", "aim": {"at": [1, 2, 3], "up": {"mode": "scene"}}}]})
    assert sorted(_prims_named(spec)) == sorted([
        "/World/G0/P0", "/World/G1/P4", "/World/G2/P1", "/World/G5/P7", "/World/G4/P8", "/World/G7/P3",
        "/World/G6/P5", "/World/G3/P0", "/World/G0/P0/C", "/World/G1/P1"])


@pytest.mark.parametrize("target, match", [
    ({"prim": "/World/Inst/Part", "world": np.eye(4).tolist()}, r"is an instance proxy"),
    ({"prim": "/World/G6/P2", "world": np.eye(4).tolist()}, r"no prim at /World/G6/P2 \(inactive\)"),
    ({"prim": "/World/G2/P1", "match": "/World/G9/P0"}, r"match: no prim at /World/G9/P0"),
    ({"prim": "/World/G2", "match": "/World/G2/P1"}, r"match target /World/G2/P1 is a descendant"),
    ({"prim": "/World/G2/P1", "match": "/World/G2/P1.xformOp:translate"}, r"not an absolute prim path"),
])
@pytest.mark.parametrize("suffix", [".usdc", ".usda"])
def test_target_errors_on_the_masked_stage_leave_the_folder_as_it_was(tmp_path, target, match, suffix):
    src = tmp_path / "s.usdc"
    _wide_scene(src)
    before = sorted(tmp_path.iterdir())
    with pytest.raises(TargetError, match=match):
        rewrite_file(src, {"targets": [target]}, output=tmp_path / f"o{suffix}")
    assert sorted(tmp_path.iterdir()) == before, "no output and no work file"
