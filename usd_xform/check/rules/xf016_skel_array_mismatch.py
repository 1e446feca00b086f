"""Skeleton or SkelAnimation array that does not fit its joints.

## What it does
Flags a Skeleton whose `bindTransforms` or `restTransforms` has another length than
its `joints` (for example 10 million bind transforms for 2 joints), a SkelAnimation
whose `translations`, `rotations` or `scales` has another length than its `joints`
(at the default value or at any time sample), and any of these arrays, or `joints`
itself, authored with another value type than the schema's (`matrix4d[]`,
`float3[]`, `quatf[]`, `half3[]`, `token[]`).  Findings carry `attr` and, for time
samples, the first `time` that has the problem.

## Why is this bad?
usd-core refuses the whole array: a skeleton with mismatched bind transforms is not
skinned at all, and an animation with a short or wrong-typed array at some time
leaves the skeleton in its rest pose there, silently.  Other readers index past the
end or read garbage, so the same asset looks different in every tool.

## Example
```usda
def Skeleton "Skel"
{
    uniform token[] joints = ["Hips", "Hips/Spine"]
    uniform matrix4d[] bindTransforms = [((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))]
}
```
Use instead:
```usda
    uniform matrix4d[] bindTransforms = [((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1)),
                                         ((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 1, 0, 1))]
```

## Fix
Re-export the skeleton so that every array has one entry per joint, of the schema's
value type.  No automatic fix: the missing entries cannot be told.

## Fix safety
No fix is offered.
"""

from __future__ import annotations

from collections.abc import Iterator

from usd_xform.check.rules import CheckContext, Finding, Rule, Severity, register


def check(ctx: CheckContext) -> Iterator[Finding]:
    seen = set()  # an animation bound to several skeletons is reported once
    for skel in ctx.skeletons:
        for issue in skel.array_issues + (skel.animation.array_issues if skel.animation else []):
            if issue.message in seen:
                continue
            seen.add(issue.message)
            yield RULE.finding(ctx, issue.prim, issue.message[len(issue.prim) + 2:], time=issue.time,
                               data={"kind": issue.kind, **issue.data}, attr=issue.attr)


RULE = register(
    Rule(
        code="XF016",
        slug="skel-array-mismatch",
        severity=Severity.ERROR,
        summary="A Skeleton or SkelAnimation array whose length or value type does not fit its joints",
        doc=__doc__,
        check=check,
    )
)
