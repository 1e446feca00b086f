"""matrix_metrics: hand cases, agreement with Gf, and speed."""

from __future__ import annotations

import time

import numpy as np
from pxr import Gf

from usd_xform.xmath import compose_matrix, matrix_metrics


def test_hand_cases():
    M = np.broadcast_to(np.eye(4), (7, 4, 4)).copy()
    M[1, :3, :3] = np.diag([2.0, 3.0, -4.0])  # reflection, no shear
    M[2, 1, :3] = [np.tan(np.radians(10.0)), 1.0, 0.0]  # row 1 tilted 10 degrees towards row 0
    M[3, 2, :3] = 0.0  # singular
    M[4, 3, 3] = 2.0  # projective
    M[5, 0, 1] = np.inf
    M[6] *= 1e-6  # uniformly tiny: not singular
    M[6, 3, 3] = 1.0
    m = matrix_metrics(M)
    np.testing.assert_allclose(m.shear_angle[:3], [0.0, 0.0, 10.0], atol=1e-12)
    np.testing.assert_allclose(m.determinant[:2], [1.0, -24.0])
    np.testing.assert_array_equal(m.handedness, [1, -1, 1, 0, 1, 0, 1])
    np.testing.assert_array_equal(m.singular, [False, False, False, True, False, False, False])
    np.testing.assert_array_equal(m.non_finite, [False] * 5 + [True, False])
    np.testing.assert_array_equal(m.projective, [False, False, False, False, True, False, False])
    assert np.isnan(m.shear_angle[5]) and np.isnan(m.determinant[5])
    assert m.shear_angle[3] == 0.0  # a zero row has no angle


def test_round_off_in_the_last_column_is_not_projective():
    M = np.broadcast_to(np.eye(4), (3, 4, 4)).copy()
    M[0, 3, 3] = 1.0000000000000002  # as in exported skeleton bind transforms
    M[1, 0, 3] = -1e-17
    M[2, 3, 3] = 1.001
    np.testing.assert_array_equal(matrix_metrics(M).projective, [False, False, True])
    np.testing.assert_array_equal(matrix_metrics(M, projective_tolerance=0.0).projective, [True, True, True])


def test_singular_is_relative_to_the_largest_scale():
    flat = compose_matrix(scale=[1.0, 1.0, 1e-10], rotate=[10, 20, 30])
    huge_flat = compose_matrix(scale=[1e6, 1e6, 1e-3])
    thin_but_fine = compose_matrix(scale=[1.0, 1.0, 1e-2])
    m = matrix_metrics(np.stack([flat, huge_flat, thin_but_fine]))
    np.testing.assert_array_equal(m.singular, [True, True, False])
    np.testing.assert_array_equal(matrix_metrics(flat, singular_tolerance=1e-12).singular, False)


def test_determinant_and_shear_match_gf():
    rng = np.random.default_rng(41)
    M = np.zeros((50, 4, 4))
    M[:, :3, :3] = rng.normal(size=(50, 3, 3))
    M[:, 3, 3] = 1.0
    m = matrix_metrics(M)
    for n in range(50):
        gm = Gf.Matrix4d(M[n].tolist())
        assert abs(m.determinant[n] - gm.GetDeterminant3()) <= 1e-13 * abs(gm.GetDeterminant3()) + 1e-15
        rows = [Gf.Vec3d(*M[n, i, :3]) for i in range(3)]
        deviation = max(
            abs(90.0 - Gf.RadiansToDegrees(np.arccos(Gf.Dot(a, b) / (a.GetLength() * b.GetLength()))))
            for a, b in ((rows[0], rows[1]), (rows[0], rows[2]), (rows[1], rows[2]))
        )
        assert abs(m.shear_angle[n] - deviation) < 1e-9
        assert m.handedness[n] == (1 if gm.IsRightHanded() else -1)


def test_batch_shape_and_speed():
    rng = np.random.default_rng(42)
    M = np.zeros((100_000, 4, 4))
    M[:, :3, :3] = rng.normal(size=(100_000, 3, 3))
    M[:, 3, 3] = 1.0
    assert matrix_metrics(M.reshape(100, 1000, 4, 4)).shear_angle.shape == (100, 1000)
    # ~0.3 us per matrix on an idle core; the bound only catches a per-matrix loop.
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        matrix_metrics(M)
        best = min(best, time.perf_counter() - start)
    assert best / len(M) < 5e-6, f"{best / len(M) * 1e6:.2f} us per matrix"
