"""Plane fitting, the geometric fallback and the combined pairing on synthetic rigs."""

from __future__ import annotations

import numpy as np
import pytest

from usd_xform.conventions import Plane
from usd_xform.errors import UsageError
from usd_xform.mirror.geometric import depths, near_pairs, pair_by_position
from usd_xform.mirror.naming import BUILTIN_PATTERNS
from usd_xform.mirror.pairing import find_pairs
from usd_xform.mirror.plane import fit_plane, plane_errors, reflect_points, rig_size

RNG = np.random.default_rng(22)


def _matrices(positions):
    m = np.tile(np.eye(4), (len(positions), 1, 1))
    m[:, 3, :3] = positions
    return m


def _arm_rig(plane: Plane, offset: float, left: str = "Left{}", right: str = "Right{}"):
    """Hips -> Spine -> (Left/Right) Shoulder -> Arm -> Hand, mirrored through ``plane``."""
    a = plane.normal_axis
    other = [i for i in range(3) if i != a]
    center = np.zeros((2, 3))
    center[:, a] = offset
    center[1, other[0]] = 10.0
    side = np.zeros((3, 3))
    side[:, a] = offset + np.array([3.0, 8.0, 12.0])
    side[:, other[0]] = 12.0 - np.arange(3)
    side[:, other[1]] = [0.5, -1.0, 2.0]
    names = ["Hips", "Hips/Spine"]
    chain_l = ["Shoulder", "Arm", "Hand"]
    paths_l = ["Hips/Spine/" + "/".join(left.format(c) for c in chain_l[: k + 1]) for k in range(3)]
    paths_r = ["Hips/Spine/" + "/".join(right.format(c) for c in chain_l[: k + 1]) for k in range(3)]
    paths = names + paths_l + paths_r
    parents = np.array([-1, 0, 1, 2, 3, 1, 5, 6])
    positions = np.concatenate([center, side, reflect_points(side, plane, offset)])
    return paths, parents, positions


@pytest.mark.parametrize("plane", list(Plane))
@pytest.mark.parametrize("offset", [0.0, 0.37])
def test_plane_fit_finds_axis_and_offset(plane, offset):
    left = RNG.normal(size=(6, 3)) * 5
    left[:, plane.normal_axis] = offset + np.abs(left[:, plane.normal_axis]) + 1
    right = reflect_points(left, plane, offset)
    best = fit_plane(left, right)[0]
    assert best.plane is plane and best.offset == pytest.approx(offset, abs=1e-12)
    assert best.residual < 1e-12
    others = fit_plane(left, right)[1:]
    assert all(f.residual > 0.1 for f in others)


def test_reflect_points_keeps_shape_and_is_an_involution():
    pts = RNG.normal(size=(2, 5, 3))
    once = reflect_points(pts, Plane.XZ, 1.5)
    assert once.shape == pts.shape
    np.testing.assert_allclose(once[..., 1], 3.0 - pts[..., 1])
    np.testing.assert_allclose(reflect_points(once, Plane.XZ, 1.5), pts)
    assert rig_size(np.zeros((3, 3))) == 1.0


def test_depths():
    assert depths(np.array([-1, 0, 1, 0, -1, 4])).tolist() == [0, 1, 2, 1, 0, 1]


@pytest.mark.parametrize("plane", list(Plane))
def test_geometric_fallback_pairs_chains_top_down(plane):
    paths, parents, positions = _arm_rig(plane, 0.2, "A{}", "B{}")  # no side tokens at all
    result = pair_by_position(parents, positions, [], plane, 0.2, tolerance=0.01)
    assert sorted((i, j) for i, j, _ in result.pairs) == [(2, 5), (3, 6), (4, 7)]
    assert result.center == [0, 1] and result.unpaired == []


def test_geometric_fallback_needs_mirrored_parents_and_same_depth():
    paths, parents, positions = _arm_rig(Plane.YZ, 0.0, "A{}", "B{}")
    parents = parents.copy()
    parents[5] = 0  # right shoulder hangs from the hips instead of the spine
    result = pair_by_position(parents, positions, [], Plane.YZ, 0.0, tolerance=0.01)
    assert result.pairs == [] and sorted(result.unpaired) == [2, 3, 4, 5, 6, 7]


