"""read_op_stacks (one read per stack shape) gives what read_op_stack gives prim by prim."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Sdf, Usd, UsdGeom

from tests.conftest import corpus_params
from usd_xform.read import open_stage, read_op_stack, read_op_stacks

from .stages import random_hierarchy


def stack_fields(stack) -> tuple:
    """Everything an OpStack holds, its ops' attributes by path."""
    ops = [(op.token, op.attr_name, op.op_type, op.suffix, op.inverse, op.precision,
            op.attribute.GetPath().pathString, str(op.type_name)) for op in stack.ops]
    assert all(op.type_name == op.attribute.GetTypeName() for op in stack.ops)
    return stack.prim, list(stack.order), ops, stack.reset, stack.issues, list(stack.unused)


def assert_same_stacks(prims) -> None:
    batched = read_op_stacks(prims)
    assert len(batched) == len(prims)
    for prim, stack in zip(prims, batched):
        assert stack_fields(stack) == stack_fields(read_op_stack(prim)), prim.GetPath()


@pytest.mark.parametrize("path", corpus_params())
def test_corpus(path):
    stage = open_stage(str(path))
    assert_same_stacks([p for p in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies())])


@pytest.mark.parametrize("seed", range(4))
def test_generated_hierarchies(seed):
    stage = Usd.Stage.CreateInMemory()
    paths = random_hierarchy(stage, np.random.default_rng(seed), 120)
    assert_same_stacks([stage.GetPrimAtPath(p) for p in paths])


def test_same_order_other_types_issues_and_relationships():
    """Prims of one signature whose attributes differ in value type, stacks with
    issues (messages naming each prim), an unused op, an xformOp: relationship."""
    stage = Usd.Stage.CreateInMemory()
    prims = []
    for i, precision in enumerate([UsdGeom.XformOp.PrecisionDouble, UsdGeom.XformOp.PrecisionFloat] * 3):
        xform = UsdGeom.Xform.Define(stage, f"/Same{i}")
        xform.AddTranslateOp(precision).Set((i, 0, 0))
        xform.AddScaleOp().Set((1, 1, 1))
        prims.append(xform.GetPrim())
    for i in range(3):
        prim = UsdGeom.Xform.Define(stage, f"/Missing{i}").GetPrim()
        prim.CreateAttribute("xformOpOrder", Sdf.ValueTypeNames.TokenArray).Set(["xformOp:translate", "xformOp:foo"])
        prim.CreateAttribute("xformOp:translate", Sdf.ValueTypeNames.Double3).Set((1, 2, 3))
        prims.append(prim)
    for i in range(3):
        xform = UsdGeom.Xform.Define(stage, f"/Unused{i}")
        xform.AddTranslateOp().Set((i, 0, 0))
        prim = xform.GetPrim()
        if i == 1:
            prim.CreateRelationship("xformOp:rotateX")
        else:
            prim.CreateAttribute("xformOp:rotateX", Sdf.ValueTypeNames.Double).Set(1.0)
        prims.append(prim)
    assert_same_stacks(prims)
    assert {s.ops[0].precision for s in read_op_stacks(prims[:6])} == {"double", "float"}
    assert [s.prim for s in read_op_stacks(prims[6:9]) for _ in s.issues] == ["/Missing0", "/Missing1", "/Missing2"]
