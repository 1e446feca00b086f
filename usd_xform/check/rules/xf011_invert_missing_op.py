"""`!invert!` of an op that is not authored.

## What it does
Flags every `!invert!xformOp:...` entry of `xformOpOrder` whose op attribute does not
exist or has no value.

## Why is this bad?
Inverse ops come in pairs with their forward op (pivots: `translate:pivot` and
`!invert!translate:pivot`).  When the attribute is missing usd-core skips the entry,
so the pivot compensation silently disappears, and tools that set the pivot later
create an attribute that suddenly takes effect.

## Example
```usda
def Xform "Pivot"
{
    double3 xformOp:translate = (1, 0, 0)
    uniform token[] xformOpOrder = ["xformOp:translate", "!invert!xformOp:translate:pivot"]
}
```
Use instead: author `xformOp:translate:pivot` (and its forward entry), or remove the
inverse entry.

## Fix
Author the missing pivot, or remove the entry.  No automatic fix.

## Fix safety
No fix is offered.
"""

from __future__ import annotations

from collections.abc import Iterator

from usd_xform.check import stacks
from usd_xform.check.rules import CheckContext, Finding, Rule, Severity, register


def check(ctx: CheckContext) -> Iterator[Finding]:
    return stacks.stack_issue_findings(ctx, RULE, "invert-missing-op")


RULE = register(
    Rule(
        code="XF011",
        slug="invert-missing-op",
        severity=Severity.ERROR,
        summary="!invert! names an op attribute that is not authored",
        doc=__doc__,
        check=check,
    )
)