def test_geometric_fallback_left_sign_and_sided_joints_are_not_center():
    paths, parents, positions = _arm_rig(Plane.YZ, 0.0, "A{}", "B{}")
    flipped = pair_by_position(parents, positions, [], Plane.YZ, 0.0, 0.01, left_sign=-1.0)
    assert sorted((i, j) for i, j, _ in flipped.pairs) == [(5, 2), (6, 3), (7, 4)]
    sided = np.zeros(len(paths), dtype=bool)
    sided[1] = True
    assert 1 in pair_by_position(parents, positions, [], Plane.YZ, 0.0, 0.01, sided=sided).unpaired


@pytest.mark.parametrize("plane", list(Plane))
@pytest.mark.parametrize("style", [("Left{}", "Right{}"), ("{}_l", "{}_r"), ("L{}", "R{}"), ("{}_L_1", "{}_R_1")])
def test_find_pairs_by_name_fits_the_plane(plane, style):
    paths, parents, positions = _arm_rig(plane, -0.25, *style)
    pairing = find_pairs(paths, parents, _matrices(positions), BUILTIN_PATTERNS)
    assert [(p.left, p.right) for p in pairing.pairs] == [(2, 5), (3, 6), (4, 7)]
    assert all(p.method.startswith("name:") for p in pairing.pairs)
    assert pairing.plane.plane is plane and pairing.plane.offset == pytest.approx(-0.25)
    assert pairing.plane.residual < 1e-9 and pairing.fitted
    assert pairing.center == [0, 1] and pairing.unpaired == []


def test_find_pairs_falls_back_to_geometry_and_reports_unpaired():
    paths, parents, positions = _arm_rig(Plane.YZ, 0.0)
    paths[7] = "Hips/Spine/RightShoulder/RightArm/genrig_Paw"  # hand named differently
    paths.append("Hips/Spine/LeftShoulder/Extra")
    parents = np.append(parents, 2)
    positions = np.vstack([positions, [20.0, 5.0, 5.0]])
    pairing = find_pairs(paths, parents, _matrices(positions), BUILTIN_PATTERNS)
    methods = {(p.left, p.right): p.method for p in pairing.pairs}
    assert methods == {(2, 5): "name:Left/Right", (3, 6): "name:Left/Right", (4, 7): "geometric"}
    assert pairing.unpaired == [8]


def test_find_pairs_without_names_tries_every_plane():
    paths, parents, positions = _arm_rig(Plane.XY, 0.0, "A{}", "B{}")
    pairing = find_pairs(paths, parents, _matrices(positions), BUILTIN_PATTERNS)
    assert pairing.plane.plane is Plane.XY and len(pairing.pairs) == 3
    assert {p.method for p in pairing.pairs} == {"geometric"}


def test_given_plane_and_offset_are_kept_and_errors_measured():
    paths, parents, positions = _arm_rig(Plane.YZ, 0.0)
    pairing = find_pairs(paths, parents, _matrices(positions), BUILTIN_PATTERNS, plane="yz", offset=1.0)
    assert not pairing.fitted and pairing.plane.offset == 1.0
    np.testing.assert_allclose([p.position_error for p in pairing.pairs], 2.0)


def test_nothing_to_pair_is_a_usage_error():
    positions = np.array([[0.0, 0, 0], [0, 1, 0]])
    with pytest.raises(UsageError, match="no left/right pairs"):
        find_pairs(["a", "a/b"], np.array([-1, 0]), _matrices(positions), BUILTIN_PATTERNS, where="/Skel")
    with pytest.raises(UsageError, match="/Skel: --plane auto needs"):
        find_pairs(["a", "a/b"], np.array([-1, 0]), _matrices(positions), BUILTIN_PATTERNS, geometric=False, where="/Skel")


