"""read_op_stack: the raw xformOpOrder, malformed entries reported, usd-core's ops kept."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from tests.conftest import CORPUS
from usd_xform.read import OP_TYPES, evaluate_stack, open_stage, read_op_stack, read_stage

from .stages import OP_KINDS, assert_close, gf_local

TINYUSDZ = CORPUS / "tinyusdz" / "tests"


def usd_core_ops(prim: Usd.Prim) -> list[tuple[str, bool]]:
    """(attribute name, inverse) of the ops usd-core evaluates."""
    return [(op.GetName(), op.IsInverseOp()) for op in UsdGeom.Xformable(prim).GetOrderedXformOps()]


def write_stage(tmp_path, body: str) -> Usd.Stage:
    path = tmp_path / "stack.usda"
    path.write_text("#usda 1.0\n" + body)
    return open_stage(path)


def test_op_types_are_usd_cores():
    assert OP_TYPES == set(OP_KINDS)
    assert {"translate", "scale", "rotateX", "rotateZYX", "orient", "transform", "translateX"} <= OP_TYPES


@pytest.mark.corpus
def test_misplaced_reset_in_corpus(corpus):
    stage = open_stage(TINYUSDZ / "usda" / "fail-case" / "resetxformstack-invalid-order.usda")
    prim = next(iter(stage.Traverse()))
    stack = read_op_stack(prim)
    assert stack.order == ["xformOp:transform", "!resetXformStack!"]
    assert [(i.kind, i.token) for i in stack.issues] == [("misplaced-reset", "!resetXformStack!")]
    assert "xformOp:transform" in stack.issues[0].message and stack.issues[0].prim == prim.GetPath().pathString
    assert stack.reset and stack.ops == []  # as usd-core: the op before the reset is dropped
    assert UsdGeom.Xformable(prim).GetResetXformStack() and usd_core_ops(prim) == []
    assert stack.unused == []


@pytest.mark.corpus
def test_reset_prefixed_token_in_corpus(corpus):
    stage = open_stage(TINYUSDZ / "usda" / "need-investigation" / "xform-resetxformstack-000.usda")
    prim = next(iter(stage.Traverse()))
    stack = read_op_stack(prim)
    assert [(i.kind, i.token) for i in stack.issues] == [("unknown-op-token", "!resetXformStack!xformOp:transform")]
    assert not stack.reset and stack.ops == []
    assert stack.unused == ["xformOp:transform"]  # the attribute exists but the order never names it
    xforms = read_stage(stage)
    assert_close(xforms.local()[0], gf_local(prim, None))


@pytest.mark.corpus
@pytest.mark.parametrize("name", ["usda/xform-resetxformstack-001.usda", "usdc/xform-resetxformstack-001.usdc"])
def test_wellformed_reset_in_corpus(corpus, name):
    stage = open_stage(TINYUSDZ / name)
    prim = next(iter(stage.Traverse()))
    stack = read_op_stack(prim)
    assert stack.reset and stack.issues == [] and [op.token for op in stack.ops] == ["xformOp:transform"]


def test_every_issue_kind(tmp_path):
    stage = write_stage(tmp_path, """
def Xform "A" {
    double3 xformOp:translate = (1, 2, 3)
    double3 xformOp:scale = (2, 2, 2)
    float3 xformOp:rotateXYZ:spare = (0, 0, 0)
    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateX", "xformOp:foo",
        "!invert!xformOp:rotateY", "!resetXformStack!xformOp:scale", "xformOp:scale", "notAnOp"]
}
def Xform "B" {
    double3 xformOp:translate = (1, 2, 3)
    double3 xformOp:scale = (2, 2, 2)
    uniform token[] xformOpOrder = ["xformOp:scale", "!resetXformStack!", "xformOp:translate"]
}
""")
    a = read_op_stack(stage.GetPrimAtPath("/A"))
    assert [(i.kind, i.token) for i in a.issues] == [
        ("missing-op", "xformOp:rotateX"),
        ("unknown-op-token", "xformOp:foo"),
        ("invert-missing-op", "!invert!xformOp:rotateY"),
        ("unknown-op-token", "!resetXformStack!xformOp:scale"),
        ("unknown-op-token", "notAnOp"),
    ]
    for issue in a.issues:
        assert issue.prim == "/A" and issue.token in issue.message and "\n" not in issue.message
    assert [(op.attr_name, op.inverse) for op in a.ops] == usd_core_ops(stage.GetPrimAtPath("/A"))
    assert a.unused == ["xformOp:rotateXYZ:spare"]
    assert not a.reset

    b = read_op_stack(stage.GetPrimAtPath("/B"))
    assert [(i.kind, i.token) for i in b.issues] == [("misplaced-reset", "!resetXformStack!")]
    assert "xformOp:scale" in b.issues[0].message
    assert b.reset and [op.attr_name for op in b.ops] == ["xformOp:translate"]
    assert [(op.attr_name, op.inverse) for op in b.ops] == usd_core_ops(stage.GetPrimAtPath("/B"))

    xforms = read_stage(stage)
    assert [i.kind for i in xforms.stack_issues] == [i.kind for i in a.issues + b.issues]
    for i, prim in enumerate(xforms.prims):
        assert_close(xforms.local()[i], gf_local(prim, None))
        assert_close(evaluate_stack(xforms.stacks[i]), gf_local(prim, None))


def test_reading_a_bad_stack_prints_nothing(tmp_path, capfd):
    stage = write_stage(tmp_path, """
