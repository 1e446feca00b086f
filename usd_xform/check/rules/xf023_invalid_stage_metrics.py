"""A layer whose `upAxis` is neither Y nor Z, or whose `metersPerUnit` is not a finite number > 0.

## What it does
Reads the `upAxis` and `metersPerUnit` authored on the root layer of the stage, on its
sublayers, and on the root layer of every reference, payload and value clip target
(and their sublayers), and reports the values USD cannot use: an `upAxis` other than
`"Y"` or `"Z"` (`"X"`, `"y"`, `"invalid"`), a `metersPerUnit` that is zero, negative,
infinite, NaN or not a number.  The stage's own layers are reported at `/`, an arc's
target at the prim with the arc (one finding per layer, native instances grouped).
`data` has the layer, the values as authored and the problems.

## Why is this bad?
UsdGeom defines only Y-up and Z-up stages and a positive scale to metres: every tool
that reads such a stage guesses differently (usd-core's own validators and NVIDIA's
pass it), and the units and up-axis rules cannot compare it with anything.

## Example
```usda
#usda 1.0
(
    upAxis = "X"
    metersPerUnit = 0
)
```

## Fix
Author a valid value on the layer (`usd-xform units FILE --meters-per-unit M --up-axis
Y|Z` sets both and keeps every point in place), or remove it to get USD's fallbacks.

## Fix safety
No fix is offered: which value was meant cannot be known.
"""

from __future__ import annotations

from collections.abc import Iterator

from usd_xform.check.rules import CheckContext, Finding, Rule, Severity, register
from usd_xform.check.units import invalid_findings


def check(ctx: CheckContext) -> Iterator[Finding]:
    return invalid_findings(RULE, ctx)


RULE = register(
    Rule(
        code="XF023",
        slug="invalid-stage-metrics",
        severity=Severity.ERROR,
        summary="A layer whose upAxis is neither Y nor Z, or whose metersPerUnit is not a finite number > 0",
        doc=__doc__,
        check=check,
    )
)
