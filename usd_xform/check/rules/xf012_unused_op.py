"""An xformOp attribute that is not in xformOpOrder.

## What it does
Reports every `xformOp:` attribute with an authored value that `xformOpOrder` does not
list.  `attr` names it.

## Why is this bad?
It has no effect, yet people and tools reading the file take it for part of the
transform; edits to it are silently lost.  It often remains after an exporter or
a stronger layer re-authored the order.

## Example
```usda
def Xform "Leftover"
{
    double3 xformOp:translate = (1, 0, 0)
    float3 xformOp:scale = (2, 2, 2)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
```

## Fix
Add the op to `xformOpOrder` if it is meant to apply, else remove the attribute.
No automatic fix.

## Fix safety
No fix is offered.
"""

from __future__ import annotations

from collections.abc import Iterator

from usd_xform.check import stacks
from usd_xform.check.rules import CheckContext, Finding, Rule, Severity, register


def check(ctx: CheckContext) -> Iterator[Finding]:
    paths = ctx.xforms.paths
    for group in stacks.stack_groups(ctx):
        for name in group.stack.unused:
            for i in group.members:
                yield RULE.finding(ctx, paths[i], f"{name} is authored but not in xformOpOrder", attr=name)


RULE = register(
    Rule(
        code="XF012",
        slug="unused-op",
        severity=Severity.INFO,
        summary="An xformOp attribute that xformOpOrder does not list",
        doc=__doc__,
        check=check,
    )
)
