"""Sheared local transform: basis rows that are not mutually orthogonal.

## What it does
Flags every prim whose local transform (at the default value or at any authored time
sample), and every skeleton joint whose bind or rest transform or animated pose, has
basis rows (rows 0-2 of the upper 3x3) that deviate from 90 degrees to each other by
more than the shear tolerance (`--shear-tolerance`, degrees).  `data.shear_angle` is
the largest deviation, in degrees.  Skinned prims' `primvars:skel:geomBindTransform`
is checked the same way.  (A PointInstancer instance is sheared only by a non-unit
orientation, which XF006 reports.)

## Why is this bad?
Shear cannot be expressed by translate / rotate / scale: exporters to engines,
glTF and most DCC rigs drop or distort it, constraints and IK solve against the
wrong axes, and normals transform incorrectly.  Shear is almost always a mistake
(an accidental `xformOp:transform:shear`, a matrix baked under a non-uniformly scaled
parent).

## Example
```usda
def Xform "Sheared"
{
    matrix4d xformOp:transform = ((1, 0.5, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))
    uniform token[] xformOpOrder = ["xformOp:transform"]
}
```
Use instead:
```usda
def Xform "Sheared"
{
    matrix4d xformOp:transform = ((1.118, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))
    uniform token[] xformOpOrder = ["xformOp:transform"]
}
```

## Fix
With `--fix --unsafe-fixes`: the local matrix is replaced by its orthonormalized form
(Gram-Schmidt on the basis rows, keeping each row's length, i.e. the scale, and the
translation), authored back onto the prim's existing op stack where it can hold it.
Skeleton joints are reported only.

## Fix safety
Unsafe: removing shear changes what the asset looks like.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from usd_xform.check import fixes, samples
from usd_xform.check.rules import CheckContext, FindingBatch, FixSafety, Rule, Severity, register


def check(ctx: CheckContext) -> Iterator[FindingBatch]:
    tol = ctx.options.shear_tolerance
    for rows in samples.matrix_rows(ctx):
        m = rows.metrics
        hits = np.flatnonzero(rows.regular & (m.shear_angle > tol))
        sites = [rows.site(i, "shear") for i in hits.tolist()]
        angles = m.shear_angle[hits].tolist()
        yield RULE.batch_at(ctx, sites, "{} is sheared: basis rows {:.4g} deg from orthogonal",
                            ([rows.label(site) for site in sites], angles), data={"shear_angle": angles})


RULE = register(
    Rule(
        code="XF001",
        slug="sheared-local",
        severity=Severity.ERROR,
        summary="A local (or joint) matrix whose basis rows are not mutually orthogonal",
        doc=__doc__,
        check=check,
        fix=FixSafety.UNSAFE,
        fix_title="Orthonormalize the local matrix, keeping position and scale",
        apply_fix=fixes.orthonormalize_local,
    )
)
