"""Units and up axis across composition: what ``layer-units-mismatch`` (XF021),
``layer-up-axis-mismatch`` (XF022) and ``invalid-stage-metrics`` (XF023) share, and
their fix.

One pass per check (:func:`units_pass`, shared on the context): the metrics of every
arc (:func:`usd_xform.read.metrics.read_metrics`), then, for the references and payloads
whose two sides differ, the arc prims' composed locals and their targets' own root
locals, judged at once (:func:`usd_xform.xmath.judge_arcs`, batched over the arcs).
An arc is corrected when its prim's local, the target's own root local taken out,
scales by ``target_mpu / introducing_mpu`` (uniformly, relative
:data:`usd_xform.xmath.UNITS_TOLERANCE`) and points the target's up axis along the
introducing stack's (any rotation about that axis and any translation is placement).

The fix (:func:`correct_arc`, unsafe) authors the corrective as the innermost ops of
the arc's prim, named as Omniverse's Metrics Assembler names them
(:data:`usd_xform.edits.units.CORRECTIVE_SUFFIXES`): ``xformOp:scale:unitsResolve`` and
``xformOp:rotateX:unitsResolve`` (another axis of rotation ``rotateXYZ``, a corrective that
is no scaled rotation ``transform``); the innermost correctives already there are replaced.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from pxr import Gf, Usd, UsdGeom

from usd_xform.check.rules import CheckContext, Finding, Rule
from usd_xform.edits.units import (
    plain_value,
    author_corrective,
    corrective_op_values,
    stack_local,
    trailing_correctives,
)
from usd_xform.read.metrics import MetricsArc, StageMetrics, asset_root_local, read_metrics
from usd_xform.xmath import arc_corrective, judge_arcs, up_vector

@dataclass
class UnitsPass:
    """The metrics of a stage and the judgement of its mismatched prim arcs.

    ``arcs`` the references and payloads whose sides' (valid) metrics differ, with
    ``local`` (A, 4, 4) their prims' locals, ``asset`` (A, 4, 4) their targets' own root
    locals, ``scale`` / ``uniform`` / ``up`` / ``upright`` from
    :func:`usd_xform.xmath.judge_arcs`; ``layer_arcs`` the sublayers and clips whose
    metrics differ from their stack's.
    """

    metrics: StageMetrics
    arcs: list[MetricsArc]
    local: np.ndarray
    asset: np.ndarray
    scale: np.ndarray
    uniform: np.ndarray
    up: np.ndarray
    upright: np.ndarray
    layer_arcs: list[MetricsArc]


def _differs(arc: MetricsArc) -> bool:
    return arc.target.valid and arc.introducing.valid and (arc.units_differ or arc.up_differs)


def judge(metrics: StageMetrics, xforms=None) -> UnitsPass:
    """The mismatched arcs of ``metrics`` judged at once (``xforms``: the check's
    :class:`usd_xform.read.StageXforms`, whose locals are reused)."""
    arcs = [a for a in metrics.arcs if a.prim_arc and _differs(a)]
    local, asset = metrics.locals(arcs, xforms)
    judged = judge_arcs(local[:, :3, :3], asset[:, :3, :3], np.array([a.factor for a in arcs]),
                        np.array([up_vector(a.target.up_axis) for a in arcs]).reshape(-1, 3),
                        np.array([up_vector(a.introducing.up_axis) for a in arcs]).reshape(-1, 3))
    layer_arcs = [a for a in metrics.arcs if not a.prim_arc and _differs(a)]
    return UnitsPass(metrics, arcs, local, asset, *judged, layer_arcs)


def units_pass(ctx: CheckContext) -> UnitsPass:
    """The shared pass of the three rules (read once per check)."""
    return ctx.shared("units", lambda c: judge(read_metrics(c.stage, c.xforms.clip_prims), c.xforms))


def _arc_text(arc: MetricsArc) -> str:
    target = f"@{arc.target.layer}@" + (f"<{arc.target_path}>" if arc.target_path else "")
    return f"{arc.kind} {target}"


def arc_data(arc: MetricsArc) -> dict:
    """The arc and both sides' values, for a finding's ``data``."""
    return {
        "arc": arc.kind, "asset": arc.target.layer, "target_path": arc.target_path, "introduced_by": arc.layer,
        "introducing_layer_stack": arc.introducing.layer, "factor": arc.factor,
        "target_meters_per_unit": arc.target.meters_per_unit,
        "target_meters_per_unit_authored": arc.target.authored_meters_per_unit is not None,
        "introducing_meters_per_unit": arc.introducing.meters_per_unit,
        "introducing_meters_per_unit_authored": arc.introducing.authored_meters_per_unit is not None,
        "target_up_axis": arc.target.up_axis, "target_up_axis_authored": arc.target.authored_up_axis is not None,
        "introducing_up_axis": arc.introducing.up_axis,
        "introducing_up_axis_authored": arc.introducing.authored_up_axis is not None,
    }


def corrective_ops(arc_values: dict, local: np.ndarray, asset: np.ndarray) -> tuple[np.ndarray, list]:
    """``(C (3, 3), ops)``: the corrective of an arc (``arc_values`` as :func:`arc_data`
    has them) for a prim whose local without correctives is ``local`` (4, 4), and the ops
    that author it (:func:`usd_xform.edits.units.corrective_op_values`); C is NaN when none can be made."""
    units = abs(arc_values["target_meters_per_unit"] / arc_values["introducing_meters_per_unit"] - 1.0) > 1e-12
    up = arc_values["target_up_axis"] != arc_values["introducing_up_axis"]
    C = arc_corrective(local[:3, :3], asset[:3, :3],
                       arc_values["target_meters_per_unit"] / arc_values["introducing_meters_per_unit"],
                       up_vector(arc_values["target_up_axis"]), up_vector(arc_values["introducing_up_axis"]),
                       units=units, up=up)
    return C, ([] if not np.isfinite(C).all() else corrective_op_values(C))


def correct_prim(prim: Usd.Prim, arc_values: dict, asset: np.ndarray) -> bool:
    """Author the corrective of an arc on ``prim`` (the stage's edit target), replacing
    the correctives already in its stack; True when the prim is corrected afterwards."""
    if not prim or prim.IsInstanceProxy() or not prim.IsA(UsdGeom.Xformable):
        return False  # an arc inside an instanceable asset: only the asset can hold its corrective
    xformable = UsdGeom.Xformable(prim)
    time = Usd.TimeCode.EarliestTime()
    ops = xformable.GetOrderedXformOps()
    kept = ops[:trailing_correctives(ops)]
    C, new_ops = corrective_ops(arc_values, stack_local(kept, time), asset)
    if not new_ops:
        return False
    author_corrective(prim, kept, xformable.GetResetXformStack(), new_ops)
    return corrected(arc_values, np.array(xformable.GetLocalTransformation(time)), asset)


def corrected(arc_values: dict, local: np.ndarray, asset: np.ndarray) -> bool:
    """Whether a prim with ``local`` (4, 4) corrects the arc ``arc_values`` describes."""
    factor = arc_values["target_meters_per_unit"] / arc_values["introducing_meters_per_unit"]
    judged = judge_arcs(local[:3, :3], asset[:3, :3], factor, up_vector(arc_values["target_up_axis"]),
                        up_vector(arc_values["introducing_up_axis"]))
    units_ok = abs(factor - 1.0) <= 1e-12 or bool(judged.uniform)
    up_ok = arc_values["target_up_axis"] == arc_values["introducing_up_axis"] or bool(judged.upright)
    return units_ok and up_ok


def correct_arc(stage: Usd.Stage, finding: Finding) -> bool:
    """The unsafe fix of XF021 / XF022: the corrective on the arc's prim (every prim of a
    grouped finding, ``data["arc_prims"]``).  A sublayer or a clip has no prim to hold it,
    an arc inside an instanceable asset can only be corrected in the asset: False."""
    data = finding.data
    if data.get("arc") not in ("reference", "payload"):
        return False
    asset = np.asarray(data["asset_root"], dtype=np.float64) if "asset_root" in data else np.eye(4)
    results = [correct_prim(stage.GetPrimAtPath(path), data, asset) for path in data.get("arc_prims") or [finding.prim]]
    return all(results)


def _grouped(rule: Rule, ctx: CheckContext, entries: list[tuple[MetricsArc, str, dict]], key) -> Iterator[Finding]:
    """One finding per entry, except native instances with the same ``key``: one finding
    on the first of them, ``data`` counting (``instances``) and listing them
    (``instance_paths``: the first 5; ``arc_prims``: every one, what the fix corrects)."""
    groups: dict = defaultdict(list)
    for arc, message, data in entries:
        groups[(key(arc, data), arc.prim) if not arc.instance else (key(arc, data),)].append((arc, message, data))
    for members in groups.values():
        arc, message, data = members[0]
        if len(members) > 1:
            paths = sorted(a.prim for a, _, _ in members)
            data = {**data, "instances": len(paths), "instance_paths": paths[:5], "arc_prims": paths}
            message += f" (and {len(paths) - 1} more instance{'s' if len(paths) > 2 else ''} of the same arc)"
            arc = next(a for a in members if a[0].prim == paths[0])[0]
        finding = rule.finding(ctx, arc.prim, message, data=data)
        finding.layer = arc.layer
        yield finding


def mismatch_findings(rule: Rule, ctx: CheckContext, units: bool) -> Iterator[Finding]:
    """XF021 (``units``) or XF022: the uncorrected prim arcs and the sublayers / clips
    whose units (or up axis) differ from their stack's."""
    found = units_pass(ctx)
    entries = []
    for i, arc in enumerate(found.arcs):
        if not (arc.units_differ if units else arc.up_differs) or (found.uniform[i] if units else found.upright[i]):
            continue
        data = {**arc_data(arc), "matrix": found.local[i].tolist()}
        if arc.asset_ops:
            data["asset_root"] = found.asset[i].tolist()
        C, ops = corrective_ops(data, _without_correctives(ctx.stage, arc.prim, found.local[i]), found.asset[i])
        data["corrective"] = {name: plain_value(value) for name, value in ops}
        if np.isfinite(C).all():
            data["corrective_matrix"] = C.tolist()
        entries.append((arc, _prim_message(arc, i, found, units, ops), data))
    for arc in found.layer_arcs:
        if arc.units_differ if units else arc.up_differs:
            entries.append((arc, _layer_message(arc, units), arc_data(arc)))
    yield from _grouped(rule, ctx, entries, lambda arc, data: (
        arc.kind, arc.layer, arc.target.layer, arc.target_path, arc.introducing.layer,
        repr(data.get("corrective")), arc.proxy))


