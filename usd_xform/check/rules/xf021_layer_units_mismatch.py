"""A reference, payload, sublayer or value clip in other linear units than the layer stack that brings it in.

## What it does
Compares the `metersPerUnit` of the root layer of every arc's target with the one of
the layer stack that introduced the arc (USD's fallback, 0.01, where a side does not
author it: a fallback on one side and an authored value on the other counts, and the
message says which value was not authored):

* a reference or payload whose prim does not carry the corrective: its composed local
  transform, with what the referenced asset authors on its own root taken out, must
  scale by `target_mpu / introducing_mpu`, uniformly, within a relative 1e-6
  (`usd_xform.xmath.UNITS_TOLERANCE`); rotations about the up axis and translations are
  placement and allowed.  A nested arc (an asset's own reference, composed into the
  stage) is judged against the layer stack that introduced it, at the stage prim it
  composes to, with the layer that authored the arc;
* a sublayer in other units than its layer stack's root layer (prim `/` for the
  stage's own sublayers; no prim can hold a corrective for it);
* a value clip layer in other units than the layer stack that authors the clips.

Instanceable references are checked like any other; findings of the same arc on
several native instances are one finding on the first (`data.instances`,
`data.instance_paths`, `data.arc_prims`).  `data` carries both sides' values (and whether
each was authored), the arc, the layer that authored it, the factor
(`target_mpu / introducing_mpu`) and the corrective that would fix it (`corrective`: op
name to value; `corrective_matrix`), and the prim's local (`matrix`; the HTML report
draws the asset's axes before and after the corrective).

## Why is this bad?
USD keeps linear units per layer stack and never reconciles them across composition;
OpenUSD's docs make it the assembler's job to apply a corrective.  Without one, a
centimetre character referenced into a metre set comes in 100 times too big, and
every measurement, physics property and light falloff in the shot is off.

## Example
```usda
#usda 1.0
(
    metersPerUnit = 0.01
)
def Xform "Set" (
    references = @./chair_in_metres.usda@
)
{
}
```
where `chair_in_metres.usda` authors `metersPerUnit = 1`.

## Fix
Author the corrective as the innermost ops of the arc's prim, after its placement:
`xformOp:scale:unitsResolve` = (100, 100, 100) here (the name Omniverse's Metrics
Assembler uses).  `usd-xform check --fix --unsafe-fixes` does it; a nested arc gets an
override in the output layer.  A sublayer or a value clip has no prim to hold a
corrective: convert the layer (`usd-xform units LAYER --meters-per-unit M ...`).

## Fix safety
Unsafe: it changes what the scene looks like, on purpose, and the metadata itself
could be the wrong side (an asset authored in centimetres but labelled metres).
Correctives the prim already has (`:unitsResolve`, `:upAxisCorrection`) are replaced.
There is no automatic fix for sublayers, value clips, arcs inside instanceable
assets (only the asset can change them) and prims whose placement is sheared.
"""

from __future__ import annotations

from collections.abc import Iterator

from usd_xform.check.rules import CheckContext, Finding, FixSafety, Rule, Severity, register
from usd_xform.check.units import correct_arc, mismatch_findings


def check(ctx: CheckContext) -> Iterator[Finding]:
    return mismatch_findings(RULE, ctx, units=True)


RULE = register(
    Rule(
        code="XF021",
        slug="layer-units-mismatch",
        severity=Severity.ERROR,
        summary="A reference, payload, sublayer or value clip in other linear units than the layer stack that brings it in",
        doc=__doc__,
        check=check,
        fix=FixSafety.UNSAFE,
        fix_title="author the units corrective (xformOp:scale:unitsResolve) as the innermost op of the arc's prim",
        apply_fix=correct_arc,
    )
)
