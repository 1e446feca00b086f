"""Orient quaternion (or joint rotation) that is not unit length.

## What it does
Flags every `xformOp:orient` value (default and every authored time sample), and every
SkelAnimation `rotations` sample, whose quaternion length differs from 1 by more than
the quaternion tolerance, including the zero quaternion.  `data.length` is |q|.

## Why is this bad?
usd-core normalizes the quaternion when it evaluates the op, and evaluates the zero
quaternion as identity without a warning; other consumers (engines, shaders,
UsdSkel skinning in some renderers, hand-written importers) build the matrix
straight from the components and get a scaled, sheared or collapsed transform.
Interpolation between non-unit samples also differs between tools.

## Example
```usda
def Xform "Unnormalized"
{
    quatf xformOp:orient = (2, 0, 0, 0)
    uniform token[] xformOpOrder = ["xformOp:orient"]
}
```
Use instead:
```usda
    quatf xformOp:orient = (1, 0, 0, 0)
```

## Fix
With `--fix`: every sample of the orient op is normalized; a zero quaternion becomes
the identity (1, 0, 0, 0), which is what usd-core already evaluates it to.
SkelAnimation rotations are reported only.

## Fix safety
Safe: usd-core evaluates the normalized quaternion to the same matrix.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from usd_xform.check import fixes, samples
from usd_xform.check.rules import CheckContext, Finding, FixSafety, Rule, Severity, register


def check(ctx: CheckContext) -> Iterator[Finding]:
    tol = ctx.options.quaternion_tolerance
    for quats in samples.quaternion_rows(ctx):
        length = np.linalg.norm(quats.values, axis=-1)
        bad = np.isfinite(length) & (np.abs(length - 1.0) > tol)
        for i in np.flatnonzero(bad):
            q = [float(v) for v in quats.values[i]]
            zero = " (the zero quaternion: usd-core evaluates it as identity)" if length[i] == 0 else ""
            yield RULE.finding(
                ctx,
                message=f"{quats.what} has length {float(length[i]):.6g}, not 1{zero}",
                data={"length": float(length[i]), "quaternion": q},
                **quats.site(i),
            )


RULE = register(
    Rule(
        code="XF006",
        slug="non-unit-quaternion",
        severity=Severity.ERROR,
        summary="An orient op or joint rotation whose quaternion is not unit length (zero included)",
        doc=__doc__,
        check=check,
        fix=FixSafety.SAFE,
        fix_title="Normalize the orient op at every sample (zero becomes identity)",
        apply_fix=fixes.normalize_orient,
    )
)
