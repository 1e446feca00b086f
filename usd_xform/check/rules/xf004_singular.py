"""Singular transform: a zero (or vanishing) scale.

## What it does
Flags every local transform, joint bind / rest transform and animated joint pose whose
upper 3x3 determinant is, in absolute value, below the singular tolerance: a zero
scale on some axis, or basis rows that collapse onto a plane or line.  Every authored
time sample is checked, so a single collapsed frame in an animation is found.
`data.determinant` is the value.  Skinned prims' `primvars:skel:geomBindTransform` is
checked the same way, and so is every PointInstancer instance (`scales @ rotation` of
its entries; `attr` is `scales` for a zero scale, the orientation array for a
degenerate non-unit quaternion, `instance` the index, `data.value` the determinant;
at most `--max-instance-findings` listed per array, one more finding counts the rest).

## Why is this bad?
A singular matrix has no inverse: children cannot be re-parented or constrained,
world-to-local conversions divide by zero, normals become NaN and bounding boxes
degenerate.  A single zero-scale key (often used to "hide" an object) breaks motion
blur and any tool that inverts the transform at that frame.

## Example
```usda
def Xform "Collapsed"
{
    float3 xformOp:scale.timeSamples = {1: (1, 1, 1), 2: (1, 0, 1), 3: (1, 1, 1)}
    uniform token[] xformOpOrder = ["xformOp:scale"]
}
```
Use instead: hide with `visibility = "invisible"`, and keep scales away from zero.

## Fix
Replace the zero scale (for hiding, animate visibility).  No automatic fix.

## Fix safety
No fix is offered.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from usd_xform.check import samples
from usd_xform.check.instances import instance_checks, instance_findings
from usd_xform.check.rules import CheckContext, Finding, FindingBatch, Rule, Severity, register


def check(ctx: CheckContext) -> Iterator[FindingBatch | Finding]:
    for rows in samples.matrix_rows(ctx):
        det = rows.metrics.determinant
        hits = np.flatnonzero(rows.finite & rows.singular)
        sites = [rows.site(i, "singular") for i in hits.tolist()]
        values = det[hits].tolist()
        yield RULE.batch_at(ctx, sites, "{} is singular (determinant {:.3g})",
                            ([rows.label(site) for site in sites], values),
                            data={"determinant": values, "tolerance": [ctx.options.singular_tolerance] * len(sites)})
    for hits in instance_checks(ctx).of("singular"):
        cause = "a zero scale" if hits.attr == "scales" else "a degenerate non-unit orientation"
        yield from instance_findings(RULE, ctx, hits,
                                     lambda det, cause=cause: f"instance transform is singular (determinant {det:.3g}): {cause}")


RULE = register(
    Rule(
        code="XF004",
        slug="singular",
        severity=Severity.ERROR,
        summary="A matrix whose determinant vanishes (a zero scale), at any time sample",
        doc=__doc__,
        check=check,
    )
)
