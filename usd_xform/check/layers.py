"""What ``unresolved-layer`` (XF019) and ``unavailable-file-format`` (XF024) share: the
file's failed arcs folded into causes (:func:`usd_xform.read.layer_causes`, computed
once per check) and the words and data that say where a cause left prims uncomposed.

One finding per cause, not per arc: a missing animation layer referenced by 548 prims
is one problem.  ``data.prims`` counts the prims whose arcs name it (instance proxies
included, so an arc inside an instanced asset counts once per instance),
``data.prim_paths`` lists the first :data:`usd_xform.read.composition.SHOWN_PRIMS`,
``data.introduced_by`` the layers that author the arcs, ``data.prims_below`` the prims
composed below them without the asset.
"""

from __future__ import annotations

from typing import Any

from usd_xform.check.rules import CheckContext
from usd_xform.read import LayerCause, layer_causes, unresolved_layers


def file_causes(ctx: CheckContext) -> list[LayerCause]:
    """The causes of ``ctx``'s file, by first prim (computed once per context)."""

    def compute(ctx: CheckContext) -> list[LayerCause]:
        return layer_causes(unresolved_layers(ctx.stage, jobs=ctx.xforms.jobs, clip_prims=ctx.xforms.clip_prims))

    return ctx.shared("layer_causes", compute)


def _count(n: int, what: str) -> str:
    return f"{n:,} {what}{'' if n == 1 else 's'}"


def where_text(cause: LayerCause) -> str:
    """Which prims were checked without the cause's assets, and how many were below them."""
    first, n = cause.first.prim, len(cause.prims)
    if first == "/":
        return f"every prim was checked without it ({_count(cause.prims_below, 'prim')})"
    if n == 1:
        return f"{first} and its whole subtree were checked without it ({_count(cause.prims_below, 'prim')} composed below it)"
    return (f"{first} and {_count(n - 1, 'more prim')} that name it were checked without it, with their subtrees "
            f"({_count(cause.prims_below, 'prim')} composed below them)")


def source_text(cause: LayerCause, root: str) -> str:
    """Where the arcs are authored, when not (only) in the checked file's root layer."""
    layer, more = cause.first.layer, len(cause.layers) - 1
    if layer == root and not more:
        return ""
    others = f" and {_count(more, 'more layer')}" if more else ""
    return f" of {layer}{others}" if cause.first.kind == "sublayer" else f" (authored in {layer}{others})"


def cause_data(cause: LayerCause) -> dict[str, Any]:
    """The data both rules report for a cause (each adds its own keys)."""
    return {"arc": cause.first.kind, "arcs": cause.kinds, "asset_path": cause.first.asset_path,
            "introduced_by": cause.layers, "prims": len(cause.prims), "prim_paths": cause.prim_paths,
            "prims_below": cause.prims_below}
