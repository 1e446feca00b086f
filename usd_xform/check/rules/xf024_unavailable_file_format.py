"""An existing asset of a format common USD builds read with a plugin that this usd-core lacks (MaterialX, Alembic).

## What it does
Reports, once per checked file and format, the sublayers, references, payloads and
value clips whose asset exists but is of a format this usd-core has no
`Sdf.FileFormat` plugin for (`Sdf.FileFormat.FindByExtension` finds none), among the
formats that common USD builds read through one:

| extension | format | plugin |
| --- | --- | --- |
| `.mtlx` | MaterialX | OpenUSD's usdMtlx |
| `.abc` | Alembic | OpenUSD's usdAbc |
| `.drc` | Draco | OpenUSD's usdDraco |
| `.gltf`, `.glb` | glTF | usdGltf (Adobe's USD file format plugins) |
| `.fbx` | FBX | usdFbx (Adobe's) |
| `.obj` | Wavefront OBJ | usdObj (Adobe's; OpenUSD's example plugin) |
| `.ply` | PLY | usdPly (Adobe's) |
| `.stl` | STL | usdStl (Adobe's) |
| `.sbsar` | Substance archive | usdSbsar (Adobe's) |

The usd-core wheel reads `usda`, `usdc`, `usd` and `usdz` only, so a MaterialX look or
an Alembic cache that a production build composes is, here, not composed at all.  A
format this build does read (a plugin found) is never reported here: such an asset that
fails to open is `unresolved-layer` (XF019), as is a missing file of any format
(`@./look.mtlx@` with no such file) and a file of a format no USD build composes as a
layer: OpenVDB `.vdb` is not listed, since USD names volumes in the `filePath`
attribute of an `OpenVDBAsset`, which no arc opens, and OpenUSD has no layer plugin for
it; nor are images or any other file an arc points at by mistake.

A value clip set with no `manifestAssetPath` is the exception: usd-core opens every clip
to make a manifest while it composes, and a clip it cannot read stops the stage from
opening at all, so the file is reported as unreadable, naming the clip (author the
manifest, as `usdstitchclips` does, and the clip is this rule's).

Where it is reported:

* `prim`: the first prim (sorted paths) whose arc names an asset of the format (`/` for
  a sublayer of the stage's own layers).
* `layer`: the layer that authors that arc.
* `data`: `format` (the extension), `format_name`, `plugin` (the plugin that would read
  it), `assets` (every asset of the format, anchored as composition resolves them),
  `asset_path` (the first prim's, as written), `prims` (how many prims' arcs name one;
  the text report says "(on N prims)"), `prim_paths` (the first 5, sorted),
  `introduced_by` (the layers that author the arcs), `arc` and `arcs` (the first
  prim's kind, every kind), `prims_below` (the prims composed below those prims, each
  once).

## Why is this bad?
What the asset holds (a MaterialX look's materials, an Alembic cache's transforms and
animation) is absent from the stage this check composed, so those prims and values
were not checked, and the prims whose arcs name it were checked without its opinions.
The asset itself may be fine: where the plugin exists it composes.  This is a warning,
not an error, and it is never silent: a clean report from a build that cannot read
part of the scene would be a false clean.

## Example
```usda
def Xform "Hero" (
    prepend references = @./looks/hero.mtlx@</MaterialX>
)
{
}
```
with `looks/hero.mtlx` present on disk, checked with the usd-core wheel.

## Fix
Check the file with a USD build that has the plugin (`usdchecker` or the NVIDIA
validator of that build, or usd-xform installed against it), or convert the asset to
a USD layer (`usdcat hero.mtlx -o hero.usda` with such a build) if the stage must
compose everywhere.

## Fix safety
No fix is offered.
"""

from __future__ import annotations

from collections.abc import Iterator

from usd_xform.check.layers import cause_data, file_causes, source_text, where_text
from usd_xform.check.rules import CheckContext, Finding, Rule, Severity, register


def _assets_text(cause) -> str:
    more = len(cause.assets) - 1
    return f"@{cause.first.asset_path}@" + (f" and {more} more .{cause.plugin.extension} asset{'s' if more > 1 else ''}"
                                             if more else "")


def check(ctx: CheckContext) -> Iterator[Finding]:
    root = ctx.stage.GetRootLayer().identifier
    for cause in file_causes(ctx):
        plugin = cause.plugin
        if plugin is None:
            continue  # unresolved-layer
        u = cause.first
        finding = RULE.finding(
            ctx,
            u.prim,
            f"{u.kind} {_assets_text(cause)}{source_text(cause, root)} was not composed: this usd-core has no "
            f"file-format plugin for .{plugin.extension} ({plugin.name}, read by {plugin.plugin}), so the "
            f"{plugin.holds} it brings are absent and unchecked; {where_text(cause)}",
            data={"format": plugin.extension, "format_name": plugin.name, "plugin": plugin.plugin,
                  "assets": cause.assets, **cause_data(cause)},
        )
        finding.layer = u.layer
        yield finding


RULE = register(
    Rule(
        code="XF024",
        slug="unavailable-file-format",
        severity=Severity.WARNING,
        summary="An existing asset whose format this usd-core has no file-format plugin for (MaterialX, Alembic, ...)",
        doc=__doc__,
        check=check,
        per_instance=True,  # one finding per format already, every instance counted in data.prims
    )
)
