"""Euler rotation samples that jump by more than 180 degrees.

## What it does
Flags every pair of adjacent time samples of a rotate op (`rotateX/Y/Z` and the six
`rotateABC`) in which some angle changes by more than 180 degrees: a 360-degree wrap
or a flip to the other euler solution.  The finding is at the later sample;
`data` holds both times, both values and the largest change.

## Why is this bad?
Interpolation between the two samples spins the object the long way round (motion
blur smears, the in-between frames are wrong) although each sample on its own is
right.  It comes from converting matrices or quaternions to euler per frame without
an euler filter.

## Example
```usda
def Xform "Spin"
{
    float3 xformOp:rotateXYZ.timeSamples = {1: (0, 0, 170), 2: (0, 0, -170)}
    uniform token[] xformOpOrder = ["xformOp:rotateXYZ"]
}
```
Use instead:
```usda
    float3 xformOp:rotateXYZ.timeSamples = {1: (0, 0, 170), 2: (0, 0, 190)}
```

## Fix
With `--fix --unsafe-fixes`: the op's samples are replaced by the equivalent angles
closest to the previous sample (an euler filter, as Maya's): every sample keeps its
rotation.

## Fix safety
Unsafe: the rotation at every sample is kept, but the interpolated frames between
samples change (that is the point of the fix).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from usd_xform.check import fixes, stacks
from usd_xform.check.rules import CheckContext, FindingBatch, FixSafety, Rule, Severity, register

#: Largest change between adjacent samples before it counts as a discontinuity (degrees).
JUMP_DEG = 180.0


def check(ctx: CheckContext) -> Iterator[FindingBatch]:
    prims, attrs, jumps, before, after, previous_times, times = [], [], [], [], [], [], []
    for track in stacks.rotate_tracks(ctx):
        jump = np.abs(np.diff(track.values, axis=0)).max(axis=-1)
        at = np.flatnonzero(jump > JUMP_DEG)
        prims += [track.prim] * len(at)
        attrs += [track.attr] * len(at)
        jumps += jump[at].tolist()
        before += track.values[at].tolist()
        after += track.values[at + 1].tolist()
        previous_times += track.times[at].tolist()
        times += track.times[at + 1].tolist()
    yield RULE.batch(
        ctx, prims, "{} jumps by {:.4g} deg between samples {:g} and {:g}", (attrs, jumps, previous_times, times),
        time=np.array(times, dtype=np.float64), attr=attrs,
        data={"jump": jumps, "previous_time": previous_times, "previous": before, "value": after},
    )


RULE = register(
    Rule(
        code="XF014",
        slug="euler-discontinuity",
        severity=Severity.WARNING,
        summary="A rotate op whose adjacent time samples jump by more than 180 degrees",
        doc=__doc__,
        check=check,
        fix=FixSafety.UNSAFE,
        fix_title="Apply an euler filter to the rotate op's samples",
        apply_fix=fixes.unroll_rotate,
    )
)
