"""The fixes rules offer: each ``(stage, finding) -> bool`` edits ``stage`` (an
:class:`usd_xform.edits.EditSession`'s stage, authoring on its edit target) and
returns True when the finding is fixed afterwards.  They never save.

Safe fixes keep every evaluated transform; unsafe ones change the look and run only
with ``--unsafe-fixes`` (see each rule's doc).  Every value is written with
:func:`usd_xform.edits.set_value`, which keeps the values of the times not fixed (in an
overlay too, where one sample or a default would otherwise hide the input's samples).
"""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdGeom, Vt

from usd_xform.errors import TargetError
from usd_xform.report.models import Finding
from usd_xform.xmath import orthonormalize, unroll_euler

# usd_xform.edits is imported where a fix runs: checking without --fix never loads it.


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
    """Replace the attribute's default value and time samples by ``fix(value)`` (None:
    keep it); only the values that change are written."""
    from usd_xform.edits import set_value

    default = attr.Get(Usd.TimeCode.Default())
    values = ([(None, default)] if default is not None else []) + [(t, attr.Get(t)) for t in attr.GetTimeSamples()]
    changes = [(t, fixed) for t, fixed in ((t, fix(v)) for t, v in values) if fixed is not None]
    for t, fixed in changes:
        set_value(attr, fixed, t)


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
    from usd_xform.edits import set_value

    attr = _prim_attribute(stage, finding, "xformOpOrder")
    if attr is None:
        return False
    token = finding.data.get("token")
    order = [str(t) for t in attr.Get() or []]
    if token in order:
        set_value(attr, Vt.TokenArray([t for t in order if t != token]))
    return True


def orthonormalize_local(stage: Usd.Stage, finding: Finding) -> bool:
    """Replace the prim's local matrix at ``finding.time`` by its orthonormalized form
    (keeping each basis row's length and the translation), on its own op stack where
    possible."""
    from usd_xform.edits import author_local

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
    from usd_xform.edits import set_value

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
    for t, before, after in zip(times, values, fixed):
        if not np.array_equal(before, after):
            set_value(attr, value_type(*after) if values.shape[1] == 3 else float(after[0]), t)
    return True


def remove_suppression_entry(stage: Usd.Stage, finding: Finding) -> bool:
    """Remove the ``usdXform:ignore`` entry ``finding.data['entry']`` from the prim's
    customData (the whole value for a malformed one) on the edit target; without
    entries left the key goes, or, where a weaker layer still holds it, an empty
    array is written over it."""
    from usd_xform.check.suppressions import KEY

    prim = stage.GetPrimAtPath(finding.prim)
    if not prim or prim.IsInstanceProxy() or not prim.HasCustomDataKey(KEY):
        return False
    value = prim.GetCustomDataByKey(KEY)
    entry = finding.data.get("entry")
    left = []
    if entry is not None:
        left = [str(v) for v in value]
        if entry in left:
            del left[len(left) - 1 - left[::-1].index(entry)]
    if left:
        prim.SetCustomDataByKey(KEY, type(value)(left) if isinstance(value, (Vt.StringArray, Vt.TokenArray)) else Vt.StringArray(left))
        return True
    head = KEY.partition(":")[0]
    prim.ClearCustomDataByKey(KEY)
    if prim.HasCustomDataKey(head) and not prim.GetCustomDataByKey(head):
        prim.ClearCustomDataByKey(head)
    if prim.HasCustomDataKey(KEY):  # a weaker layer's opinion shows through
        prim.SetCustomDataByKey(KEY, Vt.StringArray())
    return True


__all__ = ["drop_op_order_entry", "normalize_orient", "orthonormalize_local", "remove_suppression_entry", "unroll_rotate"]
