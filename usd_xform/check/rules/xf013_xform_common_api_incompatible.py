"""Op stack that UsdGeomXformCommonAPI cannot edit.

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

from pxr import UsdGeom

from usd_xform.check.rules import CheckContext, Finding, Rule, Severity, register
from usd_xform.read import captured_diagnostics


def _signature(stack) -> tuple:
    return (stack.reset, tuple((op.op_type, op.suffix, op.inverse) for op in stack.ops))


def check(ctx: CheckContext) -> Iterator[Finding]:
    # usd-core decides from the op stack alone, so ask it once per distinct stack shape.
    verdicts: dict[tuple, bool] = {}
    for path, stack in zip(ctx.xforms.paths, ctx.xforms.stacks):
        if not stack.ops:
            continue
        key = _signature(stack)
        if key not in verdicts:
            with captured_diagnostics():  # usd-core warns again about entries the reader reports
                verdicts[key] = bool(UsdGeom.XformCommonAPI(ctx.stage.GetPrimAtPath(path)))
        if not verdicts[key]:
            order = ", ".join(op.token for op in stack.ops)
            yield RULE.finding(
                ctx,
                path,
                f"op stack [{order}] is not compatible with UsdGeomXformCommonAPI",
                attr="xformOpOrder",
                data={"ops": [op.token for op in stack.ops]},
            )


RULE = register(
    Rule(
        code="XF013",
        slug="xform-common-api-incompatible",
        severity=Severity.INFO,
        summary="An op stack that UsdGeomXformCommonAPI cannot read or edit",
        doc=__doc__,
        check=check,
    )
)
