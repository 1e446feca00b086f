"""PointInstancer arrays of different lengths at some time.

## What it does
Flags a PointInstancer whose per-instance arrays do not all have one entry per
instance (`protoIndices` sets the count) at some time: `positions` of another length
(empty included), or a non-empty `orientations` / `orientationsf` (the one usd-core
uses), `scales`, `ids`, `velocities`, `accelerations` or `angularVelocities` of
another length.  One finding per instancer, at the first time with a mismatch (the
default value first); the message names the arrays, their lengths and the time,
`attr` the first wrong array, `data.lengths` every array's length then,
`data.times` every time with a mismatch (`null` for the default value).

## Why is this bad?
usd-core does not refuse such an instancer consistently: with short `positions` it
computes no instance at all (the instances vanish), with short `scales` or
orientations it reads past the end of the array and places instances with garbage
(measured with usd-core 26.11: zero matrices, values of 1e41).  Other renderers
clamp, skip or crash, so the scene looks different in every tool.

## Example
```usda
def PointInstancer "Trees"
{
    int[] protoIndices = [0, 0, 0]
    point3f[] positions = [(0, 0, 0), (5, 0, 0), (10, 0, 0)]
    float3[] scales = [(1, 1, 1), (1, 1, 1)]
    rel prototypes = </Trees/Tree>
}
```
Use instead: one scale per instance (or no `scales` at all).

## Fix
Re-export the instancer so that every array has one entry per instance at every
time sample.  No automatic fix: the missing entries cannot be told.

## Fix safety
No fix is offered.
"""

from __future__ import annotations

from collections.abc import Iterator

from usd_xform.check.instances import instance_checks
from usd_xform.check.rules import CheckContext, Finding, Rule, Severity, register


def _at(time: float | None) -> str:
    return "the default value" if time is None else f"time {time:g}"


def check(ctx: CheckContext) -> Iterator[Finding]:
    by_instancer: dict[str, list] = {}
    for mismatch in instance_checks(ctx).mismatches:
        by_instancer.setdefault(mismatch.instancer.path, []).append(mismatch)
    for path, found in by_instancer.items():
        first = found[0]
        wrong = ", ".join(f"{name} has {first.lengths[name]:,}" for name in first.wrong)
        more = f" (and at {len(found) - 1} more time(s))" if len(found) > 1 else ""
        yield RULE.finding(
            ctx, path,
            f"instancer arrays differ in length at {_at(first.time)}: protoIndices has {first.count:,} "
            f"entries, {wrong}{more}",
            time=first.time, attr=first.wrong[0],
            data={"lengths": first.lengths, "expected": first.count, "wrong": first.wrong,
                  "times": [m.time for m in found]},
        )


RULE = register(
    Rule(
        code="XF017",
        slug="instancer-array-mismatch",
        severity=Severity.ERROR,
        summary="PointInstancer arrays of different lengths at some time",
        doc=__doc__,
        check=check,
    )
)
