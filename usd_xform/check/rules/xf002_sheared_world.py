"""Sheared world transform inherited from a non-uniformly scaled ancestor.

## What it does
Flags every prim whose own local transform is orthogonal but whose world transform is
sheared beyond the shear tolerance, at the default value or at any time where it or
an ancestor is sampled.  The shear comes from a rotated prim under an ancestor with
non-uniform scale; the finding names that ancestor (`data.ancestor`: the nearest
ancestor whose local matrix has non-uniform scale or shear) so reports can group the
findings by it.  Each prim is reported once, at the first time its world is sheared
(the default value first); `data.sheared_samples` counts the times it is and
`data.max_shear_angle` is the largest angle among them.  Inside native instances, a
shear whose ancestor lies inside the prototype is reported once, on the first instance
(`data.instances`); one whose ancestor is the instance's own (outside the prototype) is
reported per instance.

PointInstancer instances are checked the same way: an instance whose own transform
(`scales @ rotation @ translate` of its entries) is orthogonal but whose world
(that times the instancer's world) is sheared, reported on the instancer with
`instance` set, `attr` the orientation array, `data.ancestor` the instancer or the
ancestor with the non-uniform scale.  The shear tolerance there follows the
orientations' precision (usd-core uses the quaternions unnormalized): the larger of
`--shear-tolerance` and 16 units of roundoff in radians, **half** 0.448 deg, **float**
5.5e-5 deg, so that unit quaternions rounded to half give no finding.  At most
`--max-instance-findings` instances are listed per instancer; one more finding counts
the rest (`data.left_out`).

## Why is this bad?
The prim looks sheared in the scene although nothing on it says so.  Engines and
formats that store translate / rotate / scale per node (glTF, game engines, most
rig exports) cannot represent it and silently change the look; world-space
constraints and baking pick up the shear.

## Example
```usda
def Xform "Stretched"
{
    float3 xformOp:scale = (1, 3, 1)
    uniform token[] xformOpOrder = ["xformOp:scale"]

    def Xform "Rotated"
    {
        float3 xformOp:rotateXYZ = (0, 0, 45)
        uniform token[] xformOpOrder = ["xformOp:rotateXYZ"]
    }
}
```
Use instead: scale the geometry (or a leaf Xform holding it), not a parent of rotated
children.

## Fix
Move the non-uniform scale from the ancestor down to the leaves, or freeze it into the
geometry.  No automatic fix.

## Fix safety
No fix is offered.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from usd_xform.check import samples
from usd_xform.check.instances import ShearedInstances, instance_checks
from usd_xform.check.prototypes import repeated_rows
from usd_xform.check.rules import CheckContext, Finding, FindingBatch, Rule, Severity, register


def check(ctx: CheckContext) -> Iterator[FindingBatch | Finding]:
    tol = ctx.options.shear_tolerance
    worlds = samples.world_rows(ctx)
    angle = worlds.metrics.shear_angle
    # a repeated instance proxy sheared from inside its prototype repeats the first instance's finding
    repeated = repeated_rows(ctx)
    inside = repeated[worlds.prim_index] & (worlds.ancestor >= 0) & repeated[np.maximum(worlds.ancestor, 0)]
    hits = np.flatnonzero(worlds.regular & worlds.local_orthogonal & (angle > tol) & ~inside)
    # rows come default first, then by time: the first hit of a prim is its earliest
    prims, first, counts = np.unique(worlds.prim_index[hits], return_index=True, return_counts=True)
    by_prim = hits[np.argsort(worlds.prim_index[hits], kind="stable")]
    largest = np.maximum.reduceat(angle[by_prim], np.concatenate([[0], np.cumsum(counts)[:-1]])) if len(hits) else []
    rows = hits[first]
    order = np.argsort(rows, kind="stable")
    rows, counts, largest = rows[order], counts[order], np.asarray(largest, dtype=np.float64)[order]
    paths = ctx.xforms.paths
    named = {a: paths[a] for a in np.unique(worlds.ancestor[rows]).tolist() if a >= 0}
    ancestors = [named.get(a) for a in worlds.ancestor[rows].tolist()]
    causes = {a: f" inherited from the non-uniform scale of {a}" for a in named.values()}
    shears = angle[rows].tolist()
    yield RULE.batch(
        ctx, worlds.prim[rows].tolist(), "world matrix is sheared ({:.4g} deg){}",
        (shears, [causes.get(a, "") for a in ancestors]),
        time=worlds.time[rows],
        data={"shear_angle": shears, "ancestor": ancestors, "sheared_samples": counts.tolist(),
              "max_shear_angle": largest.tolist()},
    )
    for sheared in instance_checks(ctx).sheared:
        yield from _instance_findings(ctx, sheared)


def _instance_findings(ctx: CheckContext, sheared: ShearedInstances) -> Iterator[Finding]:
    """One finding per sheared instance (at its first sheared time), capped."""
    inst = sheared.instancer
    hits = np.flatnonzero(sheared.first >= 0)
    limit = ctx.options.max_instance_findings
    kept = hits if limit is None else hits[:limit]
    for i in kept.tolist():
        k = int(sheared.first[i])
        ancestor = sheared.ancestor[k]
        shear = float(sheared.first_angle[i])
        cause = f" inherited from the non-uniform scale of {ancestor}" if ancestor else ""
        yield RULE.finding(
            ctx, inst.path, f"instance world matrix is sheared ({shear:.4g} deg){cause}",
            time=sheared.times[k], attr=inst.orientation_attr, instance=i,
            data={"shear_angle": shear, "ancestor": ancestor, "sheared_samples": int(sheared.count[i]),
                  "max_shear_angle": float(sheared.largest[i]), "tolerance": sheared.tolerance},
        )
    if len(kept) < len(hits):
        first = int(hits[len(kept)])
        k = int(sheared.first[first])
        yield RULE.finding(
            ctx, inst.path,
            f"... and {len(hits) - len(kept):,} more instances with a sheared world (findings past the first "
            f"{limit} of this rule on this instancer are counted, not listed; --max-instance-findings)",
            time=sheared.times[k], attr=inst.orientation_attr,
            data={"left_out": int(len(hits) - len(kept)), "total": int(len(hits)), "limit": limit,
                  "first_left_out": first, "ancestor": sheared.ancestor[k]},
        )


RULE = register(
    Rule(
        code="XF002",
        slug="sheared-world",
        severity=Severity.WARNING,
        summary="An orthogonal local matrix whose world matrix is sheared by a non-uniformly scaled ancestor",
        doc=__doc__,
        check=check,
    )
)
