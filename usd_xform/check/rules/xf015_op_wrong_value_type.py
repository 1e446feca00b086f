"""xformOpOrder entry whose attribute has a type its op cannot use.

## What it does
Flags every `xformOpOrder` entry whose attribute exists but holds a value type that
does not fit the op type: a scalar `float xformOp:translate`, a `double3
xformOp:rotateX`, a `matrix4d xformOp:orient`, ...

## Why is this bad?
usd-core evaluates such an op as identity (with a warning at best), so the prim
sits somewhere other than where the author and other readers put it.

## Example
```usda
def Xform "Scalar"
{
    float xformOp:translate = 5
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
```
Use instead:
```usda
    double3 xformOp:translate = (5, 0, 0)
```

## Fix
Re-author the attribute with the op's value type.  No automatic fix: which components
were meant cannot be told.

## Fix safety
No fix is offered.
"""

from __future__ import annotations

from collections.abc import Iterator

from usd_xform.check import stacks
from usd_xform.check.rules import CheckContext, Finding, Rule, Severity, register


def check(ctx: CheckContext) -> Iterator[Finding]:
    return stacks.stack_issue_findings(ctx, RULE, "wrong-value-type")


RULE = register(
    Rule(
        code="XF015",
        slug="op-wrong-value-type",
        severity=Severity.ERROR,
        summary="An xformOpOrder entry whose attribute holds a type its op cannot use",
        doc=__doc__,
        check=check,
    )
)
