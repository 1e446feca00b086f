"""nearest_rotation and orthonormalize."""

from __future__ import annotations

import numpy as np

from usd_xform.xmath import (
    compose_matrix,
    decompose_matrix,
    matrix_from_euler,
    matrix_metrics,
    nearest_rotation,
    orthonormalize,
)


def test_nearest_rotation_is_proper_and_fixes_rotations():
    rng = np.random.default_rng(51)
    R = matrix_from_euler(rng.uniform(-180, 180, (200, 3)))
    np.testing.assert_allclose(nearest_rotation(R), R, atol=1e-14)
    noisy = R + rng.normal(scale=1e-3, size=R.shape)
    Q = nearest_rotation(noisy)
    np.testing.assert_allclose(Q @ np.swapaxes(Q, -1, -2), np.broadcast_to(np.eye(3), Q.shape), atol=1e-13)
    np.testing.assert_allclose(np.linalg.det(Q), 1.0, atol=1e-13)
    assert np.abs(Q - R).max() < 1e-2
    # Closest: no random rotation is nearer (Frobenius) than the answer.
    others = matrix_from_euler(rng.uniform(-180, 180, (200, 3)))
    assert np.all(np.linalg.norm(noisy - Q, axis=(1, 2)) <= np.linalg.norm(noisy - others, axis=(1, 2)))


def test_nearest_rotation_of_a_reflection_is_proper_and_4x4_keeps_the_rest():
    reflected = np.diag([1.0, 1.0, -1.0]) @ matrix_from_euler([10, 20, 30])
    Q = nearest_rotation(reflected)
    assert np.isclose(np.linalg.det(Q), 1.0)
    M = compose_matrix([1.0, 2.0, 3.0], [10, 20, 30], scale=[1.0, 1.1, 0.9], shear=[0.1, 0, 0])
    out = nearest_rotation(M)
    np.testing.assert_array_equal(out[3], M[3])
    np.testing.assert_array_equal(out[:, 3], M[:, 3])
    assert np.isclose(np.linalg.det(out[:3, :3]), 1.0)


def test_orthonormalize_removes_shear_keeps_position_lengths_and_handedness():
    rng = np.random.default_rng(52)
    M = compose_matrix(
        rng.normal(size=(100, 3)),
        rng.uniform(-180, 180, (100, 3)),
        scale=rng.uniform(0.5, 3, (100, 3)) * np.where(rng.random((100, 1)) < 0.3, -1.0, 1.0),
        shear=rng.normal(scale=0.2, size=(100, 3)),
    )
    out = orthonormalize(M)
    metrics, before = matrix_metrics(out), matrix_metrics(M)
    assert np.all(metrics.shear_angle < 1e-10)
    np.testing.assert_array_equal(metrics.handedness, before.handedness)
    np.testing.assert_allclose(
        np.linalg.norm(out[:, :3, :3], axis=-1), np.linalg.norm(M[:, :3, :3], axis=-1), rtol=1e-13
    )
    np.testing.assert_array_equal(out[:, 3], M[:, 3])
    unit = orthonormalize(M, keep_scale=False)
    np.testing.assert_allclose(np.linalg.norm(unit[:, :3, :3], axis=-1), 1.0, rtol=1e-13)
    # Already orthogonal matrices are left alone.
    clean = compose_matrix([1, 2, 3], [40, -20, 75], scale=[2.0, -1.0, 0.5])
    np.testing.assert_allclose(orthonormalize(clean), clean, atol=1e-14)
    # No row is preferred: shear is shared out symmetrically, unlike Gram-Schmidt.
    d = decompose_matrix(orthonormalize(compose_matrix(shear=[0.3, 0.0, 0.0])))
    assert abs(d.euler[2]) > 1.0


def test_zero_rows_stay_zero():
    M = np.diag([1.0, 0.0, 2.0, 1.0])
    out = orthonormalize(M)
    np.testing.assert_allclose(out, M, atol=1e-15)