def _without_correctives(stage: Usd.Stage, path: str, local: np.ndarray) -> np.ndarray:
    """The prim's local without its innermost corrective ops (``local`` when it has none)."""
    prim = stage.GetPrimAtPath(path)
    if not prim or not prim.IsA(UsdGeom.Xformable):
        return local
    ops = UsdGeom.Xformable(prim).GetOrderedXformOps()
    start = trailing_correctives(ops)
    return local if start == len(ops) else stack_local(ops[:start], Usd.TimeCode.EarliestTime())


def _ops_text(ops: list) -> str:
    if not ops:
        return "no corrective can be made (a sheared or unevenly scaled placement)"
    parts = []
    for name, value in ops:
        v = plain_value(value)
        parts.append(f"{name} = {v[0]:g}" if name.startswith("xformOp:scale") else
                     f"{name} = {v:g}" if isinstance(v, float) else name)
    return "the corrective is " + ", ".join(parts)


def _prim_message(arc: MetricsArc, i: int, found: UnitsPass, units: bool, ops: list) -> str:
    side = f"the layer stack that introduced it (@{arc.introducing.layer}@)"
    if units:
        scale = float(found.scale[i])
        size = (f"comes in at {scale / arc.factor:g} times its real size" if np.isfinite(scale)
                else "has a singular transform")
        return (f"{_arc_text(arc)} is in {arc.target.describe_units()}, {side} in "
                f"{arc.introducing.describe_units()}: its content {size} (the prim scales it by "
                f"{scale:g}, it needs {arc.factor:g}); {_ops_text(ops)}")
    up = found.up[i]
    pointing = (f"its up axis points along ({up[0]:.6g}, {up[1]:.6g}, {up[2]:.6g})" if np.isfinite(up).all()
                else "its up axis is lost (a singular transform)")
    return (f"{_arc_text(arc)} is {arc.target.describe_up()}, {side} {arc.introducing.describe_up()}: "
            f"its content lies on its side ({pointing}, not along +{arc.introducing.up_axis}); {_ops_text(ops)}")


