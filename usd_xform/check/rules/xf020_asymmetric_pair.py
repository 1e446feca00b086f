"""Left/right pairs whose transforms are not mirror images under the rig's own convention.

## What it does
Pairs the left and right joints of every UsdSkel skeleton (by name, then by
mirrored position) and the Xformables of the stage (by name only), fits the
mirror plane to them (the plane most pairs agree on: a chain that moved together
votes once), and finds the convention most pairs follow (`behavior`,
`orientation`, `symmetric` or `reflection`, see `usd-xform mirror`).  A pair is
asymmetric when, under that convention, the mirrored left frame is more than 1
degree from the right frame, or the mirrored left position is more than 0.2% of
the rig size from the right position.  Skeletons are measured on
`bindTransforms` (skeleton space), Xforms on world matrices at the default time.

It reports causes, not their echoes:

- **Inherited offsets.** A pair whose locals mirror each other (the right joint
  is where the mirror of the left joint's local puts it under the right parent)
  moved with its parent pair and is not reported.  The cause, the highest pair
  whose own locals differ, is reported once, with `data.descendants` the pairs
  below that moved with it.  A cause below a moved parent pair is measured under
  its parents (`data.under_parents`): its own error, not its parents' too.
- **Shape symmetries.** Frames of a gprim that differ by a symmetry of its shape
  draw the same shape: a `Sphere` under any turn, a `Capsule` or `Cylinder` under
  turns about its `axis` (and end over end), a `Cone`, `Capsule_1` or
  `Cylinder_1` under turns about its `axis`, a `Cube` under quarter turns.  What
  is left is measured (a tilt of a capsule's axis is found; `data.symmetry` says
  what was allowed for); a `Mesh` has none.  A prim moved by its parent's hidden
  turn is reported itself.
- **Layout is not a rig.** Pairs of model prims (kind `component`, `assembly`,
  `group`: assets placed in a set) are not judged, nor what moved with them;
  `usd-xform mirror --root` still mirrors them when asked.

## Why is this bad?
An asymmetric pair is usually an accident: a hand-edited joint, a re-oriented
bone on one side only, a foot rotated in the bind pose.  Mirrored animation,
retargeting and symmetric skin weights then go wrong on that side only, which is
hard to see on a single pose.

## Example
```usda
def Skeleton "Skel" (prepend apiSchemas = ["SkelBindingAPI"])
{
    uniform token[] joints = ["Hips", "Hips/LeftArm", "Hips/RightArm"]
    uniform matrix4d[] bindTransforms = [
        ((1,0,0,0), (0,1,0,0), (0,0,1,0), (0,0,0,1)),
        ((1,0,0,0), (0,1,0,0), (0,0,1,0), (10,0,0,1)),
        ((1,0,0,0), (0,0,1,0), (0,-1,0,0), (-10,0,0,1))   # turned 90 degrees
    ]
}
```

## Fix
Mirror the good side onto the other: `usd-xform mirror FILE -o OUT --from left`
(pick the convention with `--mode` if the rig's pairs are too few to tell).

## Fix safety
No automatic fix: which side is right is the artist's call, and mirroring changes
the look of the other side.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from usd_xform.check.rules import CheckContext, Finding, Rule, Severity, register
from usd_xform.errors import TargetError, UsageError
from usd_xform.mirror.causes import anchors, parent_pairs
from usd_xform.mirror.convention import inherited_errors

#: A pair is asymmetric beyond this many degrees ...
ANGLE_TOLERANCE_DEG = 1.0
#: ... or beyond this fraction of the rig size in position.
POSITION_TOLERANCE = 2e-3


def _measures(ctx: CheckContext):
    """The measured rigs of the file: every skeleton (pairs by name, then position) and
    the Xform hierarchy (pairs by name only, so that unrelated prims never pair)."""
    from usd_xform.mirror.api import MirrorOptions, find_rigs, measure_rig

    options = MirrorOptions(angle_tolerance=ANGLE_TOLERANCE_DEG)
    skeletons = list(ctx.skeletons or [])
    # without skeletons, find_rigs gives the Xform rig: measured (without geometry) below
    found = find_rigs(ctx.stage, options, xforms=ctx.xforms, skeletons=skeletons) if skeletons else []
    rigs = [(rig, options) for rig in found if rig.kind == "skeleton"]
    try:
        xform = find_rigs(ctx.stage, options, xforms=ctx.xforms, skeletons=[])
    except TargetError:
        xform = []  # no Xformable at all
    rigs += [(rig, options.model_copy(update={"geometric": False})) for rig in xform]
    for rig, rig_options in rigs:
        try:
            yield measure_rig(rig, rig_options)
        except UsageError:
            continue  # nothing pairs: no rig to judge


def _excused(measure, rows: np.ndarray) -> np.ndarray:
    """Of the pairs ``rows``, those that are layout, not a rig: a model prim on either side
    (kind component, assembly, group: assets placed in a set).  Shape (len(rows),) bool."""
    rig = measure.rig
    if rig.kind != "xform" or not len(rows):
        return np.zeros(len(rows), dtype=bool)
    prims, stage_rows = rig.xforms.prims, rig.xrig.rows
    pairs = measure.pairing.pairs
    return np.array([prims[stage_rows[a]].IsModel() or prims[stage_rows[b]].IsModel()
                     for a, b in zip(pairs.left[rows].tolist(), pairs.right[rows].tolist())], dtype=bool)


def _causes(measure, fit, position_limit: float):
    """Per pair of a measured rig: the cause it moved with (:func:`usd_xform.mirror.causes.anchors`;
    a reported pair is its own), whether it is inherited, its parent pair, and (2, P) its
    angle and position error under its parents (NaN where its parent pair is not off)."""
    rig, pairing = measure.rig, measure.pairing
    pairs, plane = pairing.pairs, pairing.plane
    off_positions = pairs.position_error > position_limit
    bad = ~(fit.angles <= fit.tolerance) | off_positions  # NaN: no frame to compare, off
    reportable = ~(fit.world <= fit.tolerance) | off_positions
    parents = parent_pairs(rig.parent_index, pairs.left, pairs.right)
    below = np.flatnonzero(bad & (parents >= 0))
    below = below[bad[parents[below]]]
    angles, errors = inherited_errors(rig.matrices, rig.parent_index, pairs.left[below], pairs.right[below],
                                      plane.plane, fit.mode, plane.offset,
                                      measure.symmetries.take(below) if measure.symmetries is not None else None)
    inherited = np.zeros(len(pairs), dtype=bool)
    inherited[below] = (angles <= fit.tolerance) & (errors <= position_limit)
    own = np.full((2, len(pairs)), np.nan)  # the angles and position errors under the parents, where measured
    own[:, below] = angles, errors
    excused = np.zeros(len(pairs), dtype=bool)
    rows = np.flatnonzero(bad)
    excused[rows] = _excused(measure, rows)
    return anchors(inherited, parents, reportable & ~excused, excused), inherited, parents, own


def check(ctx: CheckContext) -> Iterable[Finding]:
    for measure in _measures(ctx):
        rig, pairing = measure.rig, measure.pairing
        if not pairing.pairs:
            continue
        fit = measure.fits[0]
        follow = f"{fit.count}/{fit.voters}"  # once: counting is a pass over every pair
        position_limit = POSITION_TOLERANCE * pairing.size
        plane = pairing.plane
        anchor, inherited, parents, own = _causes(measure, fit, position_limit)
        reported = np.flatnonzero(anchor == np.arange(len(anchor)))
        moved_with = np.bincount(anchor[anchor >= 0], minlength=len(anchor)) - 1  # the cause itself is one
        # a cause below a moved parent pair is measured under its parents: its own error, not its parents' too
        under_parents = ~np.isnan(own[0]) & ~inherited
        angles = np.where(under_parents, own[0], fit.world)
        errors = np.where(under_parents, own[1], pairing.pairs.position_error)
        bad_angles = ~(angles <= fit.tolerance)
        bad_positions = errors > position_limit
        symmetries = measure.symmetries
        for k in reported.tolist():  # only the reported pairs as objects
            pair, angle, error = pairing.pairs[k], float(angles[k]), float(errors[k])
            bad_angle, bad_position = bool(bad_angles[k]), bool(bad_positions[k])
            left, right = rig.labels[pair.left], rig.labels[pair.right]
            symmetry = symmetries.describe(k) if symmetries is not None else ""
            where = " under their parents" if under_parents[k] else ""
            parts = []
            if bad_angle:
                parts.append("frames of opposite handedness" if fit.mismatch[k] else f"frames {angle:.3g} deg apart"
                             + where + (f" (beyond {symmetry})" if symmetry else ""))
            if bad_position:
                parts.append(f"positions {error:.3g} apart{where} (rig size {pairing.size:.3g})")
            if inherited[k]:  # its locals mirror: it moved with a parent pair whose own shape hides the move
                above = pairing.pairs[int(parents[k])]
                parts.append(f"moved with {rig.labels[above.left]} and {rig.labels[above.right]}, "
                             "whose shape hides the turn")
            descendants = int(moved_with[k])
            if descendants:
                parts.append(f"{descendants} pair{'s' if descendants > 1 else ''} below moved with it")
            message = (
                f"{left} and {right} are not mirror images under the rig's {fit.mode.value} convention "
                f"({follow} pairs follow it; {plane.plane.value} plane at {plane.offset:.4g}): "
                + ", ".join(parts)
            )
            data = {
                "left": left,
                "right": right,
                "method": pair.method,
                "mode": fit.mode.value,
                "mode_fit": follow,
                "plane": plane.plane.value,
                "offset": plane.offset,
                "angle": angle if np.isfinite(angle) else None,
                "handedness_mismatch": bool(fit.mismatch[k]),
                "position_error": error,
                "rig_size": pairing.size,
                "under_parents": bool(under_parents[k]),
                "descendants": descendants,
                "symmetry": symmetry or None,
            }
            if rig.kind == "skeleton":
                yield RULE.finding(ctx, rig.path, message, data=data, joint=right, attr="bindTransforms")
            else:
                yield RULE.finding(ctx, right, message, data=data)


RULE: Rule = register(
    Rule(
        code="XF020",
        slug="asymmetric-pair",
        severity=Severity.WARNING,
        summary="A left/right pair whose transforms are not mirror images under the rig's convention",
        doc=__doc__,
        check=check,
        per_instance=True,  # world matrices: an instance's place decides
    )
)
