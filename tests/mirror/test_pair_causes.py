"""asymmetric-pair (XF020) judges rigs by cause, and mirror's convention fit with it:
shape symmetries of gprims, inherited offsets reported once at their cause, model prims
(layout) not judged, and a plane most pairs agree on.  Every scene is a real usda file
whose world matrices usd-core confirms (:mod:`tests.mirror.pair_scenes`)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from usd_xform.check import CheckOptions, check_file
from usd_xform.conventions import MirrorMode, Plane
from usd_xform.mirror import MirrorOptions, measure_file, mirror_file
from usd_xform.mirror.convention import fit_modes

from .pair_scenes import chain_rig, chess_set, robot, turn
from .rigs import reference_mirror, world_matrices

ONLY = CheckOptions(select=["asymmetric-pair"])
ARM = "/Robot/torso/right_upper_arm"
HAND = f"{ARM}/right_lower_arm/right_hand"


def _findings(scene, tmp_path, name="scene.usda"):
    return check_file(scene.write(tmp_path / name), ONLY).findings


def _robot_with_turned_geoms():
    """The robot with every right geom turned by a symmetry of its shape."""
    scene = robot()
    scene.move(f"{ARM}/right_upper_arm_geom", turn(0, 90.0))  # capsule, axis X
    scene.move(f"{ARM}/right_lower_arm/right_lower_arm_geom", turn(0, 37.0))
    scene.move("/Robot/torso/right_thigh/right_thigh_geom", turn(1, 64.0))  # Cylinder_1, axis Y
    scene.move("/Robot/torso/right_thigh/right_shin/right_shin_geom", turn(0, 120.0))  # cone, axis X
    scene.move("/Robot/torso/right_thigh/right_shin/right_foot/right_foot_geom", turn(2, 90.0) @ turn(0, 180.0))  # cube
    scene.move(f"{HAND}/right_hand_geom", turn(1, 47.0) @ turn(0, 20.0), subtree=False)  # sphere, its finger kept
    return scene


def test_the_symmetric_robot_is_clean(tmp_path):
    assert _findings(robot(), tmp_path) == []


def test_frames_that_differ_by_a_shape_symmetry_are_mirror_images(tmp_path):
    path = _robot_with_turned_geoms().write(tmp_path / "robot.usda")
    assert check_file(path, ONLY).findings == []
    (rig,) = measure_file(path).rigs
    assert rig.mode.mode == "symmetric" and rig.mode.auto
    symmetric = next(f for f in rig.mode.fits if f.mode == "symmetric")
    assert (symmetric.within, symmetric.pairs) == (13, 13)
    # the frames themselves differ: without the shapes' symmetries no mode fits 60% of the pairs (the robot's
    # "mode none fits"): measured on usd-core's worlds
    stage = Usd.Stage.Open(str(path))
    rights = [p.GetPath().pathString for p in stage.Traverse() if "/right_" in p.GetPath().pathString]
    lefts = [p.replace("right", "left") for p in rights]
    fits = fit_modes(world_matrices(path, lefts), world_matrices(path, rights), Plane.YZ)
    assert max(f.count for f in fits) / len(rights) < 0.6


def test_mirror_dry_run_on_the_turned_robot_finds_its_convention(tmp_path):
    path = _robot_with_turned_geoms().write(tmp_path / "robot.usda")
    proc = subprocess.run([sys.executable, "-m", "usd_xform", "mirror", str(path), "--dry-run"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "mode symmetric (auto)" in proc.stdout and "symmetric 13/13" in proc.stdout


@pytest.mark.parametrize(
    "prim,by,angle",
    [
        (f"{ARM}/right_upper_arm_geom", turn(1, 10.0), 10.0),  # a capsule's axis tilted 10 degrees
        (f"{ARM}/right_upper_arm_geom", turn(1, 10.0) @ turn(0, 90.0), 10.0),  # turned about the axis, then tilted
        ("/Robot/torso/right_thigh/right_shin/right_foot/right_foot_geom", turn(2, 30.0), 30.0),  # a cube turned 30
        (f"{HAND}/right_hand_geom/right_finger", turn(0, 90.0), 90.0),  # a mesh turned about any axis
        (f"{HAND}/right_hand_geom/right_finger", turn(1, 90.0), 90.0),
        (f"{HAND}/right_hand_geom/right_finger", turn(2, 3.0), 3.0),
        ("/Robot/torso/right_thigh/right_thigh_geom", turn(0, 5.0), 5.0),  # Cylinder_1: a tilt of its axis Y
        ("/Robot/torso/right_thigh/right_shin/right_shin_geom", turn(1, 180.0), 180.0),  # a cone flipped: its apex
        (f"{HAND}/right_hand_geom/right_finger", turn(0, 20.0), 20.0),  # a child turned under a symmetric parent
    ],
    ids=["capsule-tilt", "capsule-turn-and-tilt", "cube-30", "mesh-x", "mesh-y", "mesh-z", "cylinder-tilt", "cone-flip",
         "child"],
)
def test_what_must_still_be_found(tmp_path, prim, by, angle):
    scene = robot()
    scene.move(prim, by)
    (finding,) = _findings(scene, tmp_path)
    assert finding.prim == prim and finding.data["angle"] == pytest.approx(angle, abs=1e-6)
    assert finding.data["descendants"] == 0


def test_a_capsule_flipped_end_over_end_is_the_same_capsule(tmp_path):
    scene = robot()
    scene.move(f"{ARM}/right_upper_arm_geom", turn(1, 180.0))
    assert _findings(scene, tmp_path) == []


def test_a_child_moved_by_its_parents_symmetric_turn_is_found_once(tmp_path):
    scene = robot()
    scene.move(f"{HAND}/right_hand_geom", turn(1, 40.0))  # the sphere turns, its finger with it
    (finding,) = _findings(scene, tmp_path)
    assert finding.prim == f"{HAND}/right_hand_geom/right_finger"
    assert "whose shape hides the turn" in finding.message and finding.data["symmetry"] is None


def test_an_arm_chain_offset_at_the_shoulder_is_one_finding(tmp_path):
    scene = robot()
    before = {p: prim.world for p, prim in scene.prims.items()}
    scene.move(ARM, turn(1, 15.0))
    scene.shift(ARM, [0.0, 0.1, 0.0])  # 5% of the rig size (2.0)
    path = scene.write(tmp_path / "arm.usda")
    (finding,) = check_file(path, ONLY).findings
    assert finding.prim == ARM and finding.data["descendants"] == 6  # lower arm, hand, finger and 3 geoms
    assert "6 pairs below moved with it" in finding.message
    assert finding.data["angle"] == pytest.approx(15.0, abs=1e-6)
    # the worlds below differ too (usd-core), their locals mirror the left ones
    moved = [p for p in scene.prims if p.startswith(ARM + "/")]
    worlds = world_matrices(path, moved)
    assert all(np.abs(w - before[p]).max() > 0.01 for p, w in zip(moved, worlds))


def test_a_second_cause_in_the_chain_is_its_own_finding(tmp_path):
    scene = robot()
    scene.move(ARM, turn(1, 15.0))
    scene.move(HAND, turn(0, 25.0))
    findings = sorted(_findings(scene, tmp_path), key=lambda f: f.prim)
    assert [(f.prim, f.data["descendants"]) for f in findings] == [(ARM, 3), (HAND, 2)]  # hand: its geom, finger
    assert findings[1].data["angle"] == pytest.approx(25.0, abs=1e-6) and findings[1].data["under_parents"]
    assert "25 deg apart under their parents" in findings[1].message


def test_model_prims_placed_by_hand_are_layout_not_a_rig(tmp_path):
    assert _findings(chess_set(kinds=True, off=0.003), tmp_path, "set.usda") == []
    (finding,) = _findings(chess_set(kinds=False, off=0.003), tmp_path, "rig.usda")  # the same prims, no kinds
    assert finding.prim == "/Set/RookR" and finding.data["descendants"] == 1  # its geo moved with it
    assert finding.data["position_error"] == pytest.approx(0.003, rel=1e-6)


def test_a_rig_pair_offset_by_5_percent_is_found(tmp_path):
    (finding,) = _findings(chess_set(kinds=False, off=0.05 * 0.78), tmp_path)
    assert finding.prim == "/Set/RookR" and finding.data["position_error"] == pytest.approx(0.039, rel=1e-6)


def test_mirror_root_still_mirrors_model_prims(tmp_path):
    path = chess_set(kinds=True, off=0.003).write(tmp_path / "set.usda")
    out = tmp_path / "out.usda"
    report = mirror_file(path, MirrorOptions(root="/Set", plane="yz", offset=0.0, mode="symmetric"), output=out)
    assert "/Set/RookR" in report.rigs[0].written
    left, right = world_matrices(out, ["/Set/RookL", "/Set/RookR"])
    np.testing.assert_allclose(right, reference_mirror(left, "yz", "symmetric"), atol=1e-9)
    assert Usd.ModelAPI(Usd.Stage.Open(str(out)).GetPrimAtPath("/Set/RookR")).GetKind() == "component"


def test_a_bad_chain_does_not_move_the_plane(tmp_path):
    path = chain_rig(0.08).write(tmp_path / "chain.usda")
    (finding,) = check_file(path, ONLY).findings
    assert finding.prim == "/Rig/torso/right_upper_arm" and finding.data["descendants"] == 3
    assert finding.data["offset"] == pytest.approx(0.0, abs=1e-9)
    assert finding.data["position_error"] == pytest.approx(0.08, rel=1e-6)
    (rig,) = measure_file(path).rigs
    assert rig.plane.plane == "yz" and rig.plane.offset == pytest.approx(0.0, abs=1e-9)


def test_inherited_pairs_vote_once_in_the_convention_fit(tmp_path):
    scene = robot()
    scene.move(ARM, turn(1, 15.0))
    (rig,) = measure_file(scene.write(tmp_path / "arm.usda")).rigs
    symmetric = next(f for f in rig.mode.fits if f.mode == "symmetric")
    # 6 pairs outside the arm, and the hand's sphere (its frame is no matter; its position is not part of the
    # convention) fit; the arm votes once; the 5 pairs below it that moved with it do not vote
    assert (symmetric.within, symmetric.pairs, symmetric.inherited) == (7, 8, 5)
    assert rig.mode.mode == MirrorMode.SYMMETRIC.value


def test_usd_core_agrees_with_the_scene_kinds(tmp_path):
    stage = Usd.Stage.Open(str(chess_set(kinds=True).write(tmp_path / "set.usda")))
    assert stage.GetPrimAtPath("/Set/RookL").IsModel() and not stage.GetPrimAtPath("/Set/RookL/geo").IsModel()
    assert UsdGeom.Xformable(stage.GetPrimAtPath("/Set/RookR")).GetOrderedXformOps()


def _aligned_range(stage, path) -> np.ndarray:
    """usd-core's world-aligned bound of a gprim, (2, 3)."""
    cache = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_])
    box = cache.ComputeWorldBound(stage.GetPrimAtPath(path)).ComputeAlignedRange()
    return np.array([box.GetMin(), box.GetMax()])


