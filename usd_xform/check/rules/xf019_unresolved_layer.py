"""Sublayer, reference, payload or value clip whose asset did not resolve or did not open.

## What it does
Reports every composition arc whose layer composition could not use: a sublayer, a
reference or a payload (payloads are loaded for the check) whose file does not exist
or does not resolve, or exists but is not a layer usd-core can read; and every
value-clip asset (`assetPaths`, the files a `templateAssetPath` expands to, a template
that matches no file, `manifestAssetPath`) in the same state.

Where it is reported:

* `prim`: the prim with the arc (for a clip, the prim with the `clips` metadata).  For a
  sublayer of the stage's own layers, `/`: every prim lacks its opinions.  For a
  sublayer of a referenced asset, each prim that references (or has as payload) that
  asset.
* `layer`: the layer that authors the arc (for a sublayer, the layer that lists it).
* `data`: `arc` (`sublayer`, `reference`, `payload`, `clip`, `clip manifest`,
  `clip template`), `asset_path` as written, `identifier` (the asset anchored at the
  authoring layer, as composition resolves it), `resolved` (false: no file was found;
  true: a file was found but did not open), `reason`, and `prims_below`: the prims
  composed below `prim` (for `/`, every prim of the stage).  Those were checked
  without the asset's opinions; the prims and values the asset would have brought could
  not be checked at all, and there is no knowing how many there are: the prim's whole
  subtree, as the asset would have composed it, is unchecked.

## Why is this bad?
usd-core opens such a stage without an error and composes it as if the asset were
empty: a reference whose file is missing leaves its prim empty, and a check of that
stage finds nothing wrong with transforms it never saw.  A broken publish (an asset
folder not synced, an upload sent without the layers it references) would pass a
gate that reports only what it read.

## Example
```usda
def Xform "Set" (
    references = @./set_dressing.usda@
)
{
}
```
with no `set_dressing.usda` beside the layer.

## Fix
Make the asset available where the arc resolves it (relative paths are anchored at
the authoring layer), or correct the asset path.  With the service, upload the layer
with its dependencies (send a usdz package, or use a path under the asset roots).

## Fix safety
No fix is offered.
"""

from __future__ import annotations

from collections.abc import Iterator

from usd_xform.check.rules import CheckContext, Finding, Rule, Severity, register
from usd_xform.read import unresolved_layers


def _prims(count: int) -> str:
    return f"{count} prim{'' if count == 1 else 's'}"


def _where(prim: str, count: int) -> str:
    if prim == "/":
        return f"every prim was checked without it ({_prims(count)})"
    return f"{prim} and its whole subtree were checked without it ({_prims(count)} composed below it)"


def check(ctx: CheckContext) -> Iterator[Finding]:
    root = ctx.stage.GetRootLayer().identifier
    for u in unresolved_layers(ctx.stage, jobs=ctx.xforms.jobs, clip_prims=ctx.xforms.clip_prims):
        outcome = f"did not {'open' if u.resolved else 'resolve'} ({u.why})"
        source = "" if u.layer == root else f" of {u.layer}" if u.kind == "sublayer" else f" (authored in {u.layer})"
        finding = RULE.finding(
            ctx,
            u.prim,
            f"{u.kind} @{u.asset_path}@{source} {outcome}: {_where(u.prim, u.prims_below)}",
            data={"arc": u.kind, "asset_path": u.asset_path, "identifier": u.identifier, "introduced_by": u.layer,
                  "resolved": u.resolved, "reason": u.why, "prims_below": u.prims_below},
        )
        finding.layer = u.layer
        yield finding


RULE = register(
    Rule(
        code="XF019",
        slug="unresolved-layer",
        severity=Severity.ERROR,
        summary="A sublayer, reference, payload or value clip whose asset did not resolve or did not open",
        doc=__doc__,
        check=check,
    )
)
