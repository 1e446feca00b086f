"""Projective matrix: a transform op whose last column is not (0, 0, 0, 1).

## What it does
Flags every `xformOp:transform` matrix (at the default value and every authored time
sample), every joint bind / rest transform and skinned prim's
`primvars:skel:geomBindTransform`, whose last column differs from
(0, 0, 0, 1) (beyond rounding: 1e-9), i.e. a projective, non-affine matrix.  `data.last_column` holds it.

## Why is this bad?
USD transforms are affine; renderers, physics and exporters assume so.  usd-core
multiplies the matrix as given, so points get a perspective divide (or none, depending
on the consumer), and every decomposition into translate / rotate / scale fails.
Such matrices come from exporters that write column-major matrices transposed.

## Example
```usda
def Xform "Projective"
{
    matrix4d xformOp:transform = ((1, 0, 0, 0.5), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))
    uniform token[] xformOpOrder = ["xformOp:transform"]
}
```
Use instead: a matrix whose translation is in the last row:
```usda
    matrix4d xformOp:transform = ((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0.5, 0, 0, 1))
```

## Fix
Re-export, or transpose the matrix if it was written column-major.  No automatic fix:
which intent was meant cannot be told from the file.

## Fix safety
No fix is offered.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from usd_xform.check import samples
from usd_xform.check.rules import CheckContext, FindingBatch, Rule, Severity, register


def check(ctx: CheckContext) -> Iterator[FindingBatch]:
    for rows in samples.matrix_rows(ctx):
        hits = np.flatnonzero(rows.finite & rows.projective)
        sites = [rows.site(i, "projective") for i in hits.tolist()]
        columns = rows.matrices[hits, :, 3].tolist()
        yield RULE.batch_at(ctx, sites, "{} is projective: last column {} is not (0, 0, 0, 1)",
                            ([rows.label(site) for site in sites], [tuple(c) for c in columns]),
                            data={"last_column": columns})


RULE = register(
    Rule(
        code="XF007",
        slug="projective-matrix",
        severity=Severity.ERROR,
        summary="A transform matrix whose last column is not (0, 0, 0, 1)",
        doc=__doc__,
        check=check,
    )
)
