"""xformOpOrder names an op that is not authored.

## What it does
Flags every entry of a prim's `xformOpOrder` that names an `xformOp:` attribute the
prim does not have (or that has no value).  `data.token` is the entry.

## Why is this bad?
usd-core warns and skips the entry when it computes the transform, so the asset
renders without that op, while other tools (and people reading the file) assume it
is there; an edit meant for that op is silently lost.  It usually results from a
layer that deleted or renamed an op without updating the order.

## Example
```usda
def Xform "Dangling"
{
    double3 xformOp:translate = (1, 2, 3)
    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ"]
}
```
Use instead:
```usda
    uniform token[] xformOpOrder = ["xformOp:translate"]
```

## Fix
With `--fix`: the dangling entries are removed from `xformOpOrder`.

## Fix safety
Safe: usd-core already ignores the entry, so the evaluated transform does not change.
"""

from __future__ import annotations

from collections.abc import Iterator

from usd_xform.check import fixes, stacks
from usd_xform.check.rules import CheckContext, Finding, FixSafety, Rule, Severity, register


def check(ctx: CheckContext) -> Iterator[Finding]:
    return stacks.stack_issue_findings(ctx, RULE, "missing-op")


RULE = register(
    Rule(
        code="XF008",
        slug="op-order-missing-op",
        severity=Severity.ERROR,
        summary="xformOpOrder names an op attribute that is not authored",
        doc=__doc__,
        check=check,
        fix=FixSafety.SAFE,
        fix_title="Remove the dangling entry from xformOpOrder",
        apply_fix=fixes.drop_op_order_entry,
    )
)
