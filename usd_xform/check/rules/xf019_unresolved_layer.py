"""Sublayer, reference, payload or value clip whose asset did not resolve or did not open.

## What it does
Reports every composition arc whose layer composition could not use: a sublayer, a
reference or a payload (payloads are loaded for the check) whose file does not exist
or does not resolve, or exists but is not a layer usd-core can read; and every
value-clip asset (`assetPaths`, the files a `templateAssetPath` expands to, a template
that matches no file, `manifestAssetPath`) in the same state.

One finding per file, asset and reason, however many prims name the asset: a missing
animation layer that 548 prims reference is one finding "on 548 prims".  An asset that
exists in a format this usd-core has no plugin for, but common USD builds read
(MaterialX `.mtlx`, Alembic `.abc`, ...), is not this rule's: it is
`unavailable-file-format` (XF024).  A file of a format no USD build reads as a layer
(an image, a `.vdb` volume, a `.foo`) is.

Where it is reported:

* `prim`: the first prim (sorted paths) whose arc names the asset (for a clip, a prim
  with the `clips` metadata).  For a sublayer of the stage's own layers, `/`: every
  prim lacks its opinions.  For a sublayer of a referenced asset, the prims that
  reference (or have as payload) that asset name it.  An arc inside a native instance
  names it once per instance.
* `layer`: the layer that authors the first prim's arc (for a sublayer, the layer that
  lists it).
* `data`: `prims` (how many prims' arcs name the asset; the text report says "(on N
  prims)"), `prim_paths` (the first 5, sorted), `introduced_by` (every layer that
  authors such an arc), `arc` (the first prim's: `sublayer`, `reference`, `payload`,
  `clip`, `clip manifest`, `clip template`) and `arcs` (every kind), `asset_path` as
  the first prim's arc writes it, `identifier` (the asset anchored at the authoring
  layer, as composition resolves it), `resolved` (false: no file was found; true: a file
  was found but did not open), `reason`, and `prims_below`: the prims composed below
  those prims (each once; for `/`, every prim of the stage).  Those were checked
  without the asset's opinions; the prims and values the asset would have brought could
  not be checked at all, and there is no knowing how many there are: each prim's whole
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

from usd_xform.check.layers import cause_data, file_causes, source_text, where_text
from usd_xform.check.rules import CheckContext, Finding, Rule, Severity, register


def check(ctx: CheckContext) -> Iterator[Finding]:
    root = ctx.stage.GetRootLayer().identifier
    for cause in file_causes(ctx):
        if cause.plugin is not None:
            continue  # unavailable-file-format
        u = cause.first
        outcome = f"did not {'open' if u.resolved else 'resolve'} ({u.why})"
        finding = RULE.finding(
            ctx,
            u.prim,
            f"{u.kind} @{u.asset_path}@{source_text(cause, root)} {outcome}: {where_text(cause)}",
            data={**cause_data(cause), "identifier": u.identifier, "resolved": u.resolved, "reason": u.why},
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
        per_instance=True,  # one finding per asset already, every instance counted in data.prims
    )
)
