"""The fixes rules offer: each ``(stage, finding) -> bool`` edits ``stage`` (an
:class:`usd_xform.edits.EditSession`'s stage, authoring on its edit target) and
returns True when the finding is fixed afterwards.  They never save.

Safe fixes keep every evaluated transform; unsafe ones change the look and run only
with ``--unsafe-fixes`` (see each rule's doc).
"""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdGeom, Vt

from usd_xform.errors import TargetError
from usd_xform.report.models import Finding
from usd_xform.xmath import unroll_euler


def _time_code(time: float | None) -> Usd.TimeCode:
    return Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)


def _prim_attribute(stage: Usd.Stage, finding: Finding, name: str | None = None) -> Usd.Attribute | None:
    if finding.joint is not None:
        return None  # skeleton findings are reported only
    prim = stage.GetPrimAtPath(finding.prim)
    if not prim or prim.IsInstanceProxy():  # instance proxies cannot be edited
        return None
    attr = prim.GetAttribute(name or finding.attr or "")
    return attr if attr else None


def _rewrite_values(attr: Usd.Attribute, fix) -> None:
    """Replace the attribute's values by ``fix(value)`` (None: keep it).

    The default value is written only if it changes.  Time samples are written all
    together once any changes: in an overlay, a layer's samples replace every sample
    of the weaker layers, so writing only the changed ones would lose the others."""
    default = attr.Get(Usd.TimeCode.Default())
    if default is not None:
        fixed = fix(default)
        if fixed is not None:
            attr.Set(fixed, Usd.TimeCode.Default())
    times = attr.GetTimeSamples()
    values = [attr.Get(t) for t in times]
    fixed = [fix(v) for v in values]
    if any(f is not None for f in fixed):
        for t, value, new in zip(times, values, fixed):
            attr.Set(value if new is None else new, Usd.TimeCode(t))


def _unit_quaternion(q):
    """The normalized quaternion (zero -> identity), None if it is already unit."""
    length = q.GetLength()
    if not np.isfinite(length) or length == 1.0:
        return None
    return q.GetNormalized() if length > 0 else type(q)(1.0, 0.0, 0.0, 0.0)


def normalize_orient(stage: Usd.Stage, finding: Finding) -> bool:
    """Normalize the orient op ``finding.attr`` at every sample; zero becomes identity
    (what usd-core evaluates it to)."""
    attr = _prim_attribute(stage, finding)
    if attr is None:
        return False
    _rewrite_values(attr, _unit_quaternion)
    return True


def drop_op_order_entry(stage: Usd.Stage, finding: Finding) -> bool:
    """Remove the dangling entry ``finding.data['token']`` from the prim's xformOpOrder."""
    attr = _prim_attribute(stage, finding, "xformOpOrder")
    if attr is None:
        return False
    token = finding.data.get("token")
    order = [str(t) for t in attr.Get() or []]
    if token in order:
        attr.Set(Vt.TokenArray([t for t in order if t != token]))
    return True


def _pin_samples(prim: Usd.Prim) -> None:
    """Copy the time samples of the prim's ops into the edit target where only a weaker
    layer holds them, so that writing one sample there (an overlay) keeps the others."""
    target = prim.GetStage().GetEditTarget()
    layer = target.GetLayer()
    for op in UsdGeom.Xformable(prim).GetOrderedXformOps():
        attr = op.GetAttr()
        times = attr.GetTimeSamples()
        if times and not layer.ListTimeSamplesForPath(target.MapToSpecPath(attr.GetPath())):
            values = [attr.Get(t) for t in times]  # all read first: the first Set shadows the rest
            for t, value in zip(times, values):
                attr.Set(value, Usd.TimeCode(t))


def orthonormalize_local(stage: Usd.Stage, finding: Finding) -> bool:
    """Replace the prim's local matrix at ``finding.time`` by its orthonormalized form
    (keeping each basis row's length and the translation), on its own op stack where
    possible."""
    from usd_xform.edits import author_local
    from usd_xform.xmath import orthonormalize

    if finding.joint is not None:
        return False
    prim = stage.GetPrimAtPath(finding.prim)
    if not prim or not prim.IsA(UsdGeom.Xformable):
        return False
    local = np.array(UsdGeom.Xformable(prim).GetLocalTransformation(_time_code(finding.time)), dtype=np.float64)
    if finding.time is not None:
        _pin_samples(prim)
    try:
        author_local(prim, orthonormalize(local, keep_scale=True), time=finding.time, ops="preserve")
    except TargetError:
        return False  # e.g. an instance proxy: the finding stays
    return True


def _unwrap_turns(angles: np.ndarray) -> np.ndarray:
    """Single-axis angles (T,) shifted by whole turns to be closest to the previous."""
    out = angles.copy()
    for k in range(1, len(out)):
        out[k] -= 360.0 * np.round((out[k] - out[k - 1]) / 360.0)
    return out


def unroll_rotate(stage: Usd.Stage, finding: Finding) -> bool:
    """Euler-filter the samples of the rotate op ``finding.attr`` (each sample keeps
    its rotation; jumps over 180 degrees disappear)."""
    attr = _prim_attribute(stage, finding)
    if attr is None:
        return False
    times = attr.GetTimeSamples()
    if len(times) < 2:
        return True
    values = np.array([np.array(attr.Get(t), dtype=np.float64).reshape(-1) for t in times])
    if values.shape[1] == 3:
        op_type = UsdGeom.XformOp.GetOpTypeToken(UsdGeom.XformOp(attr).GetOpType())
        fixed = unroll_euler(values, order=str(op_type)[-3:])
    else:
        fixed = _unwrap_turns(values[:, 0])[:, None]
    if np.array_equal(values, fixed):
        return True
    value_type = attr.GetTypeName().type.pythonClass
    for t, after in zip(times, fixed):  # all samples: see _rewrite_values
        attr.Set(value_type(*after) if values.shape[1] == 3 else float(after[0]), Usd.TimeCode(t))
    return True


__all__ = ["drop_op_order_entry", "normalize_orient", "orthonormalize_local", "unroll_rotate"]
