"""Non-finite values: NaN or Inf in an op value or joint transform.

## What it does
Flags every prim whose op stack yields a NaN or infinite local matrix (a NaN or Inf in
any op value: translate, rotate angles, orient quaternion, scale, matrix), at the
default value and every authored time sample, and every joint whose bind / rest
transform or SkelAnimation translation, rotation or scale holds one, every skinned
prim whose `primvars:skel:geomBindTransform` does, and every PointInstancer instance
with one in its `positions`, `orientations` / `orientationsf` or `scales` entry (at
the times that array is authored; `attr` names the array, `instance` the index; at
most `--max-instance-findings` listed per array, one more finding counts the rest).

## Why is this bad?
One NaN propagates to every descendant's world transform and to bounds, and renderers
and physics engines either drop the prim, crash, or produce black frames.  usd-core
evaluates such stacks without complaint.

## Example
```usda
def Xform "Broken"
{
    double3 xformOp:translate = (0, nan, 0)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
```

## Fix
Re-export the asset from its source, or author finite values.  No automatic fix.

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
        sites = [rows.site(i, "non-finite") for i in np.flatnonzero(~rows.finite).tolist()]
        yield RULE.batch_at(ctx, sites, "{} has NaN or Inf values", ([rows.label(site) for site in sites],))
    for hits in instance_checks(ctx).of("non-finite"):
        yield from instance_findings(RULE, ctx, hits, lambda _, attr=hits.attr: f"instance {attr} entry has NaN or Inf values")


RULE = register(
    Rule(
        code="XF005",
        slug="non-finite",
        severity=Severity.ERROR,
        summary="NaN or Inf in an op value, joint transform, geom bind transform or instancer array",
        doc=__doc__,
        check=check,
    )
)