def _layer_message(arc: MetricsArc, units: bool) -> str:
    target = arc.target.describe_units() if units else arc.target.describe_up()
    stack = arc.introducing.describe_units() if units else arc.introducing.describe_up()
    what = "value clip" if arc.kind == "clip" else "sublayer"
    where = "the stage's layer stack" if arc.prim == "/" else f"the layer stack of @{arc.introducing.layer}@"
    return (f"{what} @{arc.target.layer}@ of @{arc.layer}@ is in {target}, {where} in {stack}: no prim can hold "
            "a corrective for it (no automatic fix; convert the layer, e.g. with `usd-xform units`)")


def invalid_findings(rule: Rule, ctx: CheckContext) -> Iterator[Finding]:
    """XF023: every layer met (the stage's root layer and sublayers at ``/``, arc
    targets at their prims) whose authored metrics are invalid, one finding per layer
    and prim (instances grouped)."""
    metrics = units_pass(ctx).metrics
    entries = []
    if not metrics.stage.valid:
        arc = MetricsArc("root layer", "/", metrics.stage.layer, metrics.stage, metrics.stage)
        entries.append((arc, _invalid_message(arc), _invalid_data(arc)))
    for arc in metrics.arcs:
        if not arc.target.valid:
            entries.append((arc, _invalid_message(arc), _invalid_data(arc)))
    yield from _grouped(rule, ctx, entries, lambda arc, data: (arc.kind, arc.target.layer, arc.layer, arc.proxy))


def _invalid_message(arc: MetricsArc) -> str:
    where = ("the stage's root layer" if arc.kind == "root layer" else
             f"{arc.kind} @{arc.target.layer}@" + (f"<{arc.target_path}>" if arc.target_path else ""))
    return f"{where}: " + "; ".join(arc.target.problems())


def _invalid_data(arc: MetricsArc) -> dict:
    return {"arc": arc.kind, "layer_with_metrics": arc.target.layer, "target_path": arc.target_path,
            "introduced_by": arc.layer, "meters_per_unit": _json_value(arc.target.authored_meters_per_unit),
            "up_axis": _json_value(arc.target.authored_up_axis), "problems": arc.target.problems()}


def _json_value(value) -> object:
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        return value if np.isfinite(value) else str(value)
    return str(value)


__all__ = ["UnitsPass", "correct_arc", "judge", "corrected", "corrective_ops", "invalid_findings", "mismatch_findings",
           "units_pass"]
