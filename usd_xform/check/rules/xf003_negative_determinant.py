"""Negative determinant: a reflection (negative scale) in a local or joint matrix.

## What it does
Flags every local transform, and every joint bind / rest transform or animated pose,
whose upper 3x3 has a negative determinant (an odd number of negative scale axes),
at the default value and every authored time sample.  `data.determinant` is the value.
Skinned prims' `primvars:skel:geomBindTransform` is checked the same way, and so is
every PointInstancer instance whose `scales` entry has an odd number of negative
components (`attr` `scales`, `instance` the index, `data.value` the determinant of
`scales @ rotation`; at most `--max-instance-findings` listed, one more finding
counts the rest).

## Why is this bad?
A reflected frame flips triangle winding and normals (back faces render, lighting
inverts), breaks physics (negative-scale colliders), and does not survive conversion
to formats and engines that store positive scale with a rotation: they turn the
reflection into a 180-degree rotation and the asset changes.  Mirrored skeletons
built with negative scale bind differently from their other side.

## Example
```usda
def Xform "Mirrored"
{
    float3 xformOp:scale = (-1, 1, 1)
    uniform token[] xformOpOrder = ["xformOp:scale"]
}
```
Use instead: mirror the geometry itself, or mirror with the `behavior` convention
(`usd-xform mirror --mode behavior`), which keeps proper rotations.

## Fix
Mirror the geometry, or re-author the mirrored side with a proper rotation.  No
automatic fix: the right answer depends on the rig.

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
        hits = np.flatnonzero(rows.regular & (det < 0))
        sites = [rows.site(i, "reflection") for i in hits.tolist()]
        values = det[hits].tolist()
        yield RULE.batch_at(ctx, sites, "{} is a reflection (determinant {:.6g})",
                            ([rows.label(site) for site in sites], values), data={"determinant": values})
    for hits in instance_checks(ctx).of("reflection"):
        yield from instance_findings(RULE, ctx, hits,
                                     lambda det: f"instance transform is a reflection (determinant {det:.6g}): a negative scale")


RULE = register(
    Rule(
        code="XF003",
        slug="negative-determinant",
        severity=Severity.WARNING,
        summary="A local (or joint) matrix with a negative determinant: a reflection",
        doc=__doc__,
        check=check,
    )
)
