"""Batched Xform mirroring: the same report and output as writing every target through
author_local, on a generated rig of mixed stacks (float and half precision, Maya
pivots with !invert!, orient, matrix ops, a sheared source, resets, animation), in
output and overlay mode; usd-core's XformCache worlds of the mirrored prims are the
mirrored requests."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom

from tests.edits.test_author import _maya_pivots
from tests.edits.test_batch import _same_layers
from usd_xform.edits import author_local, batch
from usd_xform.mirror import MirrorOptions, mirror_file
from usd_xform.xmath import compose_matrix, mirror_matrix

FLOAT, HALF = UsdGeom.XformOp.PrecisionFloat, UsdGeom.XformOp.PrecisionHalf
TIMES = (1.0, 12.0)

STACKS = {
    "trs": lambda xf: (xf.AddTranslateOp(), xf.AddRotateXYZOp(FLOAT), xf.AddScaleOp(FLOAT)),
    "half": lambda xf: (xf.AddTranslateOp(HALF), xf.AddRotateZXYOp(HALF), xf.AddScaleOp(HALF)),
    "orient": lambda xf: (xf.AddTranslateOp(), xf.AddOrientOp(), xf.AddScaleOp()),
    "matrix": lambda xf: xf.AddTransformOp(),
    "pivots": _maya_pivots,
    "reset": lambda xf: (xf.SetResetXformStack(True), xf.AddTranslateOp(), xf.AddRotateYXZOp(), xf.AddScaleOp()),
}


def _rig(path, rng) -> list[tuple[str, str]]:
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.Xform.Define(stage, "/World")
    group = UsdGeom.Xform.Define(stage, "/World/G")
    group.AddScaleOp().Set(Gf.Vec3d(1.0, 1.0, 1.0))
    pairs = []  # (left, right); pair k is animated when k % 3 == 1
    for k, (name, build) in enumerate(sorted(STACKS.items()) * 3):
        animated = k % 3 == 1
        sheared = k == 11  # the second trs pair
        paths = (f"/World/G/Left{k}_{name}", f"/World/G/Right{k}_{name}")
        for side, path in zip((1.0, -1.0), paths):
            xf = UsdGeom.Xform.Define(stage, path)
            build(xf)
            base = compose_matrix(translate=rng.normal(size=3) * 5, rotate=rng.uniform(-90, 90, 3),
                                  scale=rng.uniform(0.5, 2.0, 3) * (1, side if k % 4 == 3 else 1, 1))
            if sheared and side > 0 and name == "trs":
                base[1, :3] += 0.25 * base[0, :3]
            for t in TIMES if animated else (None,):
                m = base.copy()
                if t is not None:
                    m[3, :3] += t * 0.1
                author_local(xf.GetPrim(), m, time=t)
        pairs.append(paths)
    stage.Save()
    return pairs


def _worlds(stage, paths, time=None) -> np.ndarray:
    cache = UsdGeom.XformCache(Usd.TimeCode.Default() if time is None else Usd.TimeCode(time))
    return np.array([np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath(p))) for p in paths])


@pytest.mark.parametrize("mode", ["output", "overlay"])
def test_batched_mirror_matches_per_prim_and_usd_core(tmp_path, monkeypatch, mode):
    rng = np.random.default_rng(4)
    source = tmp_path / "rig.usda"
    pairs = _rig(source, rng)
    options = MirrorOptions(plane="yz", mode="behavior", geometric=False)
    batched = mirror_file(source, options, output=tmp_path / f"batched.{mode}.usda", mode=mode)
    with monkeypatch.context() as patch:
        patch.setattr(batch, "_plan", lambda *args: None)  # every target through author_local
        per_prim = mirror_file(source, options, output=tmp_path / f"per_prim.{mode}.usda", mode=mode)

    one, other = batched.rigs[0], per_prim.rigs[0]
    assert one.residual == pytest.approx(other.residual, abs=1e-9)
    assert one.model_dump(exclude={"residual"}) == other.model_dump(exclude={"residual"})
    assert any("added after its ops" in n or "one xformOp:transform" in n for n in one.notes)  # the sheared source
    _same_layers(Sdf.Layer.FindOrOpen(str(tmp_path / f"batched.{mode}.usda")),
                 Sdf.Layer.FindOrOpen(str(tmp_path / f"per_prim.{mode}.usda")))

    before, after = Usd.Stage.Open(str(source)), Usd.Stage.Open(str(tmp_path / f"batched.{mode}.usda"))
    for time in (None, *TIMES):
        # animated pairs have no authored default: their default-time matrix is nobody's
        chosen = [p for k, p in enumerate(pairs) if time is not None or k % 3 != 1]
        lefts, rights = [p[0] for p in chosen], [p[1] for p in chosen]
        expected = mirror_matrix(_worlds(before, lefts, time), "yz", "behavior")
        error = np.abs(_worlds(after, rights, time) - expected).max(axis=(1, 2))
        limit = np.array([5e-2 if "half" in p else 1e-4 for p in rights])  # half and float stacks round
        assert np.all(error <= limit), (time, error)
        np.testing.assert_allclose(_worlds(after, lefts, time), _worlds(before, lefts, time), atol=1e-12)
