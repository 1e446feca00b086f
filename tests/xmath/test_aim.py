"""aim_matrix: frames, world-up modes, fallbacks."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from usd_xform.xmath import aim_matrix, compose_matrix

AXES = ["+X", "-X", "+Y", "-Y", "+Z", "-Z"]
PAIRS = [(a, u) for a, u in itertools.product(AXES, AXES) if a[1] != u[1]]


def row(M, axis):
    return (-1.0 if axis[0] == "-" else 1.0) * M[..., "XYZ".index(axis[1]), :3]


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def test_hand_case():
    M = compose_matrix([1.0, 2.0, 3.0])
    out, fallback = aim_matrix(M, [1.0, 2.0, 10.0], "+X", "+Y", "scene")
    np.testing.assert_allclose(out[:3, :3], [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-15)
    np.testing.assert_array_equal(out[3], M[3])
    assert not fallback


@pytest.mark.parametrize(("aim_axis", "up_axis"), PAIRS)
def test_every_axis_pair_gives_a_proper_aimed_frame(aim_axis, up_axis):
    rng = np.random.default_rng(71)
    M = compose_matrix(
        rng.normal(size=(40, 3)), rng.uniform(-180, 180, (40, 3)), scale=rng.uniform(0.5, 2, (40, 3))
    )
    target = rng.normal(scale=10, size=(40, 3))
    up = rng.normal(size=(40, 3))
    out, fallback = aim_matrix(M, target, aim_axis, up_axis, "vector", up_vector=up)
    assert not fallback.any()
    R = unit(out[:, :3, :3])
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), (40, 3, 3)), atol=1e-13)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-13)
    np.testing.assert_allclose(unit(row(out, aim_axis)), unit(target - M[:, 3, :3]), atol=1e-13)
    # The up row lies in the plane of aim and world up, on the world-up side.
    a, u = unit(row(out, aim_axis)), unit(row(out, up_axis))
    normal = np.cross(a, up)
    np.testing.assert_allclose(np.einsum("ij,ij->i", u, normal), 0.0, atol=1e-12)
    assert np.all(np.einsum("ij,ij->i", u, up) > 0.0)
    np.testing.assert_allclose(
        np.linalg.norm(out[:, :3, :3], axis=-1), np.linalg.norm(M[:, :3, :3], axis=-1), rtol=1e-13
    )
    np.testing.assert_array_equal(out[:, 3], M[:, 3])


def test_world_up_modes():
    rng = np.random.default_rng(72)
    M = compose_matrix(rng.normal(size=(10, 3)))
    target = rng.normal(scale=10, size=(10, 3))
    obj = compose_matrix(rng.normal(scale=10, size=(10, 3)), rng.uniform(-180, 180, (10, 3)))
    base, _ = aim_matrix(M, target, "+Z", "+Y", "vector", up_vector=[0.0, 0.0, 1.0])
    scene_z, _ = aim_matrix(M, target, "+Z", "+Y", "scene", scene_up="Z")
    np.testing.assert_allclose(scene_z, base)
    towards, _ = aim_matrix(M, target, "+Z", "+Y", "object", up_object=obj)
    as_point, _ = aim_matrix(M, target, "+Z", "+Y", "object", up_object=obj[:, 3, :3])
    expected, _ = aim_matrix(M, target, "+Z", "+Y", "vector", up_vector=obj[:, 3, :3] - M[:, 3, :3])
    np.testing.assert_allclose(towards, expected)
    np.testing.assert_allclose(as_point, expected)
    rotation, _ = aim_matrix(M, target, "+Z", "+Y", "object-rotation", up_object=obj)
    expected, _ = aim_matrix(M, target, "+Z", "+Y", "vector", up_vector=obj[:, 1, :3])
    np.testing.assert_allclose(rotation, expected)
    x_axis, _ = aim_matrix(M, target, "+Z", "+Y", "object-rotation", up_object=obj, up_vector=[1.0, 0.0, 0.0])
    expected, _ = aim_matrix(M, target, "+Z", "+Y", "vector", up_vector=obj[:, 0, :3])
    np.testing.assert_allclose(x_axis, expected)


def test_none_mode_turns_the_current_frame_minimally():
    rng = np.random.default_rng(73)
    M = compose_matrix(rng.normal(size=(30, 3)), rng.uniform(-180, 180, (30, 3)))
    target = rng.normal(scale=10, size=(30, 3))
    out, fallback = aim_matrix(M, target, "+X", "+Z", "none")
    assert not fallback.any()
    c, a = M[:, 0, :3], unit(target - M[:, 3, :3])
    turn = np.swapaxes(M[:, :3, :3], -1, -2) @ out[:, :3, :3]  # old -> new in world (row vectors)
    angle = np.degrees(np.arccos(np.clip((np.trace(turn, axis1=1, axis2=2) - 1) / 2, -1, 1)))
    np.testing.assert_allclose(angle, np.degrees(np.arccos(np.einsum("ij,ij->i", c, a))), atol=1e-9)
    np.testing.assert_allclose(unit(out[:, 0, :3]), a, atol=1e-13)
    # Already aimed: unchanged.
    same, _ = aim_matrix(M, M[:, 3, :3] + 5.0 * M[:, 0, :3], "+X", "+Z", "none")
    np.testing.assert_allclose(same, M, atol=1e-13)
    # Exactly opposite: the half turn about the current up row (reported).
    flipped, fallback = aim_matrix(M, M[:, 3, :3] - M[:, 0, :3], "+X", "+Z", "none")
    assert fallback.all()
    np.testing.assert_allclose(flipped[:, 2, :3], M[:, 2, :3], atol=1e-13)
    np.testing.assert_allclose(flipped[:, 0, :3], -M[:, 0, :3], atol=1e-13)


def test_fallbacks_are_deterministic_and_reported():
    M = np.eye(4)
    out, fallback = aim_matrix(M, [0.0, 5.0, 0.0], "+X", "+Y", "scene")  # up parallel to aim
    assert fallback
    np.testing.assert_allclose(
        out[:3, :3], [[0, 1, 0], [1, 0, 0], [0, 0, -1]], atol=1e-15
    )  # fallback up: world X
    out, fallback = aim_matrix(M, [0.0, 0.0, 5.0], "+X", "+Y", "vector", up_vector=[0.0, 0.0, 0.0])
    assert fallback
    M2 = compose_matrix([1.0, 1.0, 1.0], [0, 0, 45])
    out, fallback = aim_matrix(M2, [1.0, 1.0, 1.0], "+X", "+Y", "scene")  # target at the position
    assert fallback
    np.testing.assert_allclose(out, M2, atol=1e-15)
    batch, fallback = aim_matrix(
        np.broadcast_to(np.eye(4), (2, 3, 4, 4)),
        np.array([0.0, 1.0, 0.0]) * np.arange(1, 4)[:, None],
        "+Y",
        "+Z",
        scene_up="Z",
    )
    assert batch.shape == (2, 3, 4, 4) and fallback.shape == (2, 3) and not fallback.any()


def test_keep_scale_false_and_errors():
    M = compose_matrix(scale=[2.0, 3.0, 4.0])
    out, _ = aim_matrix(M, [1.0, 1.0, 0.0], keep_scale=False)
    np.testing.assert_allclose(np.linalg.norm(out[:3, :3], axis=-1), 1.0)
    with pytest.raises(ValueError, match="must be different axes"):
        aim_matrix(M, [1, 0, 0], "+X", "-X")
    with pytest.raises(ValueError, match="aim_axis must be one of"):
        aim_matrix(M, [1, 0, 0], "W")
    with pytest.raises(ValueError, match="unknown world_up mode 'sky'"):
        aim_matrix(M, [1, 0, 0], world_up="sky")
    with pytest.raises(ValueError, match="needs up_vector"):
        aim_matrix(M, [1, 0, 0], world_up="vector")
    with pytest.raises(ValueError, match="scene_up must be 'Y' or 'Z'"):
        aim_matrix(M, [1, 0, 0], scene_up="X")