@pytest.mark.parametrize("tolerance", [0.05, 0.3, 2.0, np.inf])
def test_near_pairs_finds_what_comparing_every_pair_finds(tolerance):
    rng = np.random.default_rng(11)
    a, b = rng.uniform(-1, 1, size=(300, 3)), rng.uniform(-1, 1, size=(200, 3))
    b[:50] = a[:50] + rng.normal(size=(50, 3)) * 0.01  # some close, some coincident
    b[50:60] = a[60:70]
    group_a, group_b = rng.integers(0, 3, 300), rng.integers(0, 3, 200)
    ia, ib, dist = near_pairs(a, b, group_a, group_b, tolerance)
    every = np.linalg.norm(a[:, None] - b[None], axis=-1)
    expected = np.argwhere((every <= tolerance) & (group_a[:, None] == group_b[None]))
    assert sorted(zip(ia.tolist(), ib.tolist())) == sorted(map(tuple, expected.tolist()))
    np.testing.assert_allclose(dist, every[ia, ib])


def test_near_pairs_far_from_the_origin_with_a_tiny_tolerance():
    a = np.array([[1e15, 0.0, 0.0], [1e15, 1.0, 0.0], [-1e300, 0.0, 0.0]])
    b = a + [0.0, 1e-12, 0.0]
    ia, ib, _ = near_pairs(a, b, np.zeros(3, dtype=np.int64), np.zeros(3, dtype=np.int64), 1e-6)
    assert sorted(zip(ia.tolist(), ib.tolist())) == [(0, 0), (1, 1), (2, 2)]


def test_geometric_fallback_pairs_a_wide_level_without_comparing_every_pair():
    """20,000 unnamed pairs under one root: comparing every left with every right
    would take 3.2 GB; the grid join takes a few MB."""
    rng = np.random.default_rng(12)
    left = rng.uniform([1, -100, -100], [100, 100, 100], size=(20_000, 3))
    positions = np.concatenate([[[0.0, 0, 0]], left, reflect_points(left, Plane.YZ)])
    parents = np.array([-1] + [0] * 40_000)
    result = pair_by_position(parents, positions, [], Plane.YZ, 0.0, tolerance=1e-6)
    assert sorted((i, j) for i, j, _ in result.pairs) == [(k, k + 20_000) for k in range(1, 20_001)]
    assert result.center == [0] and result.unpaired == []


def test_geometric_sides_follow_the_parents_pair():
    """Below a pair the children are that pair's sides wherever they lie: a child of
    the left joint across the plane is still the left one, a child on the plane is
    not a center joint."""
    positions = np.array([[0.0, 0, 0], [2, 1, 0], [-2, 1, 0], [-0.5, 2, 0], [0.5, 2, 0], [0, 3, 0], [0, 3, 0]])
    parents = np.array([-1, 0, 0, 1, 2, 1, 2])
    result = pair_by_position(parents, positions, [(1, 2)], Plane.YZ, 0.0, tolerance=0.01)
    assert sorted((i, j) for i, j, _ in result.pairs) == [(3, 4), (5, 6)]
    assert result.center == [0] and result.unpaired == []
    flipped = pair_by_position(parents, positions, [(2, 1)], Plane.YZ, 0.0, tolerance=0.01)  # names say 2 is left
    assert sorted((i, j) for i, j, _ in flipped.pairs) == [(4, 3), (6, 5)]


def test_geometric_places_keep_twins_together_and_never_cross():
    """Two coincident children per side; the places say which is which, and a child
    whose twin is missing stays unpaired rather than taking its sibling's twin."""
    positions = np.array([[0.0, 0, 0], [2, 1, 0], [-2, 1, 0], [2, 1, 0], [2, 1, 0], [-2, 1, 0], [-2, 1, 0]])
    parents = np.array([-1, 0, 0, 1, 1, 2, 2])
    places = ["root", "A", "B", "visuals", "collisions", "collisions", "visuals"]
    result = pair_by_position(parents, positions, [], Plane.YZ, 0.0, 0.01, places=places)
    assert sorted((i, j) for i, j, _ in result.pairs) == [(1, 2), (3, 6), (4, 5)]
    places[6] = "extra"  # the right visuals copy is something else: left visuals has no twin
    result = pair_by_position(parents, positions, [], Plane.YZ, 0.0, 0.01, places=places)
    assert sorted((i, j) for i, j, _ in result.pairs) == [(1, 2), (3, 6), (4, 5)]  # no twin on either side
    places[5] = "visuals"  # right: visuals and extra; left: visuals and collisions
    result = pair_by_position(parents, positions, [], Plane.YZ, 0.0, 0.01, places=places)
    assert sorted((i, j) for i, j, _ in result.pairs) == [(1, 2), (3, 5), (4, 6)]
    places[4] = "visuals/x"  # other groups above the leaf: never a candidate
    result = pair_by_position(parents, positions, [], Plane.YZ, 0.0, 0.01, places=places)
    assert sorted((i, j) for i, j, _ in result.pairs) == [(1, 2), (3, 5)] and result.unpaired == [4, 6]


