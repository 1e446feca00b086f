"""The worlds the rewrite solves with (``engine._Graph``): usd-core's ``XformCache``
matrices bit for bit, before any edit and after each level's edits, on a scene with a
chain of targeted ancestors, a Scope and a ``!resetXformStack!`` in the chains, a
time-sampled ancestor, kept children on a later target's chain, a match of a moved
target and of an instance proxy under a targeted instance; the same authored values as
the one-target solver; instance proxies still refused as targets."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom

from tests.rewrite.scenes import scaled_rigid
from tests.rewrite.test_batched import _both
from usd_xform.errors import TargetError
from usd_xform.rewrite import engine, rewrite_file

DOUBLE = UsdGeom.XformOp.PrecisionDouble


def _scene(path) -> None:
    stage = Usd.Stage.CreateNew(str(path))
    world = UsdGeom.Xform.Define(stage, "/World")
    world.AddTranslateOp(DOUBLE).Set(Gf.Vec3d(1, 2, 3))
    world.AddScaleOp(DOUBLE).Set(Gf.Vec3d(1, 2, 1))  # shears the worlds below
    a = UsdGeom.Xform.Define(stage, "/World/A")
    a.AddTranslateOp(DOUBLE).Set(Gf.Vec3d(0, 1, 0))
    a.AddRotateXYZOp(DOUBLE).Set(Gf.Vec3d(10, 20, 30))
    UsdGeom.Scope.Define(stage, "/World/A/Group")
    for path in ("/World/A/Group/B", "/World/A/Group/B/C", "/World/A/Group/B/C/D", "/World/A/K", "/World/A/K/G",
                 "/World/M", "/World/N"):
        xf = UsdGeom.Xform.Define(stage, path)
        xf.AddTranslateOp(DOUBLE).Set(Gf.Vec3d(0.5, 0, 0))
        xf.AddRotateZOp(DOUBLE).Set(15.0)
    reset = UsdGeom.Xform.Define(stage, "/World/A/R")
    reset.SetResetXformStack(True)
    reset.AddTranslateOp(DOUBLE).Set(Gf.Vec3d(0, 0, 4))
    UsdGeom.Xform.Define(stage, "/World/A/R/E").AddTranslateOp(DOUBLE).Set(Gf.Vec3d(1, 0, 0))
    anim = UsdGeom.Xform.Define(stage, "/World/A/Anim")
    op = anim.AddTranslateOp(DOUBLE)
    op.Set(Gf.Vec3d(0, 0, 0), 1.0)
    op.Set(Gf.Vec3d(3, 0, 0), 5.0)
    UsdGeom.Xform.Define(stage, "/World/A/Anim/F").AddTranslateOp(DOUBLE).Set(Gf.Vec3d(0, 1, 0))
    source = UsdGeom.Xform.Define(stage, "/Source")
    UsdGeom.Xform.Define(stage, "/Source/Part").AddTranslateOp(DOUBLE).Set(Gf.Vec3d(0, 0, 2))
    source.GetPrim().SetSpecifier(Sdf.SpecifierClass)
    instance = UsdGeom.Xform.Define(stage, "/World/P")
    instance.AddTranslateOp(DOUBLE).Set(Gf.Vec3d(2, 0, 0))
    instance.GetPrim().GetReferences().AddInternalReference("/Source")
    instance.GetPrim().SetInstanceable(True)
    stage.GetRootLayer().Save()


def _spec() -> dict:
    rng = np.random.default_rng(6)
    worlds = {path: scaled_rigid(rng).tolist() for path in
              ("/World/A", "/World/A/Group/B/C", "/World/A/Group/B/C/D", "/World/A/R/E", "/World/A/Anim/F",
               "/World/A/K/G", "/World/P")}
    targets = [{"prim": path, "world": world} for path, world in worlds.items()]
    targets[1]["time"] = [1, 5]
    targets[4]["time"] = "all"
    targets += [{"prim": "/World/M", "match": "/World/A/Group/B/C/D"},  # solved after the chain above it
                {"prim": "/World/N", "match": "/World/P/Part"}]  # an instance proxy under a target
    return {"targets": targets}


@pytest.mark.parametrize("mode", ["output", "overlay"])
@pytest.mark.parametrize("keep_children", [False, True])
def test_the_solve_reads_xformcache_matrices_through_the_edits(tmp_path, monkeypatch, mode, keep_children):
    _scene(tmp_path / "s.usda")
    calls = []
    for name in ("parents", "worlds", "locals"):
        def checked(self, rows, _name=name, _read=getattr(engine._Graph, name)):
            got = _read(self, rows)
            expected = getattr(engine._Worlds(), _name)(rows)  # a new XformCache: the stage as it is now
            assert np.array_equal(got, expected), _name
            calls.append((_name, len(rows)))
            return got
        monkeypatch.setattr(engine._Graph, name, checked)
    report = rewrite_file(tmp_path / "s.usda", _spec(), output=tmp_path / "o.usda", mode=mode,
                          keep_children=keep_children)
    assert len(report.targets) == 11 and report.max_residual_world_error < 1e-9
    assert sum(name == "parents" for name, _ in calls) == 5  # the check, and each of the 4 levels


def test_levels_follow_the_targeted_movers(tmp_path):
    """A target under a reset below a target is not moved by it; a target under a
    Scope, an untargeted prim (a kept child) or an instance is; a match waits for the
    target it matches."""
    _scene(tmp_path / "s.usda")
    stage = Usd.Stage.Open(str(tmp_path / "s.usda"))
    spec = engine._spec(_spec())
    paths = engine._named_paths(spec)
    jobs = [engine._resolve(stage, i, t, spec.time, paths) for i, t in enumerate(spec.targets)]
    done, levels, moved = engine._Graph(jobs).ordered(jobs)
    assert [[str(job.prim.GetPath()) for job in level] for level in levels] == [
        ["/World/A", "/World/A/R/E", "/World/P"],
        ["/World/A/Anim/F", "/World/A/Group/B/C", "/World/A/K/G", "/World/N"],
        ["/World/A/Group/B/C/D"],
        ["/World/M"]]
    assert sorted(str(job.prim.GetPath()) for job in done if job.index in moved) == [
        "/World/A/Anim/F", "/World/A/Group/B/C", "/World/A/Group/B/C/D", "/World/A/K/G"]
    assert [job.reset for job in jobs] == [False] * len(jobs)


@pytest.mark.parametrize("mode", ["output", "overlay"])
def test_the_scene_matches_the_one_target_solver(tmp_path, monkeypatch, mode):
    _scene(tmp_path / "s.usda")
    assert _both(monkeypatch, tmp_path / "s.usda", _spec(), tmp_path, mode=mode, keep_children=True) is not None


def test_a_target_in_an_instance_is_refused(tmp_path):
    _scene(tmp_path / "s.usda")
    spec = {"targets": [{"prim": "/World/P", "world": np.eye(4).tolist()},
                        {"prim": "/World/P/Part", "world": np.eye(4).tolist()}]}
    with pytest.raises(TargetError, match=r"target 1 \(/World/P/Part\): is an instance proxy"):
        rewrite_file(tmp_path / "s.usda", spec, output=tmp_path / "o.usda")
    assert not (tmp_path / "o.usda").exists()
