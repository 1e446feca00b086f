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
from usd_xform.check.instances import repeated_rows
from usd_xform.check.rules import CheckContext, Finding, Rule, Severity, register


def check(ctx: CheckContext) -> Iterator[Finding]:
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
    paths = ctx.xforms.paths
    rows = hits[first]
    order = np.argsort(rows, kind="stable")
    rows, counts, largest = rows[order], counts[order], np.asarray(largest, dtype=np.float64)[order]
    ancestors = worlds.ancestor[rows].tolist()
    shears = angle[rows].tolist()
    times = worlds.time[rows]
    for i, anc, shear, time, count, top in zip(
        rows.tolist(), ancestors, shears, np.where(np.isnan(times), None, times).tolist(), counts.tolist(), largest.tolist()
    ):
        ancestor = paths[anc] if anc >= 0 else None
        cause = f" inherited from the non-uniform scale of {ancestor}" if ancestor else ""
        yield RULE.finding(
            ctx,
            worlds.prim[i],
            f"world matrix is sheared ({shear:.4g} deg){cause}",
            time=time,
            data={"shear_angle": shear, "ancestor": ancestor, "sheared_samples": count, "max_shear_angle": top},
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
