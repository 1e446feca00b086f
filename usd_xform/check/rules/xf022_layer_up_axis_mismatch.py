"""A reference, payload, sublayer or value clip with another up axis than the layer stack that brings it in.

## What it does
Compares the `upAxis` of the root layer of every arc's target with the one of the
layer stack that introduced the arc (USD's fallback, `Y`, where a side does not author
it: a fallback on one side and an authored value on the other counts, and the message
says which value was not authored):

* a reference or payload whose prim does not carry the corrective: its composed local
  transform, with what the referenced asset authors on its own root taken out, must map
  the target's up axis onto the introducing stack's up axis (within 1e-6,
  `usd_xform.xmath.UNITS_TOLERANCE`); any rotation about that axis, and any
  translation, is placement and allowed.  Nested arcs are judged against the layer
  stack that introduced them, at the stage prim they compose to;
* a sublayer with another up axis than its layer stack's root layer (prim `/` for the
  stage's own sublayers);
* a value clip layer with another up axis than the layer stack that authors the clips.

Findings of the same arc on several native instances are one finding on the first;
`data` carries both sides' values, the arc, the corrective (`corrective`,
`corrective_matrix`) and the prim's local (`matrix`), as for `layer-units-mismatch`.

## Why is this bad?
Composition never reorients across arcs: a Z-up asset referenced into a Y-up shot lies
on its back, and a Y-up one in a Z-up shot stands on its nose.

## Example
```usda
#usda 1.0
(
    upAxis = "Y"
)
def Xform "Robot" (
    references = @./robot_z_up.usda@
)
{
}
```
where `robot_z_up.usda` authors `upAxis = "Z"`.

## Fix
Author the corrective as the innermost op of the arc's prim, after its placement:
`xformOp:rotateX:unitsResolve` = -90 for a Z-up asset in a Y-up stage, 90 for the
reverse (Omniverse's Metrics Assembler's name).  `usd-xform check --fix --unsafe-fixes`
does it, together with the units corrective when both differ.

## Fix safety
Unsafe: it changes what the scene looks like, on purpose, and the metadata itself
could be the wrong side.  No automatic fix for sublayers, value clips and arcs inside
instanceable assets.
"""

from __future__ import annotations

from collections.abc import Iterator

from usd_xform.check.rules import CheckContext, Finding, FixSafety, Rule, Severity, register
from usd_xform.check.units import correct_arc, mismatch_findings


def check(ctx: CheckContext) -> Iterator[Finding]:
    return mismatch_findings(RULE, ctx, units=False)


RULE = register(
    Rule(
        code="XF022",
        slug="layer-up-axis-mismatch",
        severity=Severity.ERROR,
        summary="A reference, payload, sublayer or value clip with another up axis than the layer stack that brings it in",
        doc=__doc__,
        check=check,
        fix=FixSafety.UNSAFE,
        fix_title="author the up-axis corrective (xformOp:rotateX:unitsResolve) as the innermost op of the arc's prim",
        apply_fix=correct_arc,
    )
)
