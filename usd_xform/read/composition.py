"""The layers a stage's composition asked for and did not get.

A stage whose sublayers, references, payloads or value clips point at files that do
not exist (or that usd-core cannot read) opens without an error: composition skips
them, and the prims they would bring are simply absent.  :func:`unresolved_layers`
lists every such asset, from three sources:

* ``Usd.Stage.GetCompositionErrors()``: ``ErrorInvalidSublayerPath`` (a sublayer) and
  ``ErrorInvalidAssetPath`` (a reference or payload; payloads count when loaded, and
  :func:`usd_xform.read.open_stage` loads them all).  Their text holds the asset's
  identifier and the layer and prim spec that introduced it; the asset path as
  written is found in that spec by resolving each of its arcs the way composition
  does (:func:`asset_identifier`).
* value clips, which composition opens silently: ``Usd.ClipsAPI`` on each prim with
  clip metadata (``assetPaths``, the clips a template expands to, a template that
  matches no file, ``manifestAssetPath``).  Every prim is asked whether it authors
  clips (one ``HasAuthoredMetadata`` each, split over ``jobs`` processes by
  :func:`usd_xform.read.forked.map_ranges`, or asked by :func:`usd_xform.read.read_stage`
  in its pass over the prims): cheaper than any walk of the layers
  (``UsdUtils.ExtractExternalReferences`` reads every attribute value of a layer).

An arc inside a native instance is one composition error for the prototype; it is
listed on that prim of every instance (nested instances included).  An asset that
exists in a format this usd-core has no plugin for, one that other USD builds read
(:mod:`usd_xform.read.file_formats`), carries its ``plugin``.

:func:`layer_causes` folds the arcs into causes: one per asset and reason, naming the
prims whose arcs name it; the assets of a format without its plugin are one cause per
format.

:func:`layer_dependencies` (the layer-format assets one layer authors, resolved) is
also what the service vets an input's dependencies with.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace

from pxr import Ar, Pcp, Sdf, Tf, Usd, UsdUtils

from usd_xform.read.file_formats import FormatPlugin, missing_plugin
from usd_xform.read.forked import map_ranges
from usd_xform.read.opening import captured_diagnostics, usd_error_reason

__all__ = ["LayerCause", "LayerDependency", "UnresolvedLayer", "asset_identifier", "layer_causes", "layer_dependencies",
           "unresolved_layers"]

#: Prim paths a :class:`LayerCause` lists (``prim_paths``), the first in sorted order.
SHOWN_PRIMS = 5

#: Arc kinds of :class:`UnresolvedLayer`.
ARC_KINDS = ("sublayer", "reference", "payload", "clip", "clip manifest", "clip template")

_ASSET_ERROR = re.compile(r"^Could not open asset @(?P<asset>.*?)@ for (?P<arc>reference|payload) introduced by "
                          r"@(?P<layer>.*?)@<(?P<path>[^>]*)>(?: -- (?P<why>.*?))?\s*\.?\s*$", re.S)
_SUBLAYER_ERROR = re.compile(r"^Could not load sublayer @(?P<asset>.*?)@ of layer @(?P<layer>.*?)@"
                             r"(?: -- (?P<why>.*?))?\s*;\s*skipping\.?\s*$", re.S)


@dataclass(frozen=True)
class LayerDependency:
    """One layer-format asset path a layer authors (``UsdUtils.ExtractExternalReferences``).

    ``kind`` is ``sublayer``, ``reference`` (value-clip assets are listed among the
    references) or ``payload``; ``identifier`` is the asset anchored at the layer,
    ``resolved`` what the resolver makes of it (empty when it does not resolve).
    """

    kind: str
    asset_path: str
    identifier: str
    resolved: str


@dataclass(frozen=True)
class UnresolvedLayer:
    """An asset composition asked for and did not get.

    Attributes
    ----------
    kind : str
        One of :data:`ARC_KINDS`.
    asset_path : str
        As written in ``layer``.
    identifier : str
        The asset anchored at ``layer`` (an absolute path for a relative asset path).
    layer : str
        Identifier of the layer that authors the arc (for a sublayer: the layer that
        lists it).
    prim : str
        The stage prim with the arc; ``/`` for a sublayer of the stage's own layer
        stack, whose opinions every prim lacks.  A sublayer of a referenced asset's
        layer stack gives one entry per prim that references (or has as payload) that
        asset, an arc inside a native instance one per instance.
    resolved : bool
        False: no file was found (did not resolve); True: a file was found that
        usd-core could not read as a layer (did not open).
    why : str
        One line: ``no such file`` or usd-core's reason.
    prims_below : int
        Prims composed below ``prim`` (instance proxies included; for ``/``, every
        prim of the stage): they were composed without the asset's opinions.  What
        the asset itself would have brought cannot be known.
    plugin : FormatPlugin or None
        For a file that exists in a format this usd-core has no plugin for, and that
        common USD builds read with one: that plugin (see
        :func:`usd_xform.read.file_formats.missing_plugin`).
    """

    kind: str
    asset_path: str
    identifier: str
    layer: str
    prim: str
    resolved: bool
    why: str
    prims_below: int = 0
    plugin: FormatPlugin | None = None


def asset_identifier(asset_path: str, layer: Sdf.Layer) -> tuple[str, str]:
    """``(identifier, resolved)`` of an asset path written in ``layer``, as composition
    computes them: ``Ar`` ``CreateIdentifier`` anchored at the layer, then ``Resolve``
    (``resolved`` is empty when it does not resolve)."""
    resolver = Ar.GetResolver()
    anchor = Ar.ResolvedPath(layer.resolvedPath) if layer.resolvedPath else None
    identifier = resolver.CreateIdentifier(asset_path, anchor) if anchor is not None else asset_path
    return identifier, str(resolver.Resolve(identifier))


def _is_layer_asset(asset_path: str) -> bool:
    extension = Ar.GetResolver().GetExtension(asset_path)
    return bool(extension) and Sdf.FileFormat.FindByExtension(extension) is not None


def layer_dependencies(layer: Sdf.Layer) -> list[LayerDependency]:
    """Every layer-format asset ``layer`` authors (sublayers, references, payloads,
    value-clip assets and the files clip templates expand to), resolved from it.
    Non-layer assets (textures, ...) are left out: composition does not open them."""
    with captured_diagnostics():  # e.g. a clip template's missing directory: a warning per layer
        sublayers, references, payloads = UsdUtils.ExtractExternalReferences(layer.identifier)
    return [
        LayerDependency(kind, asset, *asset_identifier(asset, layer))
        for kind, assets in (("sublayer", sublayers), ("reference", references), ("payload", payloads))
        for asset in assets
        if _is_layer_asset(asset)
    ]


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _as_written(layer: Sdf.Layer | None, path: str, kind: str, identifier: str) -> str:
    """The asset path of the ``kind`` arc on ``layer``'s spec at ``path`` (or of its
    sublayers, ``path`` None) whose identifier is ``identifier``; else ``identifier``."""
    if layer is None:
        return identifier
    if kind == "sublayer":
        written = list(layer.subLayerPaths)
    else:
        spec = layer.GetPrimAtPath(path)
        if not spec:
            return identifier
        op = spec.referenceList if kind == "reference" else spec.payloadList
        written = [item.assetPath for items in (op.explicitItems, op.prependedItems, op.appendedItems, op.addedItems)
                   for item in items]
    for asset in written:
        if asset and identifier in asset_identifier(asset, layer):
            return asset
    return identifier


def _failure(identifier: str, why: str | None) -> tuple[bool, str]:
    """``(resolved, why)`` of an asset composition could not use."""
    if why:
        return True, _one_line(why)
    if str(Ar.GetResolver().Resolve(identifier)):
        return True, "usd-core cannot read it as a layer"
    return False, "no such file"


def _introducing_prims(stage: Usd.Stage, layer_stack: Pcp.LayerStackIdentifier) -> list[str]:
    """Stage prims (instance proxies included) with a reference or payload arc of their
    own (not an ancestor's) to ``layer_stack``."""
    found = []
    for prim in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()):
        if not (prim.HasAuthoredReferences() or prim.HasAuthoredPayloads()):
            continue
        pending = list(prim.GetPrimIndex().rootNode.children)
        while pending:
            node = pending.pop()
            if node.layerStack.identifier == layer_stack and not node.IsDueToAncestor():
                found.append(str(prim.GetPath()))
                break
            pending += node.children
    return found


