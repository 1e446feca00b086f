"""compose_matrix / decompose_matrix: round trips, conventions, pivots against usd-core."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from pxr import Gf, Usd, UsdGeom

from usd_xform.conventions import RotationOrder
from usd_xform.xmath import compose_matrix, decompose_matrix, shear_matrix

from .usd_oracle import author_stack, local

ORDERS = [o.value for o in RotationOrder]


def random_affine(rng, n):
    M = np.zeros((n, 4, 4))
    M[:, :3, :3] = rng.normal(size=(n, 3, 3))
    M[:, 3, :3] = rng.normal(scale=10.0, size=(n, 3))
    M[:, 3, 3] = 1.0
    return M


def relative_error(A, B):
    return np.max(np.abs(A - B), axis=(-2, -1)) / np.max(np.abs(B), axis=(-2, -1))


@pytest.mark.parametrize("order", ORDERS)
def test_round_trip_through_every_rotation_form(order):
    M = random_affine(np.random.default_rng(31), 500)
    d = decompose_matrix(M, order)
    for rotation in (
        {"rotation": d.rotation},
        {"rotate": d.euler, "order": order},
        {"quaternion": d.quaternion},
    ):
        C = compose_matrix(d.translate, scale=d.scale, shear=d.shear, **rotation)
        assert relative_error(C, M).max() < 1e-13
    assert not d.singular.any() and not d.projective.any() and not d.non_finite.any()


def test_documented_conventions():
    M = random_affine(np.random.default_rng(32), 400)
    d = decompose_matrix(M)
    np.testing.assert_allclose(np.linalg.det(d.rotation), 1.0, atol=1e-13)
    np.testing.assert_allclose(
        d.rotation @ np.swapaxes(d.rotation, -1, -2), np.broadcast_to(np.eye(3), (400, 3, 3)), atol=1e-13
    )
    assert np.all(d.scale[:, 1:] >= 0.0)
    np.testing.assert_array_equal(d.scale[:, 0] < 0.0, np.linalg.det(M[:, :3, :3]) < 0.0)
    # Row 0 of the rotation is along basis row 0 (Gram-Schmidt of rows 0, 1, 2).
    np.testing.assert_allclose(d.rotation[:, 0] * d.scale[:, :1], M[:, 0, :3], atol=1e-12)
    # M3 = S @ H @ R with Maya's H = [[1, 0, 0], [xy, 1, 0], [xz, yz, 1]].
    H = shear_matrix(d.shear)
    np.testing.assert_array_equal(H[:, 1, 0], d.shear[:, 0])
    np.testing.assert_array_equal(H[:, 2, 0], d.shear[:, 1])
    np.testing.assert_array_equal(H[:, 2, 1], d.shear[:, 2])
    np.testing.assert_allclose(d.scale[:, :, None] * H @ d.rotation, M[:, :3, :3], atol=1e-12)
    assert np.all(d.quaternion[:, 0] >= 0.0)


def test_hand_case_shear_and_reflection():
    # Row 1 leans towards row 0 by xy = 0.5; x is mirrored.
    M = np.eye(4)
    M[:3, :3] = [[-2.0, 0.0, 0.0], [1.5, 3.0, 0.0], [0.0, 0.0, 4.0]]
    M[3, :3] = [1.0, 2.0, 3.0]
    d = decompose_matrix(M)
    np.testing.assert_allclose(d.scale, [-2.0, 3.0, 4.0], atol=1e-15)
    # The reflection goes to sx, so R0 = +X and row 1 = sy * (xy * R0 + R1) = 3 * (0.5 X + Y).
    np.testing.assert_allclose(d.shear, [0.5, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(d.rotation, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(d.euler, [0.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(d.translate, [1.0, 2.0, 3.0])


def test_pivot_matches_xform_common_api_stack():
    rng = np.random.default_rng(33)
    stage = Usd.Stage.CreateInMemory()
    for n in range(20):
        t, r, s, p = (
            rng.uniform(-5, 5, 3),
            rng.uniform(-180, 180, 3),
            rng.uniform(0.2, 3, 3),
            rng.uniform(-5, 5, 3),
        )
        xform = author_stack(
            stage,
            f"/P{n}",
            [
                ("translate", t, "double", "", False),
                ("translate", p, "double", "pivot", False),
                ("rotateYXZ", r, "double", "", False),
                ("scale", s, "double", "", False),
                ("translate", p, "double", "pivot", True),
            ],
        )
        expected = local(xform)
        api = UsdGeom.XformCommonAPI(xform)
        assert api  # the stack is xformCommonAPI-compatible
        np.testing.assert_allclose(compose_matrix(t, r, "YXZ", scale=s, pivot=p), expected, atol=1e-12)


def test_quaternions_as_usdskel_make_transform_uses_them():
    from pxr import UsdSkel

    rng = np.random.default_rng(35)
    for _ in range(10):
        # Non-unit quaternions, as half/float skel animation data can hold.
        t, s = Gf.Vec3f(*rng.normal(size=3)), Gf.Vec3h(*rng.uniform(0.5, 2, 3))
        q = Gf.Quatf(*(rng.normal(size=4)))
        expected = np.array(UsdSkel.MakeTransform(t, q, s))  # computed in float precision
        stored = {
            "translate": list(t),
            "quaternion": [q.GetReal(), *q.GetImaginary()],
            "scale": [float(c) for c in s],
        }
        raw = compose_matrix(**stored, normalize_quaternion=False)
        np.testing.assert_allclose(raw, expected, rtol=0, atol=1e-6 * np.abs(expected).max())
        normalized = compose_matrix(**stored)
        np.testing.assert_allclose(np.linalg.det(normalized[:3, :3]), np.prod(stored["scale"]), rtol=1e-12)


def test_singular_projective_and_non_finite_are_reported_not_raised():
    M = np.broadcast_to(np.eye(4), (4, 4, 4)).copy()
    M[0, 1, :3] = 0.0  # a zero basis row
    M[1, 1, :3] = 2.0 * M[1, 0, :3]  # row 1 parallel to row 0
    M[2, 0, 3] = 0.5  # projective
    M[3, 2, 2] = np.nan
    d = decompose_matrix(M)
    np.testing.assert_array_equal(d.singular, [True, True, False, False])
    np.testing.assert_array_equal(d.projective, [False, False, True, False])
    np.testing.assert_array_equal(d.non_finite, [False, False, False, True])
    assert d.scale[0, 1] == 0.0 and d.scale[1, 1] == 0.0
    assert np.all(np.isfinite(d.shear[:3])) and np.all(np.isfinite(d.rotation[:3]))
    # A zero scale row recomposes exactly; the projective column is dropped.
    np.testing.assert_allclose(
        compose_matrix(d.translate[0], rotation=d.rotation[0], scale=d.scale[0], shear=d.shear[0]),
        M[0],
        atol=1e-15,
    )
    np.testing.assert_allclose(
        compose_matrix(d.translate[2], rotation=d.rotation[2], scale=d.scale[2], shear=d.shear[2])[:, :3],
        M[2][:, :3],
        atol=1e-15,
    )
    assert np.all(np.isnan(d.rotation[3])) and np.all(np.isnan(d.euler[3]))


def test_shapes_and_errors():
    d = decompose_matrix(np.broadcast_to(np.eye(4), (2, 3, 4, 4)))
    assert d.translate.shape == (2, 3, 3) and d.rotation.shape == (2, 3, 3, 3) and d.singular.shape == (2, 3)
    assert decompose_matrix(np.eye(4)).quaternion.shape == (4,)
    assert compose_matrix().shape == (4, 4)
    assert compose_matrix(translate=np.zeros((5, 3)), rotate=[0, 0, 0]).shape == (5, 4, 4)
    with pytest.raises(ValueError, match="give one rotation, not rotate and quaternion"):
        compose_matrix(rotate=[0, 0, 0], quaternion=[1, 0, 0, 0])


finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@settings(max_examples=150, deadline=None)
@given(hnp.arrays(np.float64, (4, 3), elements=finite), st.sampled_from(ORDERS))
def test_round_trip_property(rows, order):
    M = np.eye(4)
    M[:, :3] = rows
    scale = np.abs(M[:3, :3]).max()
    if scale == 0.0 or abs(np.linalg.det(M[:3, :3])) <= 1e-9 * scale**3:
        return  # singular: covered above
    d = decompose_matrix(M, order)
    C = compose_matrix(d.translate, d.euler, order, scale=d.scale, shear=d.shear)
    assert np.max(np.abs(C - M)) <= 1e-12 * np.abs(M).max()
    C = compose_matrix(d.translate, rotation=d.rotation, scale=d.scale, shear=d.shear)
    assert np.max(np.abs(C - M)) <= 1e-12 * np.abs(M).max()
