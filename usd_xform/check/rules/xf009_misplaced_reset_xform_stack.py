"""`!resetXformStack!` that is not the first entry of xformOpOrder.

## What it does
Flags every `xformOpOrder` holding `!resetXformStack!` anywhere but first.

## Why is this bad?
The reset is only meaningful first.  usd-core still honours it, and silently drops
every op listed before it, so the authored ops before the reset have no effect (the
prim also stops inheriting its parent's transform).  Other implementations reject
the stack or ignore the reset.

## Example
```usda
def Xform "Misplaced"
{
    matrix4d xformOp:transform = ((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (5, 0, 0, 1))
    uniform token[] xformOpOrder = ["xformOp:transform", "!resetXformStack!"]
}
```
Use instead:
```usda
    uniform token[] xformOpOrder = ["!resetXformStack!", "xformOp:transform"]
```

## Fix
Move `!resetXformStack!` first if the ops before it are wanted, or remove those ops.
No automatic fix: both readings change the look in some tool.

## Fix safety
No fix is offered.
"""

from __future__ import annotations

from collections.abc import Iterator

from usd_xform.check import stacks
from usd_xform.check.rules import CheckContext, Finding, Rule, Severity, register


def check(ctx: CheckContext) -> Iterator[Finding]:
    return stacks.stack_issue_findings(ctx, RULE, "misplaced-reset")


RULE = register(
    Rule(
        code="XF009",
        slug="misplaced-reset-xform-stack",
        severity=Severity.ERROR,
        summary="!resetXformStack! is not the first xformOpOrder entry",
        doc=__doc__,
        check=check,
    )
)
