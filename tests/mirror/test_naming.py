"""Pairing by side tokens on whole paths, for every built-in naming convention."""

from __future__ import annotations

import pytest

from usd_xform.errors import UsageError
from usd_xform.mirror.naming import (
    BUILTIN_PATTERNS,
    pair_by_leaf_name,
    pair_by_name,
    parse_pattern,
    patterns_for,
    placement_key,
    side_of,
)

# (left, right, pattern name) for every convention the issue names, plus DAZ-style lShldr.
STYLES = [
    ("Hips/LeftArm", "Hips/RightArm", "Left/Right"),
    ("Hips/mixamorig_LeftArm", "Hips/mixamorig_RightArm", "Left/Right"),
    ("Hips/mixamorigLeftArm", "Hips/mixamorigRightArm", "Left/Right"),
    ("Hips/left_arm", "Hips/right_arm", "left/right"),
    ("Hips/arm_left", "Hips/arm_right", "left/right"),
    ("Hips/LEFT_ARM", "Hips/RIGHT_ARM", "LEFT/RIGHT"),
    ("Hips/L_arm", "Hips/R_arm", "L_/R_"),
    ("Hips/l_arm", "Hips/r_arm", "l_/r_"),
    ("Hips/arm_L", "Hips/arm_R", "_L/_R"),
    ("Hips/upperarm_l", "Hips/upperarm_r", "_l/_r"),
    ("Hips/leg_joint_L_1", "Hips/leg_joint_R_1", "_L_/_R_"),
    ("Hips/LfArm", "Hips/RtArm", "Lf/Rt"),
    ("Hips/Lf_arm", "Hips/Rt_arm", "Lf/Rt"),
    ("Head/LEye", "Head/REye", "L/R"),
    ("Chest/lShldr", "Chest/rShldr", "L/R"),
    ("Hips/thighL", "Hips/thighR", "armL/armR"),
    ("Hips/armL_01", "Hips/armR_01", "armL/armR"),
    ("Hips/footL2", "Hips/footR2", "armL/armR"),
    ("Hips/UpperArmL", "Hips/UpperArmR", "armL/armR"),
    ("torso/leftback_leg_geom", "torso/rightback_leg_geom", "leftback/rightback"),
    ("torso/leftfoot", "torso/rightfoot", "leftback/rightback"),
]


@pytest.mark.parametrize("left,right,pattern", STYLES, ids=[s[0].split("/")[-1] for s in STYLES])
def test_every_builtin_style_pairs_both_ways(left, right, pattern):
    paths = ["Hips", right, "Hips/Spine", left]  # right listed first: pairing still reports left first
    pairs = pair_by_name(paths)
    assert [(paths[p.left], paths[p.right], p.pattern) for p in pairs] == [(left, right, pattern)]
    assert side_of(left) == "left" and side_of(right) == "right"


def test_a_pair_only_counts_when_both_paths_exist():
    assert pair_by_name(["Hips", "Hips/LeftArm", "Hips/Spine"]) == []


def test_whole_path_is_swapped_so_children_pair_under_paired_parents():
    paths = ["Hips", "Hips/LHand", "Hips/LHand/Thumb", "Hips/RHand", "Hips/RHand/Thumb", "Hips/LHand/Index"]
    pairs = {(paths[p.left], paths[p.right]) for p in pair_by_name(paths)}
    assert pairs == {("Hips/LHand", "Hips/RHand"), ("Hips/LHand/Thumb", "Hips/RHand/Thumb")}


def test_both_sides_swap_at_once_mujoco_capsules():
    """MuJoCo humanoid: left_foot/right_left_foot mirrors right_foot/left_right_foot."""
    base = "/humanoid/Geometry/torso/lower_waist/pelvis"
    left = f"{base}/left_thigh/left_shin/left_foot"
    right = f"{base}/right_thigh/right_shin/right_foot"
    paths = [left, f"{left}/left_left_foot", f"{left}/right_left_foot", right, f"{right}/right_right_foot", f"{right}/left_right_foot"]
    pairs = {(paths[p.left], paths[p.right]) for p in pair_by_name(paths)}
    assert pairs == {
        (left, right),
        (f"{left}/left_left_foot", f"{right}/right_right_foot"),
        (f"{left}/right_left_foot", f"{right}/left_right_foot"),
    }
    assert side_of(f"{left}/right_left_foot") == "left"


