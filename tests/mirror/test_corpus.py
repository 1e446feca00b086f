"""Proof on real rigs: scramble the right side, mirror from the left with the rig's own
convention, and compare with the right side as authored.  The same comparison on the
scrambled file (mirroring skipped) must fail.

The scramble is an overlay layer in tmp_path that sublayers the corpus file in place
(nothing is copied); the mirrored output is written next to it.

Figures (pairs whose frame comes back within 1 degree and position within 0.2% of the
rig size; worst error over those pairs; rig size in parentheses).  With mirroring
skipped every rig restores 0 pairs.

=================================  ==========  ========  ===========  ===================
rig                                convention  restored  worst angle  worst position
=================================  ==========  ========  ===========  ===================
openusd skeleton.usda (bind, rest) reflection  30 / 30   2.9e-05 deg  1.3e-05 (260)
usdwg elephant .usdc (bind)        symmetric   7 / 7     0.83 deg     1.5e-04 (0.154)
newton humanoid_mjc.usda (world)   symmetric   21 / 21   1.6e-06 deg  2.3e-16 (1.65)
mayausd HIK_Export.usda (bind)     behavior    22 / 31   0.013 deg    5.0e-04 (239)
=================================  ==========  ========  ===========  ===================

HIK: all 31 positions come back; the 9 frames that do not are the ones the rig itself
authors outside its behavior convention (the identity-bind end joints under
Fight_transformN groups, LeftHandAttach, Thumb2/Thumb3; see the corpus MANIFEST), and
its scrambled right foot still pairs (by structure: the only right-named child of the
paired leg).
"""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Sdf, Usd, UsdGeom, UsdSkel, Vt

from usd_xform.mirror import MirrorOptions, measure_file, mirror_file
from usd_xform.mirror.convention import frame_angles

from .rigs import frames, skel_query, skel_spaces

pytestmark = pytest.mark.corpus

SKELETON = "openusd/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLSkeleton/skeleton.usda"
ELEPHANT = "usdwg/full_assets/ElephantWithMonochord/SoC-ElephantWithMonochord.usdc"
HUMANOID = "newton/newton/tests/assets/humanoid_mjc.usda"
HIK = "mayausd/test/testSamples/UsdSkel/HIK_Export.usda"

ANGLE_TOL = 1.0  # degrees
POSITION_TOL = 2e-3  # of the rig size (the elephant itself is asymmetric by 1e-3)


def _overlay(tmp_path, source) -> tuple[Usd.Stage, Sdf.Layer]:
    layer = Sdf.Layer.CreateNew(str(tmp_path / "scrambled.usda"))
    layer.subLayerPaths.append(str(source))
    return Usd.Stage.Open(layer), layer


def _restored(before: np.ndarray, after: np.ndarray, size: float):
    """Pairs whose ``after`` frame and position match ``before``: (count, worst angle,
    worst position, all positions ok)."""
    angles, _ = frame_angles(before, after)
    distance = np.linalg.norm(after[:, 3, :3] - before[:, 3, :3], axis=-1)
    ok = (np.nan_to_num(angles, nan=180) <= ANGLE_TOL) & (distance <= POSITION_TOL * size)
    worst = (float(angles[ok].max()) if ok.any() else None, float(distance[ok].max()) if ok.any() else None)
    return int(ok.sum()), worst, bool((distance <= POSITION_TOL * size).all())


def _skeleton_case(tmp_path, corpus, rel, mode, skeleton=None, rest=True):
    source = corpus / rel
    measured = measure_file(source, MirrorOptions(skeleton=skeleton)).rigs[0]
    assert measured.mode.mode == mode  # the rig's own convention, found by auto
    stage, layer = _overlay(tmp_path, source)
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath(measured.path))
    joints = [str(j) for j in skel.GetJointsAttr().Get()]
    rights = [joints.index(p.right) for p in measured.pairs]
    bind = np.array(skel.GetBindTransformsAttr().Get())
    rng = np.random.default_rng(0)
    scrambled = bind.copy()
    scrambled[rights] = frames(rng, bind[rights, 3, :3] + rng.normal(size=(len(rights), 3)) * 5)
    skel.GetBindTransformsAttr().Set(Vt.Matrix4dArray.FromNumpy(scrambled))
    local = np.array(skel.GetRestTransformsAttr().Get())
    local[rights] = frames(rng, rng.normal(size=(len(rights), 3)))
    skel.GetRestTransformsAttr().Set(Vt.Matrix4dArray.FromNumpy(local))
    layer.Save()

    out = tmp_path / "mirrored.usda"
    report = mirror_file(
        layer.realPath,
        MirrorOptions(skeleton=measured.path, mode=mode, plane=measured.plane.plane, offset=measured.plane.offset),
        output=out,
    )
    assert len(report.rigs[0].pairs) == len(measured.pairs)
    size = measured.plane.rig_size
    results = {}
    for name, path in (("mirrored", out), ("skipped", layer.realPath)):
        query_stage, query = skel_query(path, measured.path)
        got = np.array(query.GetSkeleton().GetBindTransformsAttr().Get())
        results[name] = _restored(bind[rights], got[rights], size)
        if rest:
            _, original = skel_query(source, measured.path)
            results[name + "-rest"] = _restored(
                skel_spaces(original, at_rest=True)[rights], skel_spaces(query, at_rest=True)[rights], size
            )
    return measured, results


