"""usd-core as the oracle for the math tests: in-memory stages, op stacks, Gf <-> numpy."""

from __future__ import annotations

import numpy as np
from pxr import Gf, Usd, UsdGeom, Vt

OpType = UsdGeom.XformOp
PRECISIONS = {
    "double": OpType.PrecisionDouble,
    "float": OpType.PrecisionFloat,
    "half": OpType.PrecisionHalf,
}
OP_TYPES = {OpType.GetOpTypeToken(t): t for t in OpType.Type.allValues if t != OpType.TypeInvalid}


def to_numpy(value) -> np.ndarray:
    """An attribute value (scalar, vector, quaternion, matrix; any precision) as float64."""
    if isinstance(value, (Gf.Matrix4d, Gf.Matrix4f)):
        return np.array(value, dtype=np.float64)
    if isinstance(value, (Gf.Quatd, Gf.Quatf, Gf.Quath)):
        return np.array([float(value.GetReal())] + [float(c) for c in value.GetImaginary()])
    if isinstance(value, (int, float)):
        return np.float64(value)
    return np.array([float(c) for c in value])


def gf_value(op_type: str, value: np.ndarray, precision: str):
    """A numpy op value as the Gf type an op of that precision holds."""
    suffix = {"double": "d", "float": "f", "half": "h"}[precision]
    if op_type == "transform":
        return Gf.Matrix4d(value.tolist())
    if op_type == "orient":
        return getattr(Gf, "Quat" + suffix)(float(value[0]), *[float(c) for c in value[1:]])
    if np.ndim(value) == 0:
        return float(value)
    return getattr(Gf, "Vec3" + suffix)(*[float(c) for c in value])


def author_stack(stage: Usd.Stage, path: str, ops, reset: bool = False) -> UsdGeom.Xformable:
    """Define an Xform at ``path`` with ops ``[(op_type, value, precision, suffix, inverse)]``,
    outermost first; an inverse op refers to an op authored earlier under the same suffix."""
    xform = UsdGeom.Xform.Define(stage, path)
    order = ["!resetXformStack!"] if reset else []
    made = {}
    for op_type, value, precision, suffix, inverse in ops:
        key = (op_type, suffix)
        if key not in made:
            op = xform.AddXformOp(OP_TYPES[op_type], PRECISIONS[precision], suffix)
            op.Set(gf_value(op_type, value, precision))
            made[key] = op
        name = made[key].GetOpName()
        order.append("!invert!" + name if inverse else name)
    xform.GetXformOpOrderAttr().Set(Vt.TokenArray(order))
    return xform


def stored_values(xform: UsdGeom.Xformable) -> list[tuple[str, np.ndarray, bool, str]]:
    """``(op_type, value as float64, inverse, token)`` of each op in xformOpOrder,
    outermost first."""
    return [
        (OpType.GetOpTypeToken(op.GetOpType()), to_numpy(op.Get()), op.IsInverseOp(), op.GetOpName())
        for op in xform.GetOrderedXformOps()
    ]


def local(xform: UsdGeom.Xformable) -> np.ndarray:
    return np.array(xform.GetLocalTransformation(Usd.TimeCode.Default()))