NOT_SIDES = [
    "Cleft", "Leftover", "upright", "Brighton", "Lfoo", "lowerLeg", "arm_Lx", "Rig",
    # a capital before the letter (acronyms), a lower-case l/r ending a word, a letter after it, a digit before
    "URL", "HDR", "BL", "meshURL_01", "ball", "bar", "wheel", "meshLOD", "setRGB", "isLeaf", "colorRGBA", "arm01L",
    # English words that open with left/right
    "leftover", "leftovers", "lefty", "leftist", "righteous", "rightful", "rightly", "rightness",
]


@pytest.mark.parametrize("name", NOT_SIDES)
def test_words_inside_other_words_are_not_side_tokens(name):
    assert side_of(name) is None
    assert pair_by_name([name, name.replace("L", "R").replace("l", "r")]) == []
    assert placement_key(name) == name


@pytest.mark.parametrize(
    "name,side",
    [
        ("pelvisL", "left"),  # a lower-case word and a lone capital: a side, whatever the word
        ("ctrlR", "right"),
        ("thighL_ctrlR", "left"),  # the first token decides
        ("rightback_leg_geom", "right"),
        ("leftwing", "left"),
        ("Hips/armL_001", "left"),
    ],
)
def test_lone_letters_and_side_words_run_into_a_token_have_a_side(name, side):
    assert side_of(name) == side


def test_a_side_word_run_into_a_token_without_its_twin_does_not_pair():
    """``rightback_leg_geom`` has no ``leftback_leg_geom``: no pair by name (the
    hierarchy pairs it, see test_robot_rigs), but its place is its twin's."""
    assert pair_by_name(["torso/back_leg/back_leg_geom", "torso/right_back_leg/rightback_leg_geom"]) == []
    assert placement_key("rightback_leg_geom") == placement_key("back_leg_geom") == "back_leg_geom"


def test_placement_keys_remove_every_side_token():
    assert placement_key("LeftArm/LeftHand") == placement_key("RightArm/RightHand") == "Arm/Hand"
    assert placement_key("left_foot/right_left_foot") == "_foot/__foot"
    assert placement_key("thighL/visuals") == placement_key("thighR/visuals") == "thigh/visuals"
    assert placement_key("thighL/visuals") != placement_key("thighR/collisions")
    assert placement_key("LEye", mask=0) == "LEye"  # no pattern bit: nothing removed


def test_user_patterns_are_tried_first_and_builtin_names_select_a_pattern():
    custom = parse_pattern("Lft=Rgt")
    pairs = pair_by_name(["Hips", "Hips/ArmLft", "Hips/ArmRgt"], patterns_for(["Lft=Rgt"]))
    assert [(p.left, p.right, p.pattern) for p in pairs] == [(1, 2, "Lft=Rgt")]
    assert custom.swapped("a/ArmLft/HandRgt") == "a/ArmRgt/HandLft"
    only = patterns_for(["L/R"], builtins=False)
    assert [p.name for p in only] == ["L/R"]
    assert pair_by_name(["LeftArm", "RightArm"], only) == []


@pytest.mark.parametrize("spec", ["Lft", "=Rgt", "L=L", "a/b=c", "x=y=z"])
def test_bad_user_patterns_are_usage_errors(spec):
    with pytest.raises(UsageError, match="pair pattern"):
        parse_pattern(spec)


def test_no_patterns_at_all_is_a_usage_error():
    with pytest.raises(UsageError, match="no pair patterns"):
        patterns_for([], builtins=False)


def test_leaf_names_pair_only_unique_compatible_leaves():
    # HumanIK end joints under differently numbered transform groups.
    paths = ["Hips", "a/Fight_transform3/Fight_LeftToeBase1", "a/Fight_transform4/Fight_RightToeBase1", "x/LeftEnd", "y/RightEnd", "z/RightEnd"]
    pairs = pair_by_leaf_name(paths, [1, 2, 3, 4, 5], lambda i, j: True)
    assert [(p.left, p.right, p.pattern) for p in pairs] == [(1, 2, "leaf:Left/Right")]  # RightEnd is ambiguous
    assert pair_by_leaf_name(paths, [1, 2], lambda i, j: False) == []
