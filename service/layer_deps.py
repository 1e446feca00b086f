"""Vet the layers an input would make usd-core open, before anything composes it.

Runs in a worker.  Starting from the input's root layer, every layer-format asset
path it authors (sublayers, references, payloads, value-clip assets, as listed by
``UsdUtils.ExtractExternalReferences``, value-clip templates included) is resolved
the way composition resolves it (:func:`usd_xform.read.layer_dependencies`: ``Ar``
``CreateIdentifier`` anchored at the authoring layer, then ``Resolve``); a dependency inside the allowed roots is walked in turn, one outside
is recorded and never opened.  Only ``Sdf`` layers are opened here, never a stage,
so no file outside is read (expanding a clip template lists its directory, wherever
that is, but opens nothing).  Non-layer assets (textures, ...) are not opened by
composition and are not vetted.  A layer-format asset-valued attribute or metadatum
(``asset a = @x.usda@``) is not opened by composition either, but is vetted like a
reference (``ExtractExternalReferences`` lists it among them), deliberately: a layer
beyond the roots is refused wherever an asset path of the input names it.  Value clips
count wherever a prim spec authors them, variants included; the legacy clip keys
(``clipAssetPaths``, ...) are not composed by usd-core and are not vetted.  A
dependency inside the roots that does not exist (a relative layer an upload did not
include) is not refused here: the check reports it (rule ``unresolved-layer``), the
other operations compose without it.

Cost: reading the input's layer, which the stage then reuses, and one
``ExtractExternalReferences`` per layer, which reads every prim's metadata and every
property's fields (0.7 s on 100k Xforms).  No cheaper screen is put in front of it:
``Sdf.Layer.GetCompositionAssetDependencies`` (0.2 s) lists no value clips, and a walk
of the prim specs from Python to find them (variants included) costs more than
``ExtractExternalReferences`` itself (0.9 s: ``Sdf.Layer.Traverse`` calls back for every
spec, properties included).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass

from pxr import Ar, Sdf, Tf

from service.sandbox import is_inside
from usd_xform.errors import UsdXformError
from usd_xform.read import captured_diagnostics, layer_dependencies


@dataclass(frozen=True)
class RefusedDependency:
    """An asset path that resolves outside the allowed roots (not opened)."""

    layer: str  #: the layer that authors it
    kind: str  #: sublayer, reference or payload (value clips count as references)
    asset_path: str  #: as authored


class DependenciesRefused(UsdXformError):
    """The input depends on layers outside its upload or the asset roots."""

    http_status = 403

    def __init__(self, message: str, refused: list[RefusedDependency]) -> None:
        super().__init__(message)
        self.details = {"not_opened": [asdict(r) for r in refused]}


def find_outside_dependencies(path: str, roots: Sequence[str]) -> tuple[list[RefusedDependency], list[Sdf.Layer]]:
    """Walk ``path``'s layer dependencies; return those outside ``roots`` and the layers opened.

    Keep the returned layers alive while composing the stage: usd-core then reuses
    them instead of reading the files again.  A layer that fails to open is skipped
    here (opening the stage reports it).
    """
    refused: list[RefusedDependency] = []
    opened: list[Sdf.Layer] = []
    seen = {os.path.realpath(path)}
    pending = [path]
    while pending:
        layer_path = pending.pop()
        try:
            with captured_diagnostics():
                layer = Sdf.Layer.FindOrOpen(layer_path)
            dependencies = layer_dependencies(layer) if layer is not None else []
        except Tf.ErrorException:
            continue
        if layer is None:
            continue
        opened.append(layer)
        for dependency in dependencies:
            resolved = dependency.resolved or dependency.identifier
            outer = Ar.SplitPackageRelativePathOuter(Sdf.Layer.SplitIdentifier(resolved)[0])[0]
            if not os.path.isabs(outer):
                continue  # unresolvable search path: composition cannot open it either
            if not is_inside(outer, roots):
                refused.append(RefusedDependency(layer.identifier, dependency.kind, dependency.asset_path))
            elif resolved not in seen:
                seen.add(resolved)
                pending.append(resolved)
    return refused, opened


def vet_dependencies(path: str, roots: Sequence[str], label: str) -> list[Sdf.Layer]:
    """Raise :class:`DependenciesRefused` when ``path`` depends on layers outside ``roots``.

    ``label`` names the input in the message (the upload's file name).  Returns the
    opened layers (see :func:`find_outside_dependencies`).
    """
    refused, opened = find_outside_dependencies(path, roots)
    if refused:
        shown = ", ".join(f"{r.kind} @{r.asset_path}@" for r in refused[:5])
        more = f" and {len(refused) - 5} more" if len(refused) > 5 else ""
        raise DependenciesRefused(
            f"{label}: {len(refused)} dependencies resolve outside the allowed roots and were not opened: {shown}{more}",
            refused,
        )
    return opened
