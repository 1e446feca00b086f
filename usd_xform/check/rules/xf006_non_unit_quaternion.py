"""Orient quaternion (or joint rotation) that is not unit length.

## What it does
Flags every `xformOp:orient` value (default and every authored time sample), every
SkelAnimation `rotations` sample, and every PointInstancer instance's `orientations`
(quath) or `orientationsf` (quatf) entry, whose quaternion length differs from 1 by
more than the quaternion tolerance, including the zero quaternion.  `data.length` is
|q| (`data.value` for an instance, whose finding has `instance` set).

The tolerance follows the precision the value is stored at: the larger of
`--quaternion-tolerance` (1e-4) and 4 units of roundoff of that precision, so that a
unit quaternion rounded to it is never flagged: **half** (`quath`, instancer
`orientations`) 4 * 2^-11 = 1.95e-3, **float** (`quatf`) 4 * 2^-24 = 2.4e-7, **double**
4 * 2^-53 (with the default, 1e-4 for float and double).  A quaternion 1% off unit
length, or zero, is always flagged.

## Why is this bad?
usd-core normalizes the quaternion when it evaluates the op, and evaluates the zero
quaternion as identity without a warning.  It does *not* normalize PointInstancer
orientations: `(0, 2, 0, 0)` places its instance with `diag(1, -7, -7)`; other consumers (engines, shaders,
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
SkelAnimation rotations and instancer orientations are reported only.  On an
instancer, at most `--max-instance-findings` (100) instances are listed per array;
one more finding counts the others (`data.left_out`).

## Fix safety
Safe: usd-core evaluates the normalized quaternion to the same matrix.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from usd_xform.check import fixes, samples
from usd_xform.check.instances import instance_checks, instance_findings
from usd_xform.check.precision import quaternion_tolerance
from usd_xform.check.rules import CheckContext, Finding, FindingBatch, FixSafety, Rule, Severity, register


def check(ctx: CheckContext) -> Iterator[FindingBatch | Finding]:
    for quats in samples.quaternion_rows(ctx):
        length = np.linalg.norm(quats.values, axis=-1)
        tol = np.array([quaternion_tolerance(ctx.options, p) for p in quats.precision.tolist()])
        hits = np.flatnonzero(np.isfinite(length) & (np.abs(length - 1.0) > tol))
        lengths = length[hits].tolist()
        zero = [" (the zero quaternion: usd-core evaluates it as identity)" if n == 0 else "" for n in lengths]
        yield RULE.batch_at(ctx, [quats.site(i) for i in hits.tolist()], "{} has length {:.6g}, not 1{}",
                            ([quats.what] * len(hits), lengths, zero),
                            data={"length": lengths, "quaternion": quats.values[hits].tolist()})
    for hits in instance_checks(ctx).of("non-unit"):
        yield from instance_findings(RULE, ctx, hits, lambda length: _instance_message(length, hits))


def _instance_message(length: float, hits) -> str:
    zero = " (the zero quaternion)" if length == 0 else ""
    return (f"instance orientation has length {length:.6g}, not 1{zero}: usd-core does not normalize it "
            f"({hits.data['precision']} tolerance {hits.data['tolerance']:.3g})")


RULE = register(
    Rule(
        code="XF006",
        slug="non-unit-quaternion",
        severity=Severity.ERROR,
        summary="An orient op, joint rotation or instancer orientation whose quaternion is not unit length (zero included)",
        doc=__doc__,
        check=check,
        fix=FixSafety.SAFE,
        fix_title="Normalize the orient op at every sample (zero becomes identity)",
        apply_fix=fixes.normalize_orient,
    )
)