@pytest.mark.parametrize(
    "prim,by,same",
    [
        ("/Robot/torso/right_thigh/right_shin/right_foot/right_foot_geom", turn(2, 90.0) @ turn(0, 180.0), True),
        (f"{ARM}/right_upper_arm_geom", turn(0, 90.0), True),
        (f"{ARM}/right_upper_arm_geom", turn(1, 180.0), True),
        ("/Robot/torso/right_thigh/right_shin/right_foot/right_foot_geom", turn(2, 30.0), False),
        (f"{ARM}/right_upper_arm_geom", turn(1, 10.0), False),
    ],
    ids=["cube-quarter-turns", "capsule-quarter-turn", "capsule-end-over-end", "cube-30", "capsule-tilt"],
)
def test_usd_core_bounds_agree_with_what_is_a_mirror_image(tmp_path, prim, by, same):
    """Where the rule sees a mirror image, usd-core's world bound of the right gprim is the
    mirror of the left one's; where it reports, the bounds differ."""
    scene = robot()
    scene.move(prim, by)
    path = scene.write(tmp_path / "robot.usda")
    stage = Usd.Stage.Open(str(path))
    right = _aligned_range(stage, prim)
    left = _aligned_range(stage, prim.replace("right", "left"))
    mirrored = np.sort(left * [-1, 1, 1], axis=0)
    assert np.allclose(right, mirrored, atol=1e-9) == same
    assert (check_file(path, ONLY).findings == []) == same
