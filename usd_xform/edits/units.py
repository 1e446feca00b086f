"""Units and up-axis correctives as xformOps (numpy -> pxr).

A corrective is a 3x3 ``C`` (row vectors: ``p' = p @ C``) written as the ops Omniverse's
Metrics Assembler writes: ``xformOp:scale:unitsResolve`` (uniform) and
``xformOp:rotateX:unitsResolve`` (degrees), a rotation about another axis as
``xformOp:rotateXYZ:unitsResolve``, a ``C`` that is no scaled rotation as one
``xformOp:transform:unitsResolve``.  :func:`convert_metrics` (``usd-xform units``) sets a
layer's metrics and puts one corrective on each root prim, outermost, so that every
point keeps its place in metres.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

from usd_xform.edits.session import EditSession
from usd_xform.edits.values import set_value
from usd_xform.errors import InputError, UsageError
from usd_xform.xmath import euler_from_matrix, up_axis_rotation

#: Op suffixes that name a units or up-axis corrective: Omniverse's Metrics Assembler
#: (``unitsResolve``, the ones authored here) and Scene Optimizer (``upAxisCorrection``).
CORRECTIVE_SUFFIXES = ("unitsResolve", "upAxisCorrection")
#: The suffix of the ops the fix authors.
CORRECTIVE_SUFFIX = "unitsResolve"


def corrective_op_values(C: np.ndarray) -> list[tuple[str, object]]:
    """``[(op name, value)]`` of the corrective ``C`` (3, 3), innermost last: a uniform
    scale (left out when 1), then a rotation about X (or a ``rotateXYZ``); a ``C`` that is
    no scaled rotation becomes one ``transform`` op."""
    det = float(np.linalg.det(C))
    s = float(np.linalg.norm(C, axis=1).mean()) if det > 0 else 0.0  # exact for a scaled identity
    R = C / s if s else C
    if not s or np.abs(R @ R.T - np.eye(3)).max() > 1e-9:
        M = np.eye(4)
        M[:3, :3] = C
        return [(f"xformOp:transform:{CORRECTIVE_SUFFIX}", Gf.Matrix4d(M.tolist()))]
    ops: list[tuple[str, object]] = []
    if abs(s - 1.0) > 1e-12:
        ops.append((f"xformOp:scale:{CORRECTIVE_SUFFIX}", Gf.Vec3d(s, s, s)))
    if np.abs(R - np.eye(3)).max() > 1e-12:
        if abs(R[0, 0] - 1.0) <= 1e-12:  # about X: the Metrics Assembler's op
            ops.append((f"xformOp:rotateX:{CORRECTIVE_SUFFIX}", float(np.degrees(np.arctan2(R[1, 2], R[1, 1])))))
        else:
            ops.append((f"xformOp:rotateXYZ:{CORRECTIVE_SUFFIX}", Gf.Vec3d(*euler_from_matrix(R, "XYZ").tolist())))
    return ops


def is_corrective(op_name: str) -> bool:
    """Whether an xformOp name (``xformOp:scale:unitsResolve``, ``...:unitsResolve2``,
    ``!invert!...``) is a corrective's."""
    return op_name.count(":") >= 2 and op_name.rsplit(":", 1)[-1].rstrip("0123456789") in CORRECTIVE_SUFFIXES


def trailing_correctives(ops: list) -> int:
    """Where the innermost run of corrective ops of ``ops`` (outermost first) starts."""
    start = len(ops)
    while start and is_corrective(ops[start - 1].GetOpName()):
        start -= 1
    return start


def unique_names(ops: list, taken: set[str]) -> list:
    """``ops`` (``[(name, value)]``) renamed ``...unitsResolve2``, ``3``... where a kept op has the name."""
    renamed = []
    for name, value in ops:
        base, k = name, 2
        while name in taken:
            name, k = f"{base}{k}", k + 1
        renamed.append((name, value))
    return renamed


def stack_local(ops: list[UsdGeom.XformOp], time: Usd.TimeCode) -> np.ndarray:
    """The product of ``ops`` (outermost first) at ``time``, as usd-core evaluates them."""
    M = np.eye(4)
    for op in ops:
        M = np.array(op.GetOpTransform(time)) @ M
    return M


_VALUE_TYPES = {"scale": Sdf.ValueTypeNames.Double3, "rotateX": Sdf.ValueTypeNames.Double,
                "rotateXYZ": Sdf.ValueTypeNames.Double3, "transform": Sdf.ValueTypeNames.Matrix4d}


