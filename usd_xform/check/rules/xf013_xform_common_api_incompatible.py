"""Op stack that UsdGeomXformCommonAPI cannot edit.

Off by default (the default selection leaves it out): a matrix or orient op is common
on real assets, and this finding is not a defect.  Run it with `--select XF013`,
`--extend-select XF013` or `--select ALL`.

## What it does
Reports every prim with an authored op stack that `UsdGeom.XformCommonAPI` rejects:
anything beyond `translate`, `translate:pivot`, one rotate op, `scale` and
`!invert!translate:pivot`, in that order (matrix ops, orient, several rotates,
Maya's rotate/scale pivot stacks).

## Why is this bad?
It is not wrong, but tools built on the common API (many DCC plug-ins, simple
importers, USD's own `usdview` manipulators) cannot read or edit such a transform
as translate / rotate / scale, and fall back to a matrix or refuse.

## Example
```usda
def Xform "Matrix"
{
    matrix4d xformOp:transform = ((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (1, 2, 3, 1))
    uniform token[] xformOpOrder = ["xformOp:transform"]
}
```
Use instead:
```usda
    double3 xformOp:translate = (1, 2, 3)
    uniform token[] xformOpOrder = ["xformOp:translate"]
```

## Fix
Re-author the prim with `usd-xform rewrite --ops common` (translate, pivot,
rotateXYZ, scale).  No automatic fix from `check`.

## Fix safety
No fix is offered.
"""

from __future__ import annotations

from collections.abc import Iterator

from usd_xform.check import stacks
from usd_xform.check.rules import CheckContext, FindingBatch, Rule, Severity, register
from usd_xform.report.columns import VERBATIM


def check(ctx: CheckContext) -> Iterator[FindingBatch]:
    paths = ctx.xforms.paths
    for group in stacks.stack_groups(ctx):
        # usd-core decides from the stack's shape alone: ask once per group
        if not group.stack.ops or group.common_api_compatible(ctx.stage):
            continue
        tokens = [op.token for op in group.stack.ops]
        message = f"op stack [{', '.join(tokens)}] is not compatible with UsdGeomXformCommonAPI"
        n = len(group.members)
        yield RULE.batch(ctx, [paths[i] for i in group.members], VERBATIM, ([message] * n,),
                         attr=["xformOpOrder"] * n, data={"ops": [tokens] * n})


RULE = register(
    Rule(
        code="XF013",
        slug="xform-common-api-incompatible",
        severity=Severity.INFO,
        summary="An op stack that UsdGeomXformCommonAPI cannot read or edit",
        doc=__doc__,
        check=check,
        default=False,
    )
)
