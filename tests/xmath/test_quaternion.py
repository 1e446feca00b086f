"""Quaternions against Gf."""

from __future__ import annotations

import numpy as np
from pxr import Gf

from usd_xform.xmath import (
    matrix_from_euler,
    matrix_from_quaternion,
    quaternion_from_matrix,
    quaternion_multiply,
)


def random_unit(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def gf_matrix(q) -> np.ndarray:
    return np.array(Gf.Matrix3d(Gf.Rotation(Gf.Quatd(*q))))


def test_matrix_from_quaternion_matches_gf():
    rng = np.random.default_rng(2)
    for q in random_unit(rng, 100):
        np.testing.assert_allclose(matrix_from_quaternion(q), gf_matrix(q), rtol=0, atol=1e-14)


def test_quaternion_from_matrix_matches_gf_up_to_sign_and_has_w_non_negative():
    rng = np.random.default_rng(3)
    R = matrix_from_euler(rng.uniform(-180, 180, (300, 3)), "YZX")
    q = quaternion_from_matrix(R)
    assert np.all(q[:, 0] >= 0.0)
    for r, ours in zip(R, q):
        gf = Gf.Matrix4d().SetRotate(Gf.Matrix3d(r.tolist())).ExtractRotationQuat()
        expected = np.array([gf.GetReal(), *gf.GetImaginary()])
        expected *= np.sign(expected[0]) or 1.0
        np.testing.assert_allclose(ours, expected, atol=1e-12)
    np.testing.assert_allclose(matrix_from_quaternion(q), R, atol=1e-14)


def test_half_turns_are_accurate_and_canonical():
    # w == 0: the first nonzero of (x, y, z) is made positive.
    for axis in np.eye(3):
        R = matrix_from_quaternion(np.concatenate([[0.0], -axis]))
        q = quaternion_from_matrix(R)
        np.testing.assert_allclose(q, np.concatenate([[0.0], axis]), atol=1e-15)
    tilted = np.array([1e-9, 0.6, -0.8, 0.0])
    np.testing.assert_allclose(
        quaternion_from_matrix(matrix_from_quaternion(tilted)), tilted / np.linalg.norm(tilted), atol=1e-15
    )


def test_normalizes_and_zero_is_identity():
    np.testing.assert_array_equal(matrix_from_quaternion([0.0, 0.0, 0.0, 0.0]), np.eye(3))
    np.testing.assert_allclose(
        matrix_from_quaternion([2.0, 0.0, 0.0, 2.0]), matrix_from_euler([0, 0, 90]), atol=1e-15
    )


def test_unnormalized_formula_matches_gf_matrix3d():
    rng = np.random.default_rng(10)
    for q in rng.normal(size=(30, 4)) * rng.uniform(0.5, 2.0, (30, 1)):
        expected = np.array(Gf.Matrix3d(Gf.Quatd(*q)))
        np.testing.assert_allclose(matrix_from_quaternion(q, normalize=False), expected, rtol=0, atol=1e-13)


def test_multiply_matches_gf_and_composes_row_vector_matrices():
    rng = np.random.default_rng(8)
    a, b = random_unit(rng, 20), random_unit(rng, 20)
    ab = quaternion_multiply(a, b)
    for x, y, z in zip(a, b, ab):
        gf = Gf.Quatd(*x) * Gf.Quatd(*y)
        np.testing.assert_allclose(z, [gf.GetReal(), *gf.GetImaginary()], atol=1e-15)
    np.testing.assert_allclose(
        matrix_from_quaternion(ab), matrix_from_quaternion(b) @ matrix_from_quaternion(a), atol=1e-14
    )


def test_batch_shapes():
    assert matrix_from_quaternion(np.ones((2, 3, 4))).shape == (2, 3, 3, 3)
    assert quaternion_from_matrix(np.broadcast_to(np.eye(3), (5, 1, 3, 3))).shape == (5, 1, 4)
    np.testing.assert_array_equal(quaternion_from_matrix(np.eye(3)), [1.0, 0.0, 0.0, 0.0])