def _stage_paths(prim: Usd.Prim) -> list[str]:
    """Every stage path of ``prim``: its own, or for a prim of a prototype, its path
    below each instance of the prototype (instances inside prototypes expanded in turn)."""
    if not prim.IsInPrototype():
        return [str(prim.GetPath())]
    top = prim
    while not top.IsPrototype():
        top = top.GetParent()
    below = str(prim.GetPath())[len(str(top.GetPath())):]
    return [path + below for instance in top.GetInstances() for path in _stage_paths(instance)]


def _instance_copies(stage: Usd.Stage, path: str) -> list[str]:
    """``[path]``, or for an instance proxy (usd-core reports a prototype's arc once, on
    one of its instances) the same prim in every instance, sorted."""
    prim = stage.GetPrimAtPath(path)
    if not prim or not prim.IsInstanceProxy():
        return [path]
    return sorted(_stage_paths(prim.GetPrimInPrototype()))


def _composition_failures(stage: Usd.Stage) -> Iterator[UnresolvedLayer]:
    root_stack = stage.GetPseudoRoot().GetPrimIndex().rootNode.layerStack.identifier
    for error in stage.GetCompositionErrors():
        kind = type(error).__name__
        if kind not in ("ErrorInvalidAssetPath", "ErrorInvalidSublayerPath"):
            continue
        text = str(error).strip()
        match = (_ASSET_ERROR if kind == "ErrorInvalidAssetPath" else _SUBLAYER_ERROR).match(text)
        if match is None:
            continue
        identifier, layer_id = match["asset"], match["layer"]
        layer = Sdf.Layer.Find(layer_id)
        resolved, why = _failure(identifier, match["why"])
        if kind == "ErrorInvalidAssetPath":
            arc = match["arc"]
            written = _as_written(layer, match["path"], arc, identifier)
            for prim in _instance_copies(stage, str(error.rootSite.path)):
                yield UnresolvedLayer(arc, written, identifier, layer_id, prim, resolved, why)
            continue
        written = _as_written(layer, None, "sublayer", identifier)
        stack = error.rootSite.layerStack
        prims = ["/"] if stack == root_stack else _introducing_prims(stage, stack)
        for prim in prims:
            yield UnresolvedLayer("sublayer", written, identifier, layer_id, prim, resolved, why)