def test_openusd_skeleton_reflection(tmp_path, corpus):
    measured, results = _skeleton_case(tmp_path, corpus, SKELETON, "reflection")
    assert len(measured.pairs) == 30
    count, (angle, position), positions = results["mirrored"]
    assert count == 30 and positions and angle < 1e-4
    assert results["mirrored-rest"][0] == 30
    assert results["skipped"][0] == 0 and results["skipped-rest"][0] == 0


def test_usdwg_elephant_symmetric(tmp_path, corpus):
    measured, results = _skeleton_case(tmp_path, corpus, ELEPHANT, "symmetric", rest=False)
    assert len(measured.pairs) == 7
    count, (angle, _), positions = results["mirrored"]
    assert count == 7 and positions and angle < 0.9  # the rig's own 0.83 degree asymmetry
    assert results["skipped"][0] == 0


def test_mayausd_hik_behavior(tmp_path, corpus):
    measured, results = _skeleton_case(tmp_path, corpus, HIK, "behavior", rest=False)
    assert len(measured.pairs) == 31
    methods = {p.method for p in measured.pairs}
    assert methods == {"name:Left/Right", "geometric", "structure"}
    assert any(p.left.endswith("Fight_LeftFoot") and p.right.endswith("Fight_s_genrig_RightFoot") for p in measured.pairs)
    count, _, positions = results["mirrored"]
    assert count == 22 and positions  # every pair authored in behavior comes back, every position
    assert results["skipped"][0] == 0


def test_mayausd_hik_animation_is_mirrored_at_every_sample(tmp_path, corpus):
    out = tmp_path / "hik.usda"
    report = mirror_file(corpus / HIK, MirrorOptions(mode="behavior"), output=out)
    rig = report.rigs[0]
    assert rig.animation.samples == 101 and rig.animation.joints == 31 and rig.animation.residual < 1e-9
    from usd_xform.xmath import mirror_matrix

    stage_in, before = skel_query(corpus / HIK, rig.path)
    stage_out, after = skel_query(out, rig.path)
    joints = [str(j) for j in after.GetJointOrder()]
    lefts = [joints.index(p.left) for p in rig.pairs]
    rights = [joints.index(p.right) for p in rig.pairs]
    others = [i for i in range(len(joints)) if i not in rights]
    for t in (0.0, 37.0, 100.0):
        src, got = skel_spaces(before, t), skel_spaces(after, t)
        np.testing.assert_allclose(got[rights], mirror_matrix(src[lefts], "yz", "behavior"), atol=2e-3)
        np.testing.assert_allclose(got[others], src[others], atol=1e-9)


def test_newton_humanoid_symmetric_on_xz(tmp_path, corpus):
    source = corpus / HUMANOID
    measured = measure_file(source).rigs[0]
    # The plane comes from the data: XZ through the origin, exactly.
    assert (measured.kind, measured.plane.plane, measured.mode.mode) == ("xform", "xz", "symmetric")
    assert measured.plane.offset == 0.0 and measured.plane.residual < 1e-12
    assert len(measured.pairs) == 21
    assert any(p.left.endswith("left_foot/right_left_foot") and p.right.endswith("right_foot/left_right_foot") for p in measured.pairs)

    stage, layer = _overlay(tmp_path, source)
    rights = [p.right for p in measured.pairs]
    cache = UsdGeom.XformCache()
    original = np.array([np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath(p))) for p in rights])
    rng = np.random.default_rng(1)
    for path in rights:
        prim = stage.GetPrimAtPath(path)
        prim.GetAttribute("xformOp:translate").Set(tuple(rng.normal(size=3)))
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        attr = prim.GetAttribute("xformOp:orient")
        attr.Set(type(attr.Get())(*q))
    layer.Save()
    orders = {p: list(stage.GetPrimAtPath(p).GetAttribute("xformOpOrder").Get()) for p in rights}

    out = tmp_path / "mirrored.usda"
    mirror_file(layer.realPath, MirrorOptions(plane="xz", mode="symmetric"), output=out)
    size = measured.plane.rig_size
    for name, path, expected in (("mirrored", out, 21), ("skipped", layer.realPath, 0)):
        result_stage = Usd.Stage.Open(str(path))
        cache = UsdGeom.XformCache()
        got = np.array([np.array(cache.GetLocalToWorldTransform(result_stage.GetPrimAtPath(p))) for p in rights])
        assert _restored(original, got, size)[0] == expected, name
        if name == "mirrored":
            assert {p: list(result_stage.GetPrimAtPath(p).GetAttribute("xformOpOrder").Get()) for p in rights} == orders


