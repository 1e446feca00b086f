"""mirror_matrix and reflection_matrix: definitions, involution, determinants, hand cases."""

from __future__ import annotations

import numpy as np
import pytest

from usd_xform.conventions import MirrorMode, Plane
from usd_xform.xmath import compose_matrix, mirror_matrix, reflection_matrix

PLANES = [p.value for p in Plane]
MODES = [m.value for m in MirrorMode]


def worlds(n=50, seed=61):
    rng = np.random.default_rng(seed)
    return compose_matrix(
        rng.normal(scale=5, size=(n, 3)), rng.uniform(-180, 180, (n, 3)), scale=rng.uniform(0.5, 2, (n, 3))
    )


def P(plane):
    p = np.eye(4)
    axis = Plane(plane).normal_axis
    p[axis, axis] = -1.0
    return p


@pytest.mark.parametrize("plane", PLANES)
def test_definitions(plane):
    M = worlds()
    p = P(plane)
    F = np.diag(np.append(-np.diag(p)[:3], 1.0))
    np.testing.assert_allclose(mirror_matrix(M, plane, "behavior"), F @ p @ M @ p, atol=1e-15)
    np.testing.assert_allclose(mirror_matrix(M, plane, "symmetric"), p @ M @ p, atol=1e-15)
    np.testing.assert_allclose(mirror_matrix(M, plane, "reflection"), M @ p, atol=1e-15)
    orientation = mirror_matrix(M, plane, "orientation")
    np.testing.assert_array_equal(orientation[:, :3], M[:, :3])
    np.testing.assert_allclose(orientation[:, 3], (M @ p)[:, 3])


@pytest.mark.parametrize("plane", PLANES)
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("offset", [0.0, 2.5])
def test_involution_determinant_and_position(plane, mode, offset):
    M = worlds()
    once = mirror_matrix(M, plane, mode, offset)
    np.testing.assert_allclose(mirror_matrix(once, plane, mode, offset), M, atol=1e-12)
    det, det0 = np.linalg.det(once[:, :3, :3]), np.linalg.det(M[:, :3, :3])
    np.testing.assert_allclose(det, -det0 if mode == "reflection" else det0, rtol=1e-12)
    # The position is the reflection of the original across the (offset) plane.
    np.testing.assert_allclose(once[:, 3], M[:, 3] @ reflection_matrix(plane, offset), atol=1e-12)


def test_hand_cases_yz():
    # A joint at x = 3 whose X row points along +X and Y row along +Y, rotated 30 deg about Z.
    M = compose_matrix([3.0, 1.0, 0.0], [0.0, 0.0, 30.0])
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    np.testing.assert_allclose(M[0, :3], [c, s, 0.0])
    behavior = mirror_matrix(M, "yz", "behavior")
    np.testing.assert_allclose(behavior[0, :3], [c, -s, 0.0], atol=1e-15)  # x kept, y and z negated
    np.testing.assert_allclose(behavior[1, :3], [-s, -c, 0.0], atol=1e-15)
    np.testing.assert_allclose(behavior[3, :3], [-3.0, 1.0, 0.0])
    symmetric = mirror_matrix(M, "yz", "symmetric")
    np.testing.assert_allclose(symmetric[0, :3], [c, -s, 0.0], atol=1e-15)  # rotation -30 about Z
    np.testing.assert_allclose(symmetric[1, :3], [s, c, 0.0], atol=1e-15)
    reflection = mirror_matrix(M, "yz", "reflection")
    np.testing.assert_allclose(reflection[0, :3], [-c, s, 0.0], atol=1e-15)
    offset = mirror_matrix(M, "yz", "orientation", offset=1.0)
    np.testing.assert_allclose(offset[3, :3], [-1.0, 1.0, 0.0])  # 3 mirrored across x = 1
    np.testing.assert_allclose(
        reflection_matrix("xy", 2.0), np.diag([1.0, 1.0, -1.0, 1.0]) + np.pad([[4.0]], ((3, 0), (2, 1)))
    )
    assert not np.any(
        np.signbit(mirror_matrix(np.eye(4), "yz", "behavior"))
        & (mirror_matrix(np.eye(4), "yz", "behavior") == 0)
    )


def test_arguments():
    M = worlds(3)
    np.testing.assert_array_equal(
        mirror_matrix(M, Plane.XZ, MirrorMode.SYMMETRIC), mirror_matrix(M, "XZ", "symmetric")
    )
    assert mirror_matrix(M, "yz", "behavior", offset=np.array([0.0, 1.0, 2.0])).shape == (3, 4, 4)
    assert reflection_matrix("yz", np.zeros((2, 5))).shape == (2, 5, 4, 4)
    with pytest.raises(ValueError, match="unknown mirror plane 'xx'"):
        mirror_matrix(M, "xx")
    with pytest.raises(ValueError, match="unknown mirror mode 'flip'"):
        mirror_matrix(M, "yz", "flip")
