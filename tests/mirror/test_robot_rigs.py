"""Mirror on rigs as simulators publish them: every body with coincident ``collisions``
and ``visuals`` copies (as children, or as untyped groups holding the meshes), legs
named without side tokens (Unitree's FL/FR), lone side letters (``thighL``,
``armL_01``) and MuJoCo's ant geoms (``rightback_leg_geom`` without a ``left`` twin).

Pairs are checked one by one against how the rig was built; mirrored stages against
usd-core's world matrices; the ``asymmetric-pair`` rule and the CLI on the same rigs.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from usd_xform.check import CheckOptions, check_file
from usd_xform.conventions import Plane
from usd_xform.mirror import MirrorOptions, mirror_file
from usd_xform.mirror.naming import BUILTIN_PATTERNS
from usd_xform.mirror.pairing import find_pairs

from .rigs import Robot, frames, world_matrices, write_xform_rig

#: Unitree-style legs: no side token in FL/FR; the front calf crosses the plane and
#: the front foot sits on it (both still sides of the leg above them).
QUADRUPED = [
    (["FL_hip", "FL_thigh", "FL_calf", "FL_foot"], ["FR_hip", "FR_thigh", "FR_calf", "FR_foot"],
     [[0.19, 0.05, 0.0], [0.19, 0.13, -0.02], [0.17, -0.03, -0.22], [0.2, 0.0, -0.42]]),
    (["RL_hip", "RL_thigh", "RL_calf"], ["RR_hip", "RR_thigh", "RR_calf"],
     [[-0.21, 0.06, 0.01], [-0.2, 0.14, -0.05], [-0.24, 0.12, -0.25]]),
]
#: Lone side letters after a lower-case word.
LONE_LETTERS = [
    (["thighL", "shinL", "footL"], ["thighR", "shinR", "footR"], [[0.1, 0.1, -0.1], [0.1, 0.12, -0.5], [0.15, 0.1, -0.9]]),
    (["armL_01", "armL_02"], ["armR_01", "armR_02"], [[0.0, 0.2, 0.4], [0.05, 0.45, 0.4]]),
]
#: MuJoCo's ant: the back legs are ``back_leg`` and ``right_back_leg``, their geoms
#: ``back_leg_geom`` and ``rightback_leg_geom``, each beside a coincident ``aux_geom``.
ANT = [
    (["front_left_leg"], ["front_right_leg"], [[0.2, 0.2, 0.0]], (("left_leg_geom", "right_leg_geom"), ("aux_geom", "aux_geom"))),
    (["back_leg"], ["right_back_leg"], [[-0.2, 0.2, 0.0]], (("back_leg_geom", "rightback_leg_geom"), ("aux_geom", "aux_geom"))),
]


def _expected(robot: Robot, labels=None) -> set:
    labels = labels or robot.names
    return {(labels[i], labels[j]) for i, j in zip(robot.left, robot.right)}


def _pairs(robot: Robot, pairing) -> set:
    return {(robot.names[p.left], robot.names[p.right]) for p in pairing.pairs}


@pytest.mark.parametrize("scoped", [False, True], ids=["copies", "scoped-copies"])
def test_coincident_copies_pair_with_their_own_side_and_kind(scoped):
    robot = Robot(QUADRUPED, scoped=scoped)
    pairing = find_pairs(robot.names, robot.parents, robot.spaces(np.random.default_rng(0)), BUILTIN_PATTERNS)
    assert pairing.plane.plane is Plane.XZ and pairing.plane.residual < 1e-12
    assert _pairs(robot, pairing) == _expected(robot)
    assert {p.method for p in pairing.pairs} == {"geometric"}
    assert pairing.center == [0] and pairing.unpaired == []
    sides = {robot.names[p.left].rsplit("/", 1)[-1]: robot.names[p.right] for p in pairing.pairs}
    # the calf across the plane and the foot on it follow their legs
    assert sides["FL_calf"].endswith("FR_calf") and sides["FL_foot"].endswith("FR_foot")


@pytest.mark.parametrize("scoped", [False, True], ids=["copies", "scoped-copies"])
def test_a_missing_copy_is_never_replaced_by_its_coincident_sibling(scoped):
    robot = Robot(QUADRUPED, scoped=scoped)
    spaces = robot.spaces(np.random.default_rng(1))
    gone = "base/FR_hip/FR_thigh/visuals"
    keep = [i for i, name in enumerate(robot.names) if not (name == gone or name.startswith(gone + "/"))]
    names = [robot.names[i] for i in keep]
    row = {old: new for new, old in enumerate(keep)}
    parents = np.array([row.get(int(robot.parents[i]), -1) for i in keep])
    pairing = find_pairs(names, parents, spaces[keep], BUILTIN_PATTERNS, plane="xz")
    lost = {"base/FL_hip/FL_thigh/visuals/mesh"} | (set() if scoped else {"base/FL_hip/FL_thigh/visuals"})
    assert {names[i] for i in pairing.unpaired} == lost
    found = {(names[p.left], names[p.right]) for p in pairing.pairs}
    assert found == {pair for pair in _expected(robot) if pair[0] not in lost}


def test_lone_side_letters_pair_by_name_with_their_copies():
    robot = Robot(LONE_LETTERS)
    pairing = find_pairs(robot.names, robot.parents, robot.spaces(np.random.default_rng(2)), BUILTIN_PATTERNS)
    assert _pairs(robot, pairing) == _expected(robot)
    assert {p.method for p in pairing.pairs} == {"name:armL/armR"}
    assert pairing.plane.plane is Plane.XZ and pairing.center == [0] and pairing.unpaired == []


def test_ant_back_leg_geoms_pair_through_the_hierarchy_not_with_a_neighbour():
    robot = Robot(ANT)
    pairing = find_pairs(robot.names, robot.parents, robot.spaces(np.random.default_rng(3)), BUILTIN_PATTERNS)
    assert _pairs(robot, pairing) == _expected(robot)
    methods = {(robot.names[p.left], robot.names[p.right]): p.method for p in pairing.pairs}
    assert methods[("base/front_left_leg/left_leg_geom", "base/front_right_leg/right_leg_geom")] == "name:left/right"
    assert methods[("base/back_leg", "base/right_back_leg")] == "geometric"
    assert methods[("base/back_leg/back_leg_geom", "base/right_back_leg/rightback_leg_geom")] == "geometric"
    assert methods[("base/back_leg/aux_geom", "base/right_back_leg/aux_geom")] == "geometric"
    assert pairing.center == [0] and pairing.unpaired == []


@pytest.mark.parametrize(
    "limbs,scoped",
    [(QUADRUPED, False), (QUADRUPED, True), (LONE_LETTERS, False), (ANT, False)],
    ids=["quadruped", "quadruped-scoped", "lone-letters", "ant"],
)
def test_mirror_restores_the_right_side_checked_by_usd_core(tmp_path, limbs, scoped):
    robot = Robot(limbs, scoped=scoped)
    rng = np.random.default_rng(4)
    spaces = robot.spaces(rng)
    scrambled = spaces.copy()
    scrambled[robot.right] = frames(rng, spaces[robot.right, 3, :3])  # other frames, same positions
    path = tmp_path / "robot.usda"
    prims = write_xform_rig(path, robot, {None: scrambled})
    out = tmp_path / "mirrored.usda"
    report = mirror_file(path, MirrorOptions(mode="symmetric"), output=out)
    (rig,) = report.rigs
    assert {(p.left, p.right) for p in rig.pairs} == _expected(robot, prims)
    assert rig.plane.plane == "xz" and rig.center == ["/World", "/World/Root", prims[0]] and rig.unpaired == []
    everything = [prims[i] for i in range(len(robot.names))]
    np.testing.assert_allclose(world_matrices(out, everything), spaces, atol=1e-9)
    np.testing.assert_allclose(world_matrices(path, everything)[robot.left], spaces[robot.left], atol=1e-9)


@pytest.mark.parametrize(
    "limbs,method",
    [(QUADRUPED, None), (LONE_LETTERS, "name:armL/armR"), (ANT, "name:left/right")],
    ids=["quadruped", "lone-letters", "ant"],
)
def test_asymmetric_pair_rule_on_the_same_rigs(tmp_path, limbs, method):
    """Xforms pair by name only in the rule: the quadruped gives nothing to judge, the
    lone-letter rig and the ant's named legs are judged; a turned body is found."""
    robot = Robot(limbs)
    spaces = robot.spaces(np.random.default_rng(5))
    prims = write_xform_rig(tmp_path / "clean.usda", robot, {None: spaces})
    only = CheckOptions(select=["asymmetric-pair"])
    assert check_file(tmp_path / "clean.usda", only).findings == []
    turned = robot.right[0]
    angle = np.radians(20.0)
    turn = np.eye(4)
    turn[:2, :2] = [[np.cos(angle), np.sin(angle)], [-np.sin(angle), np.cos(angle)]]
    spaces[turned] = turn @ spaces[turned]
    write_xform_rig(tmp_path / "turned.usda", robot, {None: spaces})
    findings = check_file(tmp_path / "turned.usda", only).findings
    if method is None:
        assert findings == []  # no name pairs: no rig to judge
        return
    (finding,) = findings
    assert finding.prim == prims[turned] and finding.data["left"] == prims[robot.left[0]]
    assert finding.data["method"] == method
    assert finding.data["angle"] == pytest.approx(20.0, abs=1e-6)


def test_cli_dry_run_json_on_a_scoped_robot(tmp_path):
    robot = Robot(QUADRUPED, scoped=True)
    path = tmp_path / "robot.usda"
    prims = write_xform_rig(path, robot, {None: robot.spaces(np.random.default_rng(6))})
    proc = subprocess.run(
        [sys.executable, "-m", "usd_xform", "mirror", str(path), "--dry-run", "--format", "json"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    (rig,) = json.loads(proc.stdout)["rigs"]
    pairs = {(p["left"], p["right"]) for p in rig["pairs"]}
    assert pairs == _expected(robot, prims)
    kinds = {(left.split("/")[-2], right.split("/")[-2]) for left, right in pairs if left.endswith("/mesh")}
    assert kinds == {("collisions", "collisions"), ("visuals", "visuals")}
    assert rig["plane"]["plane"] == "xz" and rig["mode"]["mode"] == "symmetric"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robot.usda"]
