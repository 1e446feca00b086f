"""PointInstancer protoIndices outside its prototypes, or a prototype that does not exist.

## What it does
Flags every PointInstancer instance whose `protoIndices` entry is negative or not
less than the number of `prototypes` targets (at the default value and every time
sample of `protoIndices`; `instance` is the index, `data.value` the proto index,
`data.prototypes` the target count), and every `prototypes` target with no prim on
the stage (`attr` `prototypes`, `data.target` the path, `data.position` its position
in the relationship).  At most `--max-instance-findings` instances are listed per
instancer; one more finding counts the rest (`data.left_out`).

## Why is this bad?
An instance whose prototype does not exist is not drawn: usd-core computes its
transform and renderers silently drop it (or, in some, draw the wrong prototype by
clamping the index).  A missing prototype target usually means a reference or
payload that did not load, or a prototype renamed without updating the instancer:
every instance using it disappears.

## Example
```usda
def PointInstancer "Rocks"
{
    int[] protoIndices = [0, 1, 2]
    point3f[] positions = [(0, 0, 0), (1, 0, 0), (2, 0, 0)]
    rel prototypes = [</Rocks/Small>, </Rocks/Large>]
}
```
Use instead: indices `0` and `1` only, or a third prototype target.

## Fix
Add the missing prototype (or fix the target path), or re-export the indices.  No
automatic fix.

## Fix safety
No fix is offered.
"""

from __future__ import annotations

from collections.abc import Iterator

from usd_xform.check.instances import instance_checks, instance_findings
from usd_xform.check.rules import CheckContext, Finding, Rule, Severity, register


def check(ctx: CheckContext) -> Iterator[Finding]:
    for inst in ctx.instancers:
        for position in inst.missing_prototypes:
            target = inst.prototypes[position]
            yield RULE.finding(ctx, inst.path, f"prototypes target {target} does not exist on the stage",
                               attr="prototypes", data={"target": target, "position": position})
    for hits in instance_checks(ctx).of("proto-index"):
        count = hits.data["prototypes"]
        yield from instance_findings(
            RULE, ctx, hits,
            lambda index, count=count: f"protoIndices entry {int(index)} is outside the {count} prototypes "
                                       f"(valid: 0 to {count - 1})" if count else
                                       f"protoIndices entry {int(index)}, but the instancer has no prototypes",
        )


RULE = register(
    Rule(
        code="XF018",
        slug="instancer-proto-index",
        severity=Severity.ERROR,
        summary="A PointInstancer protoIndices entry outside its prototypes, or a prototype target that does not exist",
        doc=__doc__,
        check=check,
    )
)
