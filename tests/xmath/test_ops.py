"""op_matrix / compose_ops against usd-core's own op evaluation."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom

from usd_xform.xmath import OP_VALUE_SHAPES, cancelled_inverse_pairs, compose_ops, op_matrix

from .usd_oracle import OpType, author_stack, local, stored_values, to_numpy

ROTATE3 = ["rotateXYZ", "rotateXZY", "rotateYXZ", "rotateYZX", "rotateZXY", "rotateZYX"]
SCALAR = [
    "translateX",
    "translateY",
    "translateZ",
    "scaleX",
    "scaleY",
    "scaleZ",
    "rotateX",
    "rotateY",
    "rotateZ",
]


def random_value(rng, op_type: str) -> np.ndarray:
    if op_type == "transform":
        M = np.eye(4)
        M[:3, :3] = rng.normal(size=(3, 3)) + 2.0 * np.eye(3)
        M[3, :3] = rng.uniform(-10, 10, 3)
        return M
    if op_type == "orient":
        q = rng.normal(size=4)
        return q / np.linalg.norm(q)
    if op_type.startswith("scale"):
        shape = OP_VALUE_SHAPES[op_type]
        return rng.uniform(0.2, 3.0, shape) * rng.choice([-1.0, 1.0], shape)
    if op_type.startswith("rotate"):
        return rng.uniform(-400.0, 400.0, OP_VALUE_SHAPES[op_type])
    return rng.uniform(-50.0, 50.0, OP_VALUE_SHAPES[op_type])


def precisions(op_type: str) -> list[str]:
    return ["double"] if op_type == "transform" else ["double", "float", "half"]


CASES = [(t, p, inv) for t in OP_VALUE_SHAPES for p in precisions(t) for inv in (False, True)]


@pytest.mark.parametrize(
    ("op_type", "precision", "inverse"), CASES, ids=[f"{t}-{p}-{'inv' if i else 'fwd'}" for t, p, i in CASES]
)
def test_op_matrix_agrees_with_get_op_transform(op_type, precision, inverse):
    rng = np.random.default_rng(7)
    stage = Usd.Stage.CreateInMemory()
    for n in range(8):
        value = random_value(rng, op_type)
        xform = author_stack(stage, f"/P{n}", [(op_type, value, precision, "s", inverse)])
        (op,) = xform.GetOrderedXformOps()
        assert op.IsInverseOp() is inverse
        stored = to_numpy(op.Get())
        expected = np.array(op.GetOpTransform(Usd.TimeCode.Default()))
        ours = op_matrix(op_type, stored, inverse=inverse)
        np.testing.assert_allclose(ours, expected, rtol=0, atol=1e-12 * max(1.0, np.abs(expected).max()))
        np.testing.assert_allclose(ours, local(xform), rtol=0, atol=1e-12 * max(1.0, np.abs(expected).max()))


@pytest.mark.parametrize("inverse", [False, True])
@pytest.mark.parametrize(
    "q",
    [
        (0, 0, 0, 0),
        (0.5, 0, 0, 0.5),
        (2, 0, 0, 1),
        (3, 1e-12, 0, 0),
        (0, 0, 0, 2),
        (-0.5, 0.5, 0.5, 0.5),
        (1, 0, 0, 0),
        (-1, 0, 0, 0),
        (0.1, 0.2, -0.3, 0.4),
        (-3, 1, 2, 3),
        (0.7, 1e-9, 0, 0),
    ],
)
def test_orient_non_unit_and_zero_quaternions_match_usd(q, inverse):
    stage = Usd.Stage.CreateInMemory()
    xform = author_stack(stage, "/P", [("orient", np.array(q, float), "double", "", inverse)])
    np.testing.assert_allclose(op_matrix("orient", q, inverse=inverse), local(xform), rtol=0, atol=1e-12)


def test_orient_measured_semantics():
    # usd-core: angle 2*acos(clamp(w)), axis = normalized imaginary part; tiny imaginary -> identity.
    np.testing.assert_array_equal(op_matrix("orient", [0, 0, 0, 0]), np.eye(4))
    half_norm = op_matrix("orient", [0.5, 0, 0, 0.5])
    np.testing.assert_allclose(
        half_norm[0, :2], [np.cos(np.radians(120)), np.sin(np.radians(120))], atol=1e-15
    )


def test_generated_stacks_agree_with_get_local_transformation():
    rng = np.random.default_rng(11)
    stage = Usd.Stage.CreateInMemory()
    types = list(OP_VALUE_SHAPES)
    for n in range(150):
        ops, authored = [], []
        for m in range(rng.integers(1, 7)):
            if authored and rng.random() < 0.25:
                op_type, value, precision, suffix, _ = authored[rng.integers(len(authored))]
                ops.append((op_type, value, precision, suffix, True))
                continue
            op_type = types[rng.integers(len(types))]
            precision = rng.choice(precisions(op_type))
            entry = (op_type, random_value(rng, op_type), str(precision), f"o{m}", bool(rng.random() < 0.2))
            ops.append(entry)
            authored.append(entry)
        xform = author_stack(stage, f"/S{n}", ops)
        values = stored_values(xform)
        matrices = [op_matrix(t, v, inverse=i) for t, v, i, _ in values]
        expected = local(xform)
        scale = max(1.0, np.abs(expected).max())
        np.testing.assert_allclose(
            compose_ops(matrices, [v[3] for v in values]), expected, rtol=0, atol=1e-12 * scale
        )


def test_adjacent_inverse_pairs_are_skipped_as_usd_does():
    tokens = ["xformOp:scaleX:a", "!invert!xformOp:scaleX:a", "xformOp:scaleX:a", "xformOp:translate"]
    np.testing.assert_array_equal(cancelled_inverse_pairs(tokens), [False, True, True, False])
    stage = Usd.Stage.CreateInMemory()
    ops = [("scaleX", np.float64(3.0), "double", "a", inv) for inv in (False, True, False)]
    xform = author_stack(stage, "/P", ops)
    values = stored_values(xform)
    matrices = [op_matrix(t, v, inverse=i) for t, v, i, _ in values]
    np.testing.assert_array_equal(compose_ops(matrices, [v[3] for v in values]), local(xform))
    # Without the tokens the pair is evaluated: usd-core's scaleX inverse negates (3 * -3 * 3).
    assert compose_ops(matrices)[0, 0] == -27.0
    assert local(xform)[0, 0] == 3.0


def test_compose_order_is_last_op_most_local():
    T = op_matrix("translate", [1.0, 2.0, 3.0])
    R = op_matrix("rotateZ", 90.0)
    S = op_matrix("scale", [2.0, 2.0, 2.0])
    np.testing.assert_array_equal(compose_ops([T, R, S]), S @ R @ T)
    stage = Usd.Stage.CreateInMemory()
    xform = author_stack(
        stage,
        "/P",
        [
            ("translate", np.array([1.0, 2, 3]), "double", "", False),
            ("rotateZ", np.float64(90.0), "double", "", False),
            ("scale", np.array([2.0, 2, 2]), "double", "", False),
        ],
    )
    np.testing.assert_allclose(compose_ops([T, R, S]), local(xform), atol=1e-12)
    np.testing.assert_array_equal(compose_ops([]), np.eye(4))


def test_rotate_xyz_equals_stack_z_y_x():
    angles = np.array([10.0, 20.0, 30.0])
    singles = [
        op_matrix("rotateZ", angles[2]),
        op_matrix("rotateY", angles[1]),
        op_matrix("rotateX", angles[0]),
    ]
    np.testing.assert_allclose(op_matrix("rotateXYZ", angles), compose_ops(singles), atol=1e-15)


def test_batched_values_keep_their_shape_and_broadcast_in_compose():
    rng = np.random.default_rng(3)
    for op_type, shape in OP_VALUE_SHAPES.items():
        values = np.stack([random_value(rng, op_type) for _ in range(6)]).reshape((2, 3) + shape)
        batched = op_matrix(op_type, values, inverse=True)
        assert batched.shape == (2, 3, 4, 4)
        np.testing.assert_allclose(batched[1, 2], op_matrix(op_type, values[1, 2], inverse=True), atol=1e-15)
    stack = compose_ops([op_matrix("translate", np.zeros((5, 3))), op_matrix("rotateX", 30.0)])
    assert stack.shape == (5, 4, 4)


def test_singular_inverses_follow_usd():
    # usd-core inverts scale per component (1/0 = inf) and a singular matrix to FLT_MAX scale.
    stage = Usd.Stage.CreateInMemory()
    xform = author_stack(stage, "/P", [("scale", np.array([0.0, 2.0, 4.0]), "double", "", True)])
    op = xform.GetOrderedXformOps()[0]
    np.testing.assert_array_equal(
        op_matrix("scale", [0.0, 2.0, 4.0], inverse=True), np.array(op.GetOpTransform(Usd.TimeCode.Default()))
    )
    np.testing.assert_array_equal(
        op_matrix("transform", np.zeros((4, 4)), inverse=True), np.array(Gf.Matrix4d(0).GetInverse())
    )


def test_bad_input_names_the_problem():
    with pytest.raises(ValueError, match="unknown xformOp type 'rotateXY'"):
        op_matrix("rotateXY", [0, 0, 0])
    with pytest.raises(ValueError, match=r"translate value must have shape \(\.\.\., 3\), got \(2,\)"):
        op_matrix("translate", [1, 2])
    assert set(OP_VALUE_SHAPES) == {
        UsdGeom.XformOp.GetOpTypeToken(t) for t in OpType.Type.allValues if t != OpType.TypeInvalid
    }
