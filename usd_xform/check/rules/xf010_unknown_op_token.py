"""xformOpOrder entry that is not an xformOp name.

## What it does
Flags every `xformOpOrder` entry that is neither `!resetXformStack!` nor a valid op
name (`xformOp:<opType>[:<suffix>]`, optionally prefixed with `!invert!`), for example
`!resetXformStack!xformOp:transform` or a misspelled op type.

## Why is this bad?
usd-core drops the whole op stack (or the entry) without a warning, so the prim
renders at identity in USD while other readers may interpret the token differently.

## Example
```usda
def Xform "Unknown"
{
    matrix4d xformOp:transform = ((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (5, 0, 0, 1))
    uniform token[] xformOpOrder = ["!resetXformStack!xformOp:transform"]
}
```
Use instead:
```usda
    uniform token[] xformOpOrder = ["!resetXformStack!", "xformOp:transform"]
```

## Fix
Correct the token.  No automatic fix: the intended op cannot be told.

## Fix safety
No fix is offered.
"""

from __future__ import annotations

from collections.abc import Iterator

from usd_xform.check import stacks
from usd_xform.check.rules import CheckContext, Finding, Rule, Severity, register


def check(ctx: CheckContext) -> Iterator[Finding]:
    return stacks.stack_issue_findings(ctx, RULE, "unknown-op-token")


RULE = register(
    Rule(
        code="XF010",
        slug="unknown-op-token",
        severity=Severity.ERROR,
        summary="An xformOpOrder entry that is not a valid op name",
        doc=__doc__,
        check=check,
    )
)