def author_corrective(prim: Usd.Prim, kept: list[UsdGeom.XformOp], reset: bool, ops: list, outermost: bool = False) -> None:
    """Author ``ops`` (``[(name, value)]``, :func:`corrective_op_values`) on ``prim`` (the
    stage's edit target) and its xformOpOrder: ``kept`` (the ops it keeps) then the
    corrective, innermost, or with ``outermost`` the corrective first."""

    for name, value in ops:
        attr = prim.GetAttribute(name)
        if not attr:
            attr = prim.CreateAttribute(name, _VALUE_TYPES[name.split(":")[1]], custom=False)
        set_value(attr, value)
    names = [op.GetOpName() for op in kept]
    ops = unique_names(ops, set(names))
    new = [name for name, _ in ops]
    order = (["!resetXformStack!"] if reset else []) + (new + names if outermost else names + new)
    set_value(UsdGeom.Xformable(prim).GetXformOpOrderAttr(), Vt.TokenArray(order))


@dataclass
class MetricsReport:
    """What :func:`convert_metrics` did: the layer's metrics before and after, the root
    prims corrected (with their corrective ops), and the file written."""

    file: str
    before: dict
    after: dict
    corrected: list[dict] = field(default_factory=list)
    output: str = ""


def root_xformables(stage: Usd.Stage) -> list[Usd.Prim]:
    """The topmost Xformable prims (below non-Xformable ones such as Scopes), in stage order."""
    found, pending = [], list(reversed(stage.GetPseudoRoot().GetChildren()))
    while pending:
        prim = pending.pop()
        if prim.IsA(UsdGeom.Xformable):
            found.append(prim)
        else:
            pending += reversed(prim.GetChildren())
    return found


def _current(stage: Usd.Stage, file: str) -> tuple[float, str]:
    layer = stage.GetRootLayer().pseudoRoot
    mpu = layer.GetInfo("metersPerUnit") if layer.HasInfo("metersPerUnit") else 0.01
    up = str(layer.GetInfo("upAxis")) if layer.HasInfo("upAxis") else "Y"
    try:
        mpu = float(mpu)
    except (TypeError, ValueError):
        mpu = math.nan
    if not (math.isfinite(mpu) and mpu > 0) or up not in ("Y", "Z"):
        raise InputError(f"{file}: its metrics (metersPerUnit {mpu!r}, upAxis {up!r}) are invalid: there is nothing "
                         "to convert from (author valid ones first)")
    return mpu, up


def convert_metrics(input_path: str | os.PathLike, meters_per_unit: float, up_axis: str, mode: str,
                    output: str | os.PathLike | None = None) -> MetricsReport:
    """Set the stage metrics of ``input_path`` to ``meters_per_unit`` / ``up_axis`` and
    author on each root Xformable (:func:`root_xformables`) the corrective
    ``(old_mpu / new_mpu) U``, ``U`` taking the old up axis to the new, as its outermost
    ops (after any corrective already outermost there, combined with it), so that
    every world-space point keeps its place in metres.  ``mode`` / ``output`` as
    :class:`EditSession` (``output``, ``overlay``, ``in_place``); written atomically.

    Raises
    ------
    UsageError
        ``meters_per_unit`` not finite and > 0, ``up_axis`` not Y or Z.
    InputError
        The input does not open, or its own metrics are invalid.
    """
    if not (math.isfinite(meters_per_unit) and meters_per_unit > 0):
        raise UsageError(f"--meters-per-unit must be a finite number > 0, got {meters_per_unit:g}")
    if up_axis not in ("Y", "Z"):
        raise UsageError(f"--up-axis must be Y or Z, got {up_axis!r}")
    file = os.fspath(input_path)
    with EditSession.open(file, mode, output) as session:
        stage = session.stage
        mpu, up = _current(stage, file)
        C = (mpu / meters_per_unit) * up_axis_rotation(up, up_axis)
        corrected = []
        for prim in root_xformables(stage):
            xformable = UsdGeom.Xformable(prim)
            ops = xformable.GetOrderedXformOps()
            leading = next((k for k, op in enumerate(ops) if not is_corrective(op.GetOpName())), len(ops))
            combined = stack_local(ops[:leading], Usd.TimeCode.EarliestTime())[:3, :3] @ C
            new_ops = corrective_op_values(combined) if np.abs(combined - np.eye(3)).max() > 1e-12 else []
            author_corrective(prim, ops[leading:], xformable.GetResetXformStack(), new_ops, outermost=True)
            corrected.append({"prim": str(prim.GetPath()),
                              "ops": {name: plain_value(value) for name, value in new_ops}})
        stage.SetMetadata("metersPerUnit", float(meters_per_unit))
        stage.SetMetadata("upAxis", up_axis)
        written = session.save()
    return MetricsReport(file, {"meters_per_unit": mpu, "up_axis": up},
                         {"meters_per_unit": float(meters_per_unit), "up_axis": up_axis}, corrected, str(written))


def plain_value(value) -> object:
    """An op value as JSON numbers."""
    if isinstance(value, Gf.Matrix4d):
        return np.array(value).tolist()
    if isinstance(value, Gf.Vec3d):
        return list(value)
    return value


__all__ = ["CORRECTIVE_SUFFIXES", "MetricsReport", "author_corrective", "convert_metrics", "corrective_op_values",
           "is_corrective", "plain_value", "root_xformables", "stack_local", "trailing_correctives", "unique_names"]