def test_cesiumman_arm_chains_pair_by_position_and_plane_sits_off_origin(corpus):
    (rig,) = measure_file(corpus / "usdwg/test_assets/USDZ/CesiumMan/CesiumMan.usdz").rigs
    assert (rig.plane.plane, rig.plane.fitted) == ("xz", True)  # Y in skeleton space (X in world)
    assert rig.plane.offset == pytest.approx(0.005, abs=1e-5) and rig.plane.residual < 1e-4
    pairs = {(p.left.rsplit("/", 1)[-1], p.right.rsplit("/", 1)[-1]): p.method for p in rig.pairs}
    assert pairs == {
        ("leg_joint_L_1", "leg_joint_R_1"): "name:_L_/_R_",
        ("leg_joint_L_2", "leg_joint_R_2"): "name:_L_/_R_",
        ("leg_joint_L_3", "leg_joint_R_3"): "name:_L_/_R_",
        ("leg_joint_L_5", "leg_joint_R_5"): "name:_L_/_R_",
        # the arm chains are numbered differently on each side: paired by mirrored position
        ("Skeleton_arm_joint_L__4_", "Skeleton_arm_joint_R"): "geometric",
        ("Skeleton_arm_joint_L__3_", "Skeleton_arm_joint_R__2_"): "geometric",
        ("Skeleton_arm_joint_L__2_", "Skeleton_arm_joint_R__3_"): "geometric",
    }
    assert rig.unpaired == [] and rig.mode.mode is None  # no single convention fits this rig


def test_riggedfigure_auto_mode_refuses(tmp_path, corpus):
    from usd_xform.errors import UsageError

    with pytest.raises(UsageError, match="no mirror mode fits the rig's pairs.*symmetric 1/7"):
        mirror_file(corpus / "usdwg/test_assets/USDZ/RiggedFigure/RiggedFigure.usdz", MirrorOptions(), output=tmp_path / "out.usdz")
    assert not (tmp_path / "out.usdz").exists()


@pytest.mark.parametrize(
    "rel,pairs,center,unpaired",
    [
        # the eyes sit left and right along X: the consensus plane is yz (the old largest-error fit took xy), so
        # the prims on it (Face, Eyes, Hair) are center prims
        ("mayausd/test/lib/usd/translators/UsdImportXformsTest/pivotTests.usda", {"name:L/R": 2}, 6, 6),
        (HIK, {"name:Left/Right": 23, "geometric": 2, "structure": 6}, 8, 0),
        (HUMANOID, {"name:left/right": 21}, 14, 0),
        ("newton/newton/tests/assets/negative_scale_mesh_pair.usda", {"geometric": 2}, 1, 0),
        ("openusd/pxr/usd/plugin/usdAbc/testenv/testUsdAbcCamera/testShotFlattened.usd", {"name:Left/Right": 12, "geometric": 3}, 9, 24),
        (SKELETON, {"name:L/R": 30}, 6, 0),
        ("usdwg/test_assets/USDZ/CesiumMan/CesiumMan.usdz", {"name:_L_/_R_": 4, "geometric": 3}, 5, 0),
        ("usdwg/test_assets/USDZ/InterpolationTest/InterpolationTest.usdz", {"geometric": 3}, 6, 1),
        ("usdwg/test_assets/USDZ/RiggedFigure/RiggedFigure.usdz", {"name:_L_/_R_": 7}, 5, 0),
    ],
)
def test_corpus_pair_counts(corpus, rel, pairs, center, unpaired):
    """What pairing finds on every corpus file that pairs at all (first rig): a change
    to pairing may add pairs here, never lose one."""
    rig = measure_file(corpus / rel).rigs[0]
    methods = {}
    for pair in rig.pairs:
        methods[pair.method] = methods.get(pair.method, 0) + 1
    assert (methods, len(rig.center), len(rig.unpaired)) == (pairs, center, unpaired)
