"""Batched rewrite: the same report and the same authored values as the one-target
solver (every target through ``author_local``), on generated scenes (every op kind,
double/float/half precision, pivots, resets, non-uniform scales, animation, targets
under targeted ancestors, match targets, kept children) and on every corpus file, in
output and overlay mode."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom

from tests.conftest import corpus_params
from tests.edits.test_batch import _same_layers
from tests.rewrite.scenes import animated_scene, nested_scene, scaled_rigid
from usd_xform.edits import batch
from usd_xform.errors import UsdXformError
from usd_xform.rewrite import rewrite_file

FLOAT, HALF = UsdGeom.XformOp.PrecisionFloat, UsdGeom.XformOp.PrecisionHalf


def _both(monkeypatch, source, spec, tmp_path, mode="output", **options):
    """The report and output layer of a batched rewrite and of the one-target solver."""
    suffix = source.suffix if source.suffix in (".usda", ".usdc") else ".usdc"
    outputs = []
    for name in ("batched", "one"):
        with monkeypatch.context() as patch:
            if name == "one":
                patch.setattr(batch, "_plan", lambda *args: None)  # every prim through author_local
            out = tmp_path / f"{name}{suffix}"
            try:
                report = rewrite_file(source, spec, output=out, mode=mode, **options)
            except UsdXformError as exc:
                outputs.append((None, str(exc)))
                continue
            outputs.append((report, Sdf.Layer.FindOrOpen(str(out))))
    (batched, batched_layer), (one, one_layer) = outputs
    if batched is None or one is None:
        assert batched_layer == one_layer  # the same refusal
        return None
    _same_reports(one, batched)
    _same_layers(one_layer, batched_layer)
    return batched


def _same_reports(one, batched) -> None:
    assert len(one.targets) == len(batched.targets) and len(one.children) == len(batched.children)
    for x, y in zip(one.targets + one.children, batched.targets + batched.children):
        a, b = x.model_dump(), y.model_dump()
        for key in a:
            if isinstance(a[key], (float, list)) and key not in ("ops", "notes", "baked_times"):
                np.testing.assert_allclose(np.array(a[key], dtype=float), np.array(b[key], dtype=float),
                                           rtol=1e-9, atol=1e-9, err_msg=f"{x.prim} {key}")
            else:
                assert a[key] == b[key], (x.prim, key)


def _mixed_scene(path) -> list[str]:
    """``nested_scene`` plus float and half stacks, Maya pivots, resets, an animated
    branch, a stack whose op has no value, and ``/World/matcher`` (for a match)."""
    stage, paths = nested_scene(path, count=240, seed=11)
    rng = np.random.default_rng(2)
    extra = {
        "float": lambda xf: (xf.AddTranslateOp(FLOAT).Set(Gf.Vec3f(1, 2, 3)), xf.AddRotateXYZOp(FLOAT).Set(Gf.Vec3f(10, 20, 30)),
                             xf.AddScaleOp(FLOAT).Set(Gf.Vec3f(1, 2, 1))),
        "half": lambda xf: (xf.AddTranslateOp(HALF).Set(Gf.Vec3h(1, 0, 0)), xf.AddRotateZXYOp(HALF).Set(Gf.Vec3h(5, 0, 9))),
        "pivots": lambda xf: (xf.AddTranslateOp(), xf.AddTranslateOp(opSuffix="pivot").Set(Gf.Vec3d(0, 1, 0)),
                              xf.AddRotateXYZOp(), xf.AddScaleOp(), xf.AddTranslateOp(opSuffix="pivot", isInverseOp=True)),
        "reset": lambda xf: (xf.SetResetXformStack(True), xf.AddTranslateOp().Set(Gf.Vec3d(0, 0, 2)), xf.AddOrientOp()),
        "unset": lambda xf: (xf.AddTranslateOp().Set(Gf.Vec3d(1, 1, 1)), xf.AddRotateYOp()),
    }
    for k, path_ in enumerate(paths[5::17]):
        for name, build in extra.items():
            xf = UsdGeom.Xform.Define(stage, f"{path_}/{name}{k}")
            build(xf)
            paths.append(f"{path_}/{name}{k}")
    animated = UsdGeom.Xform.Define(stage, f"{paths[3]}/animated")
    op = animated.AddTranslateOp()
    for t in (1.0, 4.0):
        op.Set(Gf.Vec3d(*rng.uniform(-1, 1, 3)), t)
    UsdGeom.Xform.Define(stage, f"{paths[3]}/animated/child").AddRotateXYZOp().Set(Gf.Vec3d(0, 30, 0))
    paths += [f"{paths[3]}/animated", f"{paths[3]}/animated/child"]
    UsdGeom.Xform.Define(stage, "/World/matcher").AddTranslateOp()
    stage.GetRootLayer().Save()
    return paths


@pytest.mark.parametrize("mode,ops", [("output", "preserve"), ("overlay", "preserve"), ("output", "common"),
                                      ("output", "matrix")])
def test_generated_scene_matches_the_one_target_solver(tmp_path, monkeypatch, mode, ops):
    paths = _mixed_scene(tmp_path / "s.usda")
    rng = np.random.default_rng(4)
    targets = [{"prim": p, "world": scaled_rigid(rng).tolist()} for p in paths[::4]]
    targets.append({"prim": "/World/matcher", "match": paths[-1]})  # solved after the targets that move it
    report = _both(monkeypatch, tmp_path / "s.usda", {"targets": targets}, tmp_path, mode=mode, ops=ops)
    assert report is not None and len({t.op_form for t in report.targets}) >= (2 if ops == "preserve" else 1)


@pytest.mark.parametrize("keep_children", [False, True])
def test_animated_times_and_kept_children_match(tmp_path, monkeypatch, keep_children):
    animated_scene(tmp_path / "a.usda")
    rng = np.random.default_rng(8)
    spec = {"targets": [{"prim": "/Root", "world": scaled_rigid(rng).tolist(), "time": [5, 10]},
                        {"prim": "/Root/Arm", "world": scaled_rigid(rng).tolist(), "time": "all"},
                        {"prim": "/Root/Arm/Hand", "world": scaled_rigid(rng).tolist(), "time": 15},
                        {"prim": "/Other", "world": scaled_rigid(rng).tolist(), "time": [3]},
                        {"prim": "/Other", "world": scaled_rigid(rng).tolist()}]}
    assert _both(monkeypatch, tmp_path / "a.usda", spec, tmp_path, keep_children=keep_children) is not None


@pytest.mark.corpus
@pytest.mark.parametrize("path", corpus_params())
@pytest.mark.parametrize("mode", ["output", "overlay"])
def test_corpus_files_match_the_one_target_solver(path, mode, tmp_path, monkeypatch):
    """Every other Xformable of the file (instance proxies aside) moved by a rigid
    turn and a shift of its world, at every authored time."""
    stage = Usd.Stage.Open(str(path))
    prims = [p for p in Usd.PrimRange(stage.GetPseudoRoot()) if p.IsA(UsdGeom.Xformable) and not p.IsInstanceProxy()]
    if not prims:
        pytest.skip("no Xformable prim")
    rng = np.random.default_rng(len(prims))
    cache = UsdGeom.XformCache()
    targets = []
    for prim in prims[::2][:60]:
        world = np.array(cache.GetLocalToWorldTransform(prim))
        if not np.isfinite(world).all() or abs(np.linalg.det(world[:3, :3])) < 1e-12:
            continue
        world[:, 3] = (0, 0, 0, 1)
        targets.append({"prim": str(prim.GetPath()), "world": (world @ scaled_rigid(rng)).tolist(), "time": "all"})
    if not targets:
        pytest.skip("no target with a usable world")
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    _both(monkeypatch, path, {"targets": targets}, out_dir, mode=mode)


def test_overlay_adds_the_transform_op_in_the_batch(tmp_path, monkeypatch):
    """In an overlay, a stack that cannot hold its matrix (a sheared local) keeps its
    ops and gets a transform op after them: written by the batch, as author_local would."""
    stage, paths = nested_scene(tmp_path / "n.usda", count=120, seed=3)
    stage.GetRootLayer().Save()
    rng = np.random.default_rng(5)
    spec = {"targets": [{"prim": p, "world": scaled_rigid(rng).tolist()} for p in paths[1::3]]}
    report = _both(monkeypatch, tmp_path / "n.usda", spec, tmp_path, mode="overlay")
    kept = [t for t in report.targets if any("its ops are kept" in n for n in t.notes)]
    assert kept and all(t.ops[-1] == "xformOp:transform" and len(t.ops) > 1 for t in kept)
    one_by_one = _author_local_calls(monkeypatch)
    rewrite_file(tmp_path / "n.usda", spec, output=tmp_path / "again.usdc", mode="overlay")
    assert not [r for r in one_by_one if any("its ops are kept" in n for n in r.notes)]


@pytest.mark.parametrize("mode", ["output", "overlay"])
def test_stacks_given_the_ops_they_lack_in_the_batch(tmp_path, monkeypatch, mode):
    """A static stack without the scale (or rotate) op its matrix needs gets it added
    by the batch, as author_local adds it; author_local writes none of them."""
    stage, paths = nested_scene(tmp_path / "n.usda", count=120, seed=3)
    stage.GetRootLayer().Save()
    rng = np.random.default_rng(5)
    spec = {"targets": [{"prim": p, "world": scaled_rigid(rng).tolist()} for p in paths[1::3]]}
    report = _both(monkeypatch, tmp_path / "n.usda", spec, tmp_path, mode=mode)
    assert [t for t in report.targets if any(n.startswith("added xformOp:") for n in t.notes)]
    one_by_one = _author_local_calls(monkeypatch)
    rewrite_file(tmp_path / "n.usda", spec, output=tmp_path / "again.usdc", mode=mode)
    assert not [r for r in one_by_one if any(n.startswith("added xformOp:") for n in r.notes)]


def _author_local_calls(monkeypatch) -> list:
    """What ``author_local`` returns from now on, one entry per call the batch makes."""
    calls = []
    author_local = batch.author_local

    def spy(*args, **kwargs):
        calls.append(author_local(*args, **kwargs))
        return calls[-1]

    monkeypatch.setattr(batch, "author_local", spy)
    return calls
