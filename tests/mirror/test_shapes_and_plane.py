"""The numpy parts of asymmetric-pair by cause: shape residuals, parent pairs, causes
(anchors) and the consensus plane, on arrays built here."""

from __future__ import annotations

import numpy as np
import pytest

from usd_xform.conventions import Plane
from usd_xform.mirror.causes import anchors, parent_pairs
from usd_xform.mirror.plane import fit_offset, fit_plane, reflect_points
from usd_xform.mirror.shapes import ANY, AXIS, AXIS_FLIP, CUBE, NONE, TYPE_SYMMETRY, Symmetries, residual_angles
from usd_xform.read.xforms import SYMMETRIC_SHAPES

from .pair_scenes import turn
from .rigs import random_rotations

RNG = np.random.default_rng(11)


def _symmetries(kind: int, axis: int, count: int) -> Symmetries:
    return Symmetries(np.full(count, kind, dtype=np.int8), np.full(count, axis, dtype=np.int8),
                      np.full(count, "Capsule", dtype=object))


def _angle(a, b) -> np.ndarray:
    rel = a @ np.swapaxes(b, -1, -2)
    return np.degrees(np.arccos(np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1) / 2, -1, 1)))


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_turns_about_the_axis_leave_nothing_and_a_tilt_is_measured(axis):
    expected = random_rotations(RNG, 50)
    spins = RNG.uniform(-180, 180, size=50)
    target = np.array([turn(axis, s)[:3, :3] @ e for s, e in zip(spins, expected)])
    raw = _angle(expected, target)
    no = np.zeros(50, dtype=bool)
    assert np.allclose(residual_angles(expected, target, raw, no, _symmetries(AXIS, axis, 50)), 0, atol=1e-6)
    other = (axis + 1) % 3
    tilted = np.array([turn(other, 10.0)[:3, :3] @ t for t in target])
    found = residual_angles(expected, tilted, _angle(expected, tilted), no, _symmetries(AXIS, axis, 50))
    assert np.allclose(found, 10.0, atol=1e-6)
    flipped = np.array([turn(other, 180.0)[:3, :3] @ t for t in target])
    flipped_raw = _angle(expected, flipped)
    assert np.allclose(residual_angles(expected, flipped, flipped_raw, no, _symmetries(AXIS, axis, 50)), 180, atol=1e-6)
    assert np.allclose(residual_angles(expected, flipped, flipped_raw, no, _symmetries(AXIS_FLIP, axis, 50)), 0,
                       atol=1e-6)


def test_cube_rotations_sphere_mesh_and_handedness():
    expected = random_rotations(RNG, 24)
    quarter = [turn(a, 90.0 * k)[:3, :3] for a in range(3) for k in range(4)]
    target = np.array([quarter[k % 12] @ quarter[(5 * k + 3) % 12] @ e for k, e in enumerate(expected)])
    raw = _angle(expected, target)
    no = np.zeros(24, dtype=bool)
    cube = _symmetries(CUBE, 0, 24)
    assert np.allclose(residual_angles(expected, target, raw, no, cube), 0, atol=1e-6)
    turned = np.array([turn(2, 30.0)[:3, :3] @ t for t in target])
    assert np.allclose(residual_angles(expected, turned, _angle(expected, turned), no, cube), 30, atol=1e-6)
    assert np.allclose(residual_angles(expected, turned, raw, no, _symmetries(ANY, 0, 24)), 0)
    assert np.array_equal(residual_angles(expected, turned, raw, no, _symmetries(NONE, 0, 24)), raw)
    mismatch = np.ones(24, dtype=bool)
    assert np.array_equal(residual_angles(expected, turned, np.full(24, 180.0), mismatch, cube), np.full(24, 180.0))


def test_the_shape_types_are_the_ones_the_read_pass_keeps():
    assert set(TYPE_SYMMETRY) == SYMMETRIC_SHAPES


def test_parent_pairs_in_either_order_never_a_shared_parent():
    #            0 center, 1 L, 2 R, 3 L child, 4 R child, 5 child of R under L's child's place, 6 and 7 under center
    parents = np.array([-1, 0, 0, 1, 2, 2, 0, 0])
    left, right = np.array([1, 3, 4, 6]), np.array([2, 4, 3, 7])
    assert parent_pairs(parents, left, right).tolist() == [-1, 0, 0, -1]
    assert parent_pairs(parents, np.array([3]), np.array([5])).tolist() == [-1]  # 5's parent 2, 3's 1: pair 0
    assert parent_pairs(parents, np.array([1, 3]), np.array([2, 5])).tolist() == [-1, 0]


def test_anchors_follow_chains_top_down():
    # pairs: 0 top cause, 1 and 2 below it (2 below 1), 3 a hidden sphere turn, 4 below 3, 5 excused, 6 below 5
    parents = np.array([-1, 0, 1, -1, 3, -1, 5])
    inherited = np.array([False, True, True, False, True, False, True])
    reportable = np.array([True, True, True, False, True, False, True])
    excused = np.array([False, False, False, False, False, True, False])
    assert anchors(inherited, parents, reportable, excused).tolist() == [0, 0, 0, -1, 4, -2, -2]


def test_a_bad_chain_does_not_move_the_consensus_plane():
    left = RNG.normal(size=(7, 3)) + [2, 0, 0]
    right = reflect_points(left, Plane.YZ)
    right[3:] += [0.5, 0, 0]  # a chain of four, top 3, moved together
    parents = np.array([-1, -1, -1, -1, 3, 4, 5])
    assert np.median((left[:, 0] + right[:, 0]) / 2) == pytest.approx(0.25)  # what the median took
    assert fit_offset(left, right, Plane.YZ, 0.05, parents) == pytest.approx(0.0, abs=1e-12)
    assert fit_offset(left, right, Plane.YZ, 0.05) == pytest.approx(0.25)  # the chain's four votes win
    best = fit_plane(left, right, tolerance=0.05, parents=parents)[0]
    assert best.plane is Plane.YZ and best.offset == pytest.approx(0.0, abs=1e-12)
    assert np.count_nonzero(best.errors < 1e-9) == 3


def test_stray_pairs_leave_the_median():
    left = RNG.normal(size=(9, 3)) + [2, 0, 0]
    right = reflect_points(left, Plane.YZ, 0.3) + RNG.normal(size=(9, 3)) * 1e-3
    mid = (left[:, 0] + right[:, 0]) / 2
    assert fit_offset(left, right, Plane.YZ, 0.05) == pytest.approx(float(np.median(mid)))