def _opens(resolved: str) -> str | None:
    """None when the layer at ``resolved`` opens, else why not (one line)."""
    try:
        with captured_diagnostics():
            layer = Sdf.Layer.FindOrOpen(resolved)
    except Tf.ErrorException as exc:
        return usd_error_reason(exc, resolved)
    return None if layer else "usd-core cannot read it as a layer"


def _clip_layer(prim: Usd.Prim, clip_set: str) -> str:
    """The layer with the strongest opinion on ``clip_set`` of the prim's clips."""
    for spec in prim.GetPrimStack():
        clips = spec.GetInfo("clips") if spec.HasInfo("clips") else None
        if clips and clip_set in clips:
            return spec.layer.identifier
    return prim.GetStage().GetRootLayer().identifier


def _clip_prims(stage: Usd.Stage, jobs: int) -> list[Usd.Prim]:
    """The prims (instance proxies included) that author value clips, in stage order."""
    prims = list(Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()))

    def authoring(start: int, stop: int) -> list[int]:
        return [i for i in range(start, stop) if prims[i].HasAuthoredMetadata("clips")]

    return [prims[i] for part in map_ranges(authoring, len(prims), jobs) for i in part]


def _clip_failures(prims: list[Usd.Prim]) -> Iterator[UnresolvedLayer]:
    for prim in prims:
        api = Usd.ClipsAPI(prim)
        path = str(prim.GetPath())
        for clip_set in sorted(api.GetClips()):
            layer_id = _clip_layer(prim, clip_set)
            anchor = Sdf.Layer.Find(layer_id)
            assets = [("clip", a) for a in api.ComputeClipAssetPaths(clip_set)]
            template = api.GetClipTemplateAssetPath(clip_set)
            if template and not assets:
                yield UnresolvedLayer("clip template", template, template, layer_id, path, False, "matches no file")
            manifest = api.GetClipManifestAssetPath(clip_set)
            if manifest.path:
                assets.append(("clip manifest", manifest))
            for kind, asset in assets:
                written = asset.authoredPath or asset.path
                if not asset.resolvedPath:
                    identifier = asset_identifier(written, anchor)[0] if anchor is not None else written
                    yield UnresolvedLayer(kind, written, identifier, layer_id, path, False, "no such file")
                    continue
                why = _opens(asset.resolvedPath)
                if why is not None:
                    yield UnresolvedLayer(kind, written, asset.resolvedPath, layer_id, path, True, why)


def unresolved_layers(stage: Usd.Stage, jobs: int = 1, clip_prims: list[Usd.Prim] | None = None) -> list[UnresolvedLayer]:
    """Every sublayer, reference, payload and value-clip asset of ``stage`` that did
    not resolve or did not open (see the module docstring), by prim then arc order;
    ``jobs`` processes look for the prims with clips, unless ``clip_prims`` lists them
    (in stage order; ``read_stage(clips=True)`` finds them while reading the prims)."""
    found = list(_composition_failures(stage))
    found += _clip_failures(_clip_prims(stage, jobs) if clip_prims is None else clip_prims)
    sizes = _subtree_sizes(stage, {u.prim for u in found})
    plugins = {u.identifier: missing_plugin(u.identifier) for u in found if u.resolved}
    return list(dict.fromkeys(replace(u, prims_below=sizes[u.prim], plugin=plugins.get(u.identifier)) for u in found))


