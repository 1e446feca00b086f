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


def _value_times(attr: Usd.Attribute) -> list[Usd.TimeCode]:
    """The default time (if a default is authored) and every authored sample."""
    codes = [Usd.TimeCode(t) for t in attr.GetTimeSamples()]
    if attr.Get(Usd.TimeCode.Default()) is not None:
        codes.insert(0, Usd.TimeCode.Default())
    return codes


def normalize_orient(stage: Usd.Stage, finding: Finding) -> bool:
    """Normalize the orient op ``finding.attr`` at every sample; zero becomes identity
    (what usd-core evaluates it to)."""
    attr = _prim_attribute(stage, finding)
    if attr is None:
        return False
    for code in _value_times(attr):
        q = attr.Get(code)
        if q is None:
            continue
        length = q.GetLength()
        if np.isfinite(length) and abs(length - 1.0) > 0.0:
            attr.Set(q.GetNormalized() if length > 0 else type(q)(1.0, 0.0, 0.0, 0.0), code)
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
    op_type = UsdGeom.XformOp.GetOpTypeToken(UsdGeom.XformOp(attr).GetOpType())
    times = attr.GetTimeSamples()
    if len(times) < 2:
        return True
    values = np.array([np.array(attr.Get(t), dtype=np.float64).reshape(-1) for t in times])
    if values.shape[1] == 3:
        fixed = unroll_euler(values, order=str(op_type)[-3:])
    else:
        fixed = _unwrap_turns(values[:, 0])[:, None]
    value_type = attr.GetTypeName().type.pythonClass
    for t, before, after in zip(times, values, fixed):
        if not np.array_equal(before, after):
            attr.Set(value_type(*after) if values.shape[1] == 3 else float(after[0]), t)
    return True


__all__ = ["drop_op_order_entry", "normalize_orient", "orthonormalize_local", "unroll_rotate"]