def Xform "A" {
    uniform token[] xformOpOrder = ["xformOp:rotateX", "!invert!xformOp:translate"]
}
""")
    xforms = read_stage(stage)
    xforms.local(3.0)
    assert len(xforms.stack_issues) == 2
    assert capfd.readouterr().err == ""


def test_op_info_fields(tmp_path):
    stage = write_stage(tmp_path, """
def Xform "A" {
    double3 xformOp:translate = (1, 2, 3)
    float3 xformOp:translate:pivot = (0, 1, 0)
    half3 xformOp:rotateZXY:rotateAxis = (10, 20, 30)
    quath xformOp:orient = (1, 0, 0, 0)
    quatf xformOp:orient:second = (0.5, 0.5, 0.5, 0.5)
    double xformOp:rotateX:a:b = 5
    half xformOp:scaleY = 2
    matrix4d xformOp:transform = ((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,0,0,1))
    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:translate:pivot",
        "xformOp:rotateZXY:rotateAxis", "xformOp:orient", "xformOp:orient:second", "xformOp:rotateX:a:b",
        "xformOp:scaleY", "xformOp:transform", "!invert!xformOp:translate:pivot"]
}
""")
    stack = read_op_stack(stage.GetPrimAtPath("/A"))
    got = [(op.op_type, op.suffix, op.inverse, op.precision) for op in stack.ops]
    assert got == [
        ("translate", "", False, "double"),
        ("translate", "pivot", False, "float"),
        ("rotateZXY", "rotateAxis", False, "half"),
        ("orient", "", False, "half"),
        ("orient", "second", False, "float"),
        ("rotateX", "a:b", False, "double"),
        ("scaleY", "", False, "half"),
        ("transform", "", False, "double"),
        ("translate", "pivot", True, "float"),
    ]
    assert stack.ops[-1].token == "!invert!xformOp:translate:pivot"
    assert stack.ops[-1].attribute.GetName() == "xformOp:translate:pivot"
    assert stack.issues == [] and stack.unused == []
    assert stack.ops[4].value().tolist() == [0.5, 0.5, 0.5, 0.5]  # (w, x, y, z)
    assert stack.ops[5].value().shape == () and stack.ops[7].value().shape == (4, 4)
    assert_close(evaluate_stack(stack), gf_local(stage.GetPrimAtPath("/A"), None))
    assert stack.has_default() and stack.sample_times().size == 0
    np.testing.assert_array_equal(stack.ops[2].value(), [10.0, 20.0, 30.0])


def test_wrong_value_types(tmp_path):
    stage = write_stage(tmp_path, """
def Xform "A" {
    double3 xformOp:translate = (1, 2, 3)
    float xformOp:scale = 3
    token xformOp:rotateX = "hello"
    double3 xformOp:orient = (1, 2, 3)
    vector3d xformOp:translate:role = (0, 1, 0)
    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:scale", "xformOp:rotateX", "xformOp:orient",
        "xformOp:translate:role"]
}
def Xform "Expected" {
    double3 xformOp:translate = (1, 2, 3)
    vector3d xformOp:translate:role = (0, 1, 0)
    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:translate:role"]
}
""")
    stack = read_op_stack(stage.GetPrimAtPath("/A"))
    assert [(i.kind, i.token) for i in stack.issues] == [
        ("wrong-value-type", "xformOp:scale"),
        ("wrong-value-type", "xformOp:rotateX"),
        ("wrong-value-type", "xformOp:orient"),
    ]
    assert "float" in stack.issues[0].message and "'scale'" in stack.issues[0].message
    assert [op.attr_name for op in stack.ops] == ["xformOp:translate", "xformOp:translate:role"]  # a role is fine
    with pytest.raises(Exception):  # usd-core gives up on the whole stack from Python
        UsdGeom.Xformable(stage.GetPrimAtPath("/A")).GetLocalTransformation()
    xforms = read_stage(stage)  # ... while its C++ evaluates the bad ops as identity
    assert_close(xforms.local()[0], gf_local(stage.GetPrimAtPath("/Expected"), None))