def test_structure_pairs_follow_the_parents_sides():
    """MuJoCo-style capsules under paired feet, positions scrambled: the left-named
    capsule of the right foot pairs with the right-named one of the left foot, and
    the pair's left is the one below the left foot."""
    paths = ["pelvis", "pelvis/left_foot", "pelvis/right_foot", "pelvis/left_foot/right_cap", "pelvis/right_foot/left_cap_x"]
    parents = np.array([-1, 0, 0, 1, 2])
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [-1, 0, 0], [5, 5, 5], [-7, 1, 2]])
    pairing = find_pairs(paths, parents, _matrices(positions), BUILTIN_PATTERNS)
    methods = {(paths[p.left], paths[p.right]): p.method for p in pairing.pairs}
    assert methods == {
        ("pelvis/left_foot", "pelvis/right_foot"): "name:left/right",
        ("pelvis/left_foot/right_cap", "pelvis/right_foot/left_cap_x"): "structure",
    }


@pytest.mark.parametrize("geometric", [True, False])
def test_a_side_word_without_its_twin_by_name_pairs_with_its_place_not_a_neighbour(geometric):
    """``rightback_leg_geom`` is right-named and the only sided child of the right leg;
    ``left_aux`` the only left-named one of the left leg.  Structure would pair them;
    the twin ``back_leg_geom`` (the same place without side tokens) takes it instead,
    by position, or nothing does."""
    paths = ["torso", "torso/left_back_leg", "torso/right_back_leg", "torso/left_back_leg/back_leg_geom",
             "torso/left_back_leg/left_aux", "torso/right_back_leg/rightback_leg_geom"]
    parents = np.array([-1, 0, 0, 1, 1, 2])
    positions = np.array([[0.0, 0, 0], [1, -1, 0], [-1, -1, 0], [1.5, -1, 0], [1.2, -1, 0.5], [-1.5, -1, 0]])
    pairing = find_pairs(paths, parents, _matrices(positions), BUILTIN_PATTERNS, geometric=geometric)
    methods = {(paths[p.left], paths[p.right]): p.method for p in pairing.pairs}
    expected = {("torso/left_back_leg", "torso/right_back_leg"): "name:left/right"}
    if geometric:
        expected[("torso/left_back_leg/back_leg_geom", "torso/right_back_leg/rightback_leg_geom")] = "geometric"
    assert methods == expected
    assert 4 in pairing.unpaired


def test_plane_errors_in_batches_equal_the_whole():
    """plane_errors measures (and with ``rows`` gathers) large inputs a batch at a time:
    the batches joined are the one-shot errors, bit for bit."""
    from usd_xform.mirror.plane import _ERRORS_CHUNK

    rng = np.random.default_rng(4)
    n = 2 * _ERRORS_CHUNK + 7
    left, right = rng.normal(size=(n, 3)) * 10, rng.normal(size=(n, 3)) * 10
    whole = np.linalg.norm(reflect_points(left, Plane.XZ, 0.3) - right, axis=-1)
    assert np.array_equal(plane_errors(left, right, Plane.XZ, 0.3), whole)
    points = np.concatenate([left, right])
    lefts, rights = rng.permutation(n), rng.permutation(n) + n
    rows = plane_errors(points, points, Plane.XZ, 0.3, rows=(lefts, rights))
    assert np.array_equal(rows, np.linalg.norm(reflect_points(points[lefts], Plane.XZ, 0.3) - points[rights], axis=-1))
