"""Batched Xform mirroring: the same report and output as writing every target through
author_local, on a generated rig of mixed stacks (float and half precision, Maya
pivots with !invert!, orient, matrix ops, a sheared source, resets, animation), in
output and overlay mode; usd-core's XformCache worlds of the mirrored prims are the
mirrored requests."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom

from tests.conftest import corpus_params
from tests.edits.test_author import _maya_pivots
from tests.edits.test_batch import _same_layers
from tests.mirror.rigs import Layout, locals_from_spaces, write_skeleton_rig
from usd_xform.edits import author_local, batch
from usd_xform.errors import UsdXformError
from usd_xform.mirror import MirrorOptions, mirror_file, skel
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


def _mirror_both(source, options, tmp_path, mode, patch_one):
    """``mirror_file`` as shipped and with ``patch_one`` applied; each one's report
    and output layer (or the refusal's message)."""
    outputs = []
    for name in ("batched", "one"):
        with pytest.MonkeyPatch.context() as patch:
            if name == "one":
                patch_one(patch)
            out = tmp_path / f"{name}.{mode}{source.suffix if source.suffix in ('.usda', '.usdc') else '.usdc'}"
            try:
                outputs.append((mirror_file(source, options, output=out, mode=mode), Sdf.Layer.FindOrOpen(str(out))))
            except UsdXformError as exc:
                outputs.append((None, str(exc)))
    return outputs


@pytest.mark.corpus
@pytest.mark.parametrize("path", corpus_params())
@pytest.mark.parametrize("mode", ["output", "overlay"])
def test_corpus_rigs_mirror_as_the_one_target_solver(path, mode, tmp_path):
    """Every corpus file, mirrored with the default options (auto plane and mode):
    Xform rigs batched give what ``author_local`` target by target gives, and
    skeleton animations mirrored in one chunk of frames what chunks of a few frames give."""

    def one_by_one(patch):
        patch.setattr(batch, "_plan", lambda *args: None)
        patch.setattr(skel, "FRAME_CHUNK_MATRICES", 1000)

    (batched, batched_layer), (one, one_layer) = _mirror_both(path, MirrorOptions(), tmp_path, mode, one_by_one)
    if batched is None or one is None:
        assert batched_layer == one_layer
        return
    for x, y in zip(batched.rigs, one.rigs, strict=True):
        assert x.residual == pytest.approx(y.residual, abs=1e-9)
        assert x.model_dump(exclude={"residual", "animation"}) == y.model_dump(exclude={"residual", "animation"})
        if x.animation is not None:
            assert x.animation.model_dump(exclude={"residual"}) == y.animation.model_dump(exclude={"residual"})
            assert x.animation.residual == pytest.approx(y.animation.residual, abs=1e-9)
    _same_layers(batched_layer, one_layer, keep=lambda path: any(name in path for name in _MIRRORED))


#: What mirroring writes: op stacks, a skeleton's bind and rest, its animation.
_MIRRORED = ("xformOp", "bindTransforms", "restTransforms", ".translations", ".rotations", ".scales")


def test_skeleton_animation_chunks_match_whole(tmp_path, monkeypatch):
    """A generated animated skeleton (every joint driven, 12 frames): chunks of a few
    frames give what one chunk of all frames gives."""
    monkeypatch.setattr(skel, "FRAME_CHUNK_MATRICES", 20)  # 3 frames a chunk of the 6 joints the composed path needs
    rng = np.random.default_rng(6)
    layout = Layout()
    bind = layout.symmetric(rng, "yz", "behavior", 0.0)
    anim = np.stack([layout.symmetric(rng, "yz", "behavior", 0.0) for _ in range(12)])
    source = tmp_path / "skel.usda"
    write_skeleton_rig(source, layout, bind, bind, np.stack([locals_from_spaces(a, layout.parents) for a in anim]),
                       times=[float(t) for t in range(12)])
    options = MirrorOptions(plane="yz", mode="behavior")
    (chunked, chunked_layer), (whole, whole_layer) = _mirror_both(
        source, options, tmp_path, "output", lambda patch: patch.setattr(skel, "FRAME_CHUNK_MATRICES", 10**9))
    assert chunked.rigs[0].animation.samples == 12
    assert chunked.model_dump(exclude={"output"}) == whole.model_dump(exclude={"output"})
    _same_layers(chunked_layer, whole_layer)
