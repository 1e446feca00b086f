"""Euler angles <-> matrices, pinned against usd-core's rotate ops."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pxr import Gf, Usd, UsdGeom

from usd_xform.conventions import RotationOrder
from usd_xform.xmath import euler_from_matrix, matrix_from_euler, unroll_euler

from .usd_oracle import author_stack, local

ORDERS = [o.value for o in RotationOrder]


def axis_of(order: str, position: int) -> int:
    return "XYZ".index(order[position])


@pytest.mark.parametrize("order", ORDERS)
def test_matrix_from_euler_matches_usd_rotate_op(order):
    rng = np.random.default_rng(22)
    angles = rng.uniform(-360.0, 360.0, (20, 3))
    stage = Usd.Stage.CreateInMemory()
    ours = matrix_from_euler(angles, order)
    for n, a in enumerate(angles):
        xform = author_stack(stage, f"/R{n}", [(f"rotate{order}", a, "double", "", False)])
        np.testing.assert_allclose(ours[n], local(xform)[:3, :3], rtol=0, atol=1e-14)


@pytest.mark.parametrize("order", ORDERS)
def test_golden_values(order):
    # (10, 20, 30) degrees through the schema's own AddRotateABCOp, for each order.
    stage = Usd.Stage.CreateInMemory()
    xform = UsdGeom.Xform.Define(stage, "/R")
    getattr(xform, f"AddRotate{order}Op")().Set(Gf.Vec3d(10.0, 20.0, 30.0))
    np.testing.assert_allclose(
        matrix_from_euler([10.0, 20.0, 30.0], RotationOrder(order)), local(xform)[:3, :3], atol=1e-14
    )
    i, j, k = (axis_of(order, p) for p in range(3))
    assert (i, j, k) == tuple("XYZ".index(c) for c in order)


def test_literal_golden_xyz():
    # rotateXYZ(10, 20, 30) as printed by usd-core 26.11 (GetLocalTransformation).
    expected = [
        [0.813798, 0.469846, -0.342020],
        [-0.440970, 0.882564, 0.163176],
        [0.378522, 0.018028, 0.925417],
    ]
    np.testing.assert_allclose(matrix_from_euler([10.0, 20.0, 30.0], "XYZ"), expected, atol=1e-6)


@pytest.mark.parametrize("order", ORDERS)
def test_euler_from_matrix_round_trips_with_documented_ranges(order):
    rng = np.random.default_rng(5)
    angles = rng.uniform(-720.0, 720.0, (2000, 3))
    R = matrix_from_euler(angles, order)
    e = euler_from_matrix(R, order)
    np.testing.assert_allclose(matrix_from_euler(e, order), R, rtol=0, atol=1e-14)
    middle = e[:, axis_of(order, 1)]
    assert np.all(np.abs(middle) <= 90.0)
    assert np.all(np.abs(e) <= 180.0)
    # The radian form agrees.
    np.testing.assert_allclose(euler_from_matrix(R, order, degrees=False), np.radians(e), atol=1e-14)


@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.parametrize("middle", [90.0, -90.0, 270.0])
def test_gimbal_lock_sets_third_angle_to_zero(order, middle):
    rng = np.random.default_rng(1)
    angles = rng.uniform(-180.0, 180.0, (200, 3))
    angles[:, axis_of(order, 1)] = middle
    R = matrix_from_euler(angles, order)
    e = euler_from_matrix(R, order)
    assert np.all(e[:, axis_of(order, 2)] == 0.0)
    np.testing.assert_allclose(np.abs(e[:, axis_of(order, 1)]), 90.0, atol=1e-12)
    np.testing.assert_allclose(matrix_from_euler(e, order), R, rtol=0, atol=1e-14)
    # Stable: the same rotation reached through a different split gives the same answer.
    for sign in (1.0, -1.0):
        shifted = angles.copy()
        shifted[:, axis_of(order, 0)] += 25.0
        shifted[:, axis_of(order, 2)] += 25.0 * sign
        R2 = matrix_from_euler(shifted, order)
        if np.allclose(R2, R, atol=1e-12):
            break
    else:
        pytest.fail("no split of the locked rotation found")
    np.testing.assert_allclose(euler_from_matrix(R2, order), e, atol=1e-9)


def brute_force_closest(angles, order, reference):
    """Every equivalent triple (two solutions, wraps -2..2 per angle), closest to reference."""
    i, j, k = (axis_of(order, p) for p in range(3))
    other = angles.copy()
    other[i] += 180.0
    other[j] = 180.0 - angles[j]
    other[k] += 180.0
    best, best_d = None, np.inf
    for base in (angles, other):
        for wraps in itertools.product(range(-2, 3), repeat=3):
            candidate = base + 360.0 * np.array(wraps)
            d = np.sum((candidate - reference) ** 2)
            if d < best_d:
                best, best_d = candidate, d
    return best


@pytest.mark.parametrize("order", ORDERS)
def test_reference_gives_the_closest_equivalent(order):
    rng = np.random.default_rng(9)
    angles = rng.uniform(-180.0, 180.0, (50, 3))
    reference = angles + rng.uniform(-200.0, 200.0, (50, 3))
    R = matrix_from_euler(angles, order)
    e = euler_from_matrix(R, order, reference=reference)
    np.testing.assert_allclose(matrix_from_euler(e, order), R, atol=1e-13)
    for n in range(50):
        expected = brute_force_closest(euler_from_matrix(R[n], order), order, reference[n])
        np.testing.assert_allclose(e[n], expected, atol=1e-9)


def test_reference_broadcasts_and_keeps_exact_wraps():
    e = euler_from_matrix(
        matrix_from_euler([10.0, 20.0, 30.0]), reference=[[370.0, 20.0, -330.0], [10.0, 20.0, 30.0]]
    )
    assert e.shape == (2, 3)
    np.testing.assert_allclose(e, [[370.0, 20.0, -330.0], [10.0, 20.0, 30.0]], atol=1e-12)


def test_reference_at_gimbal_lock_keeps_the_reference_third_angle():
    angles = np.array([30.0, 90.0, 40.0])
    R = matrix_from_euler(angles, "XYZ")
    e = euler_from_matrix(R, "XYZ", reference=[31.0, 89.0, 41.0])
    np.testing.assert_allclose(e, [30.0 + 1.0, 90.0, 41.0], atol=1e-9)
    np.testing.assert_allclose(matrix_from_euler(e, "XYZ"), R, atol=1e-13)


@pytest.mark.parametrize("order", ORDERS)
def test_unroll_recovers_a_continuous_curve(order):
    n = np.arange(241)
    curve = np.stack([3.0 * n, 0.0 * n, -2.5 * n + 20.0], axis=-1)
    # The middle angle goes -150 -> 150 -> -150 in steps of 2.5 degrees: it crosses +-90
    # (where the decomposition flips solution) exactly on samples 24, 96, 144, 216.
    curve[:, axis_of(order, 1)] = 150.0 - 2.5 * np.abs(n - 120)
    locked = np.isin(n, [24, 96, 144, 216])
    samples = euler_from_matrix(matrix_from_euler(curve, order), order)
    assert np.max(np.abs(np.diff(samples, axis=0))) > 170.0  # decomposed one by one, it jumps
    samples[0] = curve[0]  # start on the curve's branch (-150 is outside the canonical range)
    unrolled = unroll_euler(samples, order)
    np.testing.assert_allclose(
        matrix_from_euler(unrolled, order), matrix_from_euler(curve, order), atol=1e-12
    )
    steps = np.abs(np.diff(unrolled, axis=0))
    assert steps.max() < 15.0
    # Away from the locked samples the original curve comes back exactly.
    np.testing.assert_allclose(unrolled[~locked], curve[~locked], atol=1e-9)


def test_unroll_keeps_batch_shape_and_first_sample():
    rng = np.random.default_rng(4)
    samples = rng.uniform(-180, 180, (5, 2, 3, 3))
    out = unroll_euler(samples, "ZXY")
    assert out.shape == samples.shape
    np.testing.assert_array_equal(out[0], samples[0])
    np.testing.assert_allclose(matrix_from_euler(out, "ZXY"), matrix_from_euler(samples, "ZXY"), atol=1e-12)


def test_shapes_are_kept():
    assert matrix_from_euler([1.0, 2.0, 3.0]).shape == (3, 3)
    assert matrix_from_euler(np.zeros((2, 4, 3))).shape == (2, 4, 3, 3)
    assert euler_from_matrix(np.eye(3)).shape == (3,)
    assert euler_from_matrix(np.broadcast_to(np.eye(3), (2, 5, 3, 3))).shape == (2, 5, 3)


def test_bad_input():
    with pytest.raises(ValueError, match="unknown rotation order 'XXY'"):
        matrix_from_euler([0, 0, 0], "XXY")
    with pytest.raises(ValueError, match=r"angles must have shape \(\.\.\., 3\)"):
        matrix_from_euler([0, 0])
    with pytest.raises(ValueError, match=r"R must have shape \(\.\.\., 3, 3\)"):
        euler_from_matrix(np.eye(4))
    with pytest.raises(ValueError, match=r"\(T, \.\.\., 3\)"):
        unroll_euler([0.0, 1.0, 2.0])
    assert np.allclose(matrix_from_euler([0, 0, 90], "zyx"), matrix_from_euler([0, 0, 90], RotationOrder.ZYX))


@settings(max_examples=60, deadline=None)
@given(
    st.sampled_from(ORDERS),
    st.lists(st.floats(-1e4, 1e4, allow_nan=False), min_size=3, max_size=3),
)
def test_round_trip_property(order, angles):
    R = matrix_from_euler(angles, order)
    np.testing.assert_allclose(matrix_from_euler(euler_from_matrix(R, order), order), R, rtol=0, atol=1e-13)