def _subtree_sizes(stage: Usd.Stage, prims: Iterable[str]) -> dict[str, int]:
    """Per prim path, the prims composed below it (instance proxies included; ``/``:
    every prim of the stage; 0 for a path with no prim).  The copies of a prototype's
    prim in its instances have its size: counted once."""
    sizes, counted = {}, {}
    for path in prims:
        top = stage.GetPseudoRoot() if path == "/" else stage.GetPrimAtPath(path)
        if not top:
            sizes[path] = 0
            continue
        key = top.GetPrimInPrototype().GetPath() if top.IsInstanceProxy() else top.GetPath()
        if key not in counted:
            counted[key] = sum(1 for _ in Usd.PrimRange(top, Usd.TraverseInstanceProxies())) - 1
        sizes[path] = counted[key]
    return sizes


@dataclass(frozen=True)
class LayerCause:
    """The arcs of one file that failed for one cause: one asset that did not resolve or
    did not open, for one reason; or, for the assets whose format this usd-core has no
    plugin for (:attr:`plugin`), every asset of that format.

    Attributes
    ----------
    arcs : list of UnresolvedLayer
        The arcs, by prim (sorted paths, ``/`` first) then as found; ``arcs[0]`` is the
        first prim's and speaks for the cause (its kind, asset path as written,
        identifier, layer, reason).
    prims : list of str
        The distinct prims whose arcs name it, sorted.
    layers : list of str
        The distinct layers that author those arcs, in the order of :attr:`arcs`.
    kinds : list of str
        The distinct arc kinds (:data:`ARC_KINDS`), in the order of :attr:`arcs`.
    assets : list of str
        The distinct asset identifiers, in the order of :attr:`arcs` (one, unless
        :attr:`plugin`).
    prims_below : int
        Prims composed below the prims of :attr:`prims` that have none of them above
        (each counted once): composed without the assets' opinions.
    plugin : FormatPlugin or None
        The missing plugin of the assets' format.
    """

    arcs: list[UnresolvedLayer]
    prims: list[str]
    layers: list[str]
    kinds: list[str]
    assets: list[str]
    prims_below: int
    plugin: FormatPlugin | None

    @property
    def first(self) -> UnresolvedLayer:
        return self.arcs[0]

    @property
    def prim_paths(self) -> list[str]:
        """The first :data:`SHOWN_PRIMS` of :attr:`prims`."""
        return self.prims[:SHOWN_PRIMS]


def _top_prims(paths: list[str]) -> list[str]:
    """The ``paths`` none of whose ancestors is among them (``/`` is above all)."""
    if "/" in paths:
        return ["/"]
    known = set(paths)

    def has_ancestor(path: str) -> bool:
        while (path := path.rpartition("/")[0]):
            if path in known:
                return True
        return False

    return [path for path in paths if not has_ancestor(path)]


def layer_causes(found: Iterable[UnresolvedLayer]) -> list[LayerCause]:
    """``found`` (:func:`unresolved_layers`) folded into causes: one per asset
    identifier, ``resolved`` and reason; the assets with a missing plugin one per
    format.  Ordered by their first prim, then as found."""
    groups: dict[tuple, list[UnresolvedLayer]] = {}
    for u in found:
        key = ("plugin", u.plugin.extension) if u.plugin else ("asset", u.identifier, u.resolved, u.why)
        groups.setdefault(key, []).append(u)
    below = {u.prim: u.prims_below for arcs in groups.values() for u in arcs}
    causes = []
    for arcs in groups.values():
        arcs = sorted(arcs, key=lambda u: u.prim)  # stable: arcs of one prim as found
        prims = list(dict.fromkeys(u.prim for u in arcs))
        causes.append(LayerCause(
            arcs=arcs, prims=prims, layers=list(dict.fromkeys(u.layer for u in arcs)),
            kinds=list(dict.fromkeys(u.kind for u in arcs)), assets=list(dict.fromkeys(u.identifier for u in arcs)),
            prims_below=sum(below[p] for p in _top_prims(prims)), plugin=arcs[0].plugin,
        ))
    return sorted(causes, key=lambda c: c.first.prim)
