"""Linear units and up axis of the layer stacks a stage composes.

USD keeps ``metersPerUnit`` and ``upAxis`` on the root layer of a layer stack and
never reconciles them across composition: an arc to a layer stack in other units
brings its content in at the wrong size, one with another up axis lying on its side,
unless the prim with the arc carries a corrective.  :func:`read_metrics` reads, in
one pass:

* the metrics of the stage (its root layer; USD's fallbacks 0.01 and ``Y`` when
  unauthored, :class:`LayerMetrics` says which values were authored);
* every reference and payload arc to another layer stack: the prim index nodes of a
  prim that are not due to an ancestor are its arcs; a nested arc (an asset's own
  reference, composed into the stage) is judged against the layer stack that
  introduced it (the node's parent), not against the stage.  The prims that may have
  arcs are found from the specs (:func:`_arc_specs`: one walk of each layer's prim
  specs, a few microseconds per spec, against some 9 us per composed prim for a
  traversal asking each prim ``HasAuthoredReferences`` / ``HasAuthoredPayloads``: on the
  benchmark's 21,000-prim shot 26 ms against 186 ms; a referenced asset's layers are
  walked once however often it is referenced): the root layer
  stack's arc specs are stage prims, an arc target's arc specs below its target path are
  mapped to the stage below the arc's prim, and so on down.  A layer that authors
  inherits or specializes (whose arcs compose away from their specs) makes it the
  traversal of every prim (instance proxies included), as ``traverse=True`` does;
* every sublayer of the stage's own layer stack (``/``) and of each arc's target layer
  stack, against that stack's root layer;
* the layers of the value clips of the prims ``clip_prims`` lists, against the layer
  stack whose layer authors the ``clips`` metadata.

Per arc it keeps what the check and the fix need (:class:`MetricsArc`); the arc
prim's composed local and the target's own root local are read only for the arcs
whose metrics differ (:meth:`StageMetrics.locals`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from pxr import Pcp, Sdf, Usd, UsdGeom

from usd_xform.read.opening import captured_diagnostics

__all__ = ["ARC_KINDS", "FALLBACK_METERS_PER_UNIT", "FALLBACK_UP_AXIS", "LayerMetrics", "MetricsArc", "StageMetrics",
           "layer_metrics", "read_metrics"]

#: USD's fallbacks for unauthored metrics (``UsdGeom.GetFallbackUpAxis``, the schema's ``metersPerUnit``).
FALLBACK_METERS_PER_UNIT = 0.01
FALLBACK_UP_AXIS = "Y"

#: Kinds of :class:`MetricsArc`.
ARC_KINDS = ("reference", "payload", "sublayer", "clip")

_ARC_TYPES = {Pcp.ArcTypeReference: "reference", Pcp.ArcTypePayload: "payload"}


@dataclass(frozen=True)
class LayerMetrics:
    """A layer's ``metersPerUnit`` and ``upAxis`` as authored on its pseudo-root
    (None: not authored).  :attr:`meters_per_unit` / :attr:`up_axis` are what
    composition uses (the fallback where unauthored; NaN / the text when unusable)."""

    layer: str
    authored_meters_per_unit: Any = None
    authored_up_axis: Any = None

    @cached_property
    def meters_per_unit(self) -> float:
        value = self.authored_meters_per_unit
        if value is None:
            return FALLBACK_METERS_PER_UNIT
        try:
            return float(value)
        except (TypeError, ValueError):
            return math.nan

    @property
    def up_axis(self) -> str:
        return FALLBACK_UP_AXIS if self.authored_up_axis is None else str(self.authored_up_axis)

    @cached_property
    def valid(self) -> bool:
        return not self.problems()

    def problems(self) -> list[str]:
        """What is invalid about the authored values (empty: nothing)."""
        found = []
        mpu = self.meters_per_unit
        if not (math.isfinite(mpu) and mpu > 0):
            found.append(f"metersPerUnit {self.authored_meters_per_unit!r} is not a finite number > 0")
        if self.up_axis not in ("Y", "Z"):
            found.append(f"upAxis {self.authored_up_axis!r} is neither \"Y\" nor \"Z\"")
        return found

    def describe_units(self) -> str:
        """``1 m/unit`` or ``0.01 m/unit (not authored: USD's fallback)``."""
        note = " (not authored: USD's fallback)" if self.authored_meters_per_unit is None else ""
        return f"{self.meters_per_unit:g} m/unit{note}"

    def describe_up(self) -> str:
        note = " (not authored: USD's fallback)" if self.authored_up_axis is None else ""
        return f"{self.up_axis}-up{note}"


def layer_metrics(layer: Sdf.Layer) -> LayerMetrics:
    """The metrics ``layer`` authors (one ``GetInfo`` each on its pseudo-root)."""
    root = layer.pseudoRoot
    mpu = root.GetInfo("metersPerUnit") if root.HasInfo("metersPerUnit") else None
    up = root.GetInfo("upAxis") if root.HasInfo("upAxis") else None
    return LayerMetrics(layer.identifier, mpu, up)


@dataclass(frozen=True)
class MetricsArc:
    """One arc from a layer stack (``introducing``) to another (``target``).

    Attributes
    ----------
    kind : str
        One of :data:`ARC_KINDS`.
    prim : str
        The stage prim with the arc (a nested arc: the stage prim it composes to);
        ``/`` for a sublayer of the stage's own layer stack; for a sublayer of an
        arc's target, the prim with that arc.
    layer : str
        The layer that authors the arc (the sublayer's parent layer; the layer with
        the ``clips`` metadata).
    target, introducing : LayerMetrics
        The root layer of the target layer stack (a sublayer, a clip: that layer) and
        of the layer stack that introduced the arc.
    target_path : str
        The prim path in the target (references, payloads; else empty).
    instance, proxy : bool
        Whether ``prim`` is a native instance, or an instance proxy (an arc inside an
        instanceable asset, which only the asset can change).
    asset_ops : bool
        Whether the target's layer stacks author an ``xformOpOrder`` on the target prim
        (its own root transform, taken out when judging the arc).
    """

    kind: str
    prim: str
    layer: str
    target: LayerMetrics
    introducing: LayerMetrics
    target_path: str = ""
    instance: bool = False
    proxy: bool = False
    asset_ops: bool = False

    @property
    def factor(self) -> float:
        """The scale that brings the target to the introducing stack's units."""
        return self.target.meters_per_unit / self.introducing.meters_per_unit

    @property
    def units_differ(self) -> bool:
        return abs(self.factor - 1.0) > 1e-12

    @property
    def up_differs(self) -> bool:
        return self.target.up_axis != self.introducing.up_axis

    @property
    def prim_arc(self) -> bool:
        """A reference or payload (a prim can hold its corrective)."""
        return self.kind in ("reference", "payload")


@dataclass
class StageMetrics:
    """What :func:`read_metrics` found: ``stage`` (the root layer's metrics), ``arcs``
    (every reference and payload to another layer stack, every sublayer and clip
    layer, in stage order), ``layers`` (the metrics of every layer met, by identifier)."""

    stage: LayerMetrics
    arcs: list[MetricsArc] = field(default_factory=list)
    layers: dict[str, LayerMetrics] = field(default_factory=dict)
    _usd: Any = None
    _roots: dict = field(default_factory=dict)

    def locals(self, arcs: list[MetricsArc], xforms=None) -> tuple[np.ndarray, np.ndarray]:
        """``(local, asset)``: the arc prims' composed locals (A, 4, 4) at the earliest
        authored time, and each target's own root local in its own stage (identity unless
        :attr:`MetricsArc.asset_ops`; read from a stage of the target masked to that prim,
        once per target).  With ``xforms`` (the check's
        :class:`usd_xform.read.StageXforms`), the locals of its prims without samples are
        its default-time rows; the others are read by ``UsdGeom.XformCache``."""
        stage = self._usd
        local = np.tile(np.eye(4), (len(arcs), 1, 1))
        known = np.full(len(arcs), -1, dtype=np.int64)
        if xforms is not None and len(xforms):
            animated = set(xforms.animated.tolist())
            for i, arc in enumerate(arcs):
                try:
                    row = xforms.index(arc.prim)
                except KeyError:
                    continue
                if row not in animated:
                    known[i] = row
            found = np.flatnonzero(known >= 0)
            local[found] = xforms.local_of(known[found], None)
        cache = UsdGeom.XformCache(Usd.TimeCode.EarliestTime())
        for i in np.flatnonzero(known < 0).tolist():
            prim = stage.GetPrimAtPath(arcs[i].prim)
            if prim and prim.IsA(UsdGeom.Xformable):
                local[i] = np.array(cache.GetLocalTransformation(prim)[0])
        asset = np.tile(np.eye(4), (len(arcs), 1, 1))
        for i, arc in enumerate(arcs):
            if arc.asset_ops:
                asset[i] = self.asset_root(arc.target.layer, arc.target_path)
        return local, asset

    def asset_root(self, layer: str, path: str) -> np.ndarray:
        """The local (4, 4) of ``path`` in the stage of root layer ``layer`` (identity
        when it is not Xformable), cached."""
        key = (layer, path)
        if key not in self._roots:
            self._roots[key] = asset_root_local(layer, path)
        return self._roots[key]


def asset_root_local(layer: str, path: str) -> np.ndarray:
    """The local (4, 4) at the earliest authored time of ``path`` on a stage of root layer
    ``layer`` masked to that prim (its payloads unloaded), identity when not Xformable."""
    with captured_diagnostics():
        root = Sdf.Layer.FindOrOpen(layer)
        stage = Usd.Stage.OpenMasked(root, Usd.StagePopulationMask([Sdf.Path(path)]), Usd.Stage.LoadNone)
    prim = stage.GetPrimAtPath(path)
    if not prim or not prim.IsA(UsdGeom.Xformable):
        return np.eye(4)
    return np.array(UsdGeom.Xformable(prim).GetLocalTransformation(Usd.TimeCode.EarliestTime()))


class _Reader:
    """One pass of :func:`read_metrics` (the layers' metrics cached by identifier)."""

    def __init__(self, stage: Usd.Stage) -> None:
        self.stage = stage
        self.layers: dict[str, LayerMetrics] = {}
        self.arcs: list[MetricsArc] = []
        self._stacks: dict[str, list[tuple[Sdf.Layer, Sdf.Layer]]] = {}
        self._specs: dict[str, list[Sdf.Path] | None] = {}
        self._stack_paths: dict[str, list[Sdf.Path] | None] = {}
        self._introducing: dict[tuple, str] = {}  # (stack root, path, kind) -> the layer authoring the arc
        self._ops: dict[tuple, bool] = {}  # (target stack root, path) -> whether it authors xformOpOrder

    def metrics(self, layer: Sdf.Layer) -> LayerMetrics:
        found = self.layers.get(layer.identifier)
        if found is None:
            found = self.layers[layer.identifier] = layer_metrics(layer)
        return found

    def sublayers(self, stack: Pcp.LayerStack) -> list[tuple[Sdf.Layer, Sdf.Layer]]:
        """``(sublayer, the layer listing it)`` of a layer stack's root layer tree (the
        session layer's tree left out), cached per stack."""
        key = stack.identifier.rootLayer.identifier
        if key not in self._stacks:
            found = []
            pending = [stack.layerTree]
            while pending:
                tree = pending.pop()
                found += [(child.layer, tree.layer) for child in tree.childTrees]
                pending += reversed(tree.childTrees)
            self._stacks[key] = found
        return self._stacks[key]

    def add_sublayers(self, stack: Pcp.LayerStack, prim: str, **where: Any) -> None:
        root = self.metrics(stack.identifier.rootLayer)
        for sublayer, parent in self.sublayers(stack):
            self.arcs.append(MetricsArc("sublayer", prim, parent.identifier, self.metrics(sublayer), root, **where))

    def stack_arc_paths(self, stack: Pcp.LayerStack) -> list[Sdf.Path] | None:
        """The prim paths (variant selections stripped) where a layer of ``stack`` authors
        references or payloads; None when one authors inherits or specializes (cached)."""
        stack_key = stack.identifier.rootLayer.identifier
        if stack_key not in self._stack_paths:
            self._stack_paths[stack_key] = self._arc_paths(stack)
        return self._stack_paths[stack_key]

    def _arc_paths(self, stack: Pcp.LayerStack) -> list[Sdf.Path] | None:
        found: set[Sdf.Path] = set()
        for layer in stack.layers:
            key = layer.identifier
            if key not in self._specs:
                self._specs[key] = _arc_specs(layer)
            paths = self._specs[key]
            if paths is None:
                return None
            found.update(paths)
        return sorted(found)

    def add_prim(self, prim: Usd.Prim, seen_targets: set) -> list[tuple[Pcp.LayerStack, Sdf.Path]]:
        """The prim's arcs (kept in :attr:`arcs`); returns each arc's target stack and path."""
        targets = []
        path = str(prim.GetPath())
        instance, proxy = prim.IsInstance(), prim.IsInstanceProxy()
        pending = list(reversed(prim.GetPrimIndex().rootNode.children))
        while pending:  # strongest first
            node = pending.pop()
            pending += reversed(node.children)
            kind = _ARC_TYPES.get(node.arcType)
            if kind is None or node.IsDueToAncestor():
                continue
            parent = node.parent
            target_stack, intro_stack = node.layerStack, parent.layerStack
            target_id, intro_id = target_stack.identifier, intro_stack.identifier
            if target_id == intro_id:
                continue  # an internal reference: the same metrics
            target_root, intro_root = target_id.rootLayer, intro_id.rootLayer
            node_path, parent_path = node.path, parent.path
            intro_key = (intro_root.identifier, parent_path, kind)
            if intro_key not in self._introducing:
                self._introducing[intro_key] = _introducing_layer(parent, kind)
            ops_key = (target_root.identifier, node_path)
            if ops_key not in self._ops:
                self._ops[ops_key] = _authors_ops(node)
            self.arcs.append(MetricsArc(
                kind, path, self._introducing[intro_key], self.metrics(target_root), self.metrics(intro_root),
                str(node_path), instance, proxy, self._ops[ops_key]))
            targets.append((target_stack, node_path))
            key = (target_root.identifier, path)
            if key not in seen_targets:
                seen_targets.add(key)
                self.add_sublayers(target_stack, path, instance=instance, proxy=proxy)
        return targets

    def add_clips(self, prim: Usd.Prim) -> None:
        api = Usd.ClipsAPI(prim)
        path = str(prim.GetPath())
        for clip_set in sorted(api.GetClips()):
            authoring = _clip_layer_stack(prim, clip_set)
            if authoring is None:
                continue
            layer, stack = authoring
            root = self.metrics(stack.identifier.rootLayer)
            for asset in api.ComputeClipAssetPaths(clip_set):
                clip = Sdf.Layer.Find(asset.resolvedPath) if asset.resolvedPath else None
                if clip is not None:
                    self.arcs.append(MetricsArc("clip", path, layer.identifier, self.metrics(clip), root,
                                                proxy=prim.IsInstanceProxy()))


def _introducing_layer(parent: Pcp.NodeRef, kind: str) -> str:
    """The strongest layer of ``parent``'s layer stack whose spec at its path authors
    ``kind`` arcs (the stack's root layer if none is found)."""
    for layer in parent.layerStack.layers:
        spec = layer.GetPrimAtPath(parent.path)
        if spec and (spec.hasReferences if kind == "reference" else spec.hasPayloads):
            return layer.identifier
    return parent.layerStack.identifier.rootLayer.identifier


def _authors_ops(node: Pcp.NodeRef) -> bool:
    """Whether a layer of ``node``'s subtree authors ``xformOpOrder`` at its node's path."""
    pending = [node]
    while pending:
        current = pending.pop()
        pending += current.children
        if current.path.ContainsPrimVariantSelection():
            continue
        prop = current.path.AppendProperty(UsdGeom.Tokens.xformOpOrder)
        if any(layer.GetPropertyAtPath(prop) for layer in current.layerStack.layers):
            return True
    return False


def _clip_layer_stack(prim: Usd.Prim, clip_set: str) -> tuple[Sdf.Layer, Pcp.LayerStack] | None:
    """The layer with the strongest ``clips`` opinion on ``clip_set`` and the layer stack
    of the prim index node it belongs to."""
    pending = [prim.GetPrimIndex().rootNode]
    while pending:
        node = pending.pop(0)
        pending += node.children
        for layer in node.layerStack.layers:
            spec = layer.GetPrimAtPath(node.path)
            clips = spec.GetInfo("clips") if spec and spec.HasInfo("clips") else None
            if clips and clip_set in clips:
                return layer, node.layerStack
    return None


def _arc_specs(layer: Sdf.Layer) -> list[Sdf.Path] | None:
    """The prim paths (variant selections stripped) of ``layer``'s specs that author
    references or payloads; None when a spec authors inherits or specializes."""
    found: list[Sdf.Path] = []
    composed_elsewhere = []

    def visit(path: Sdf.Path) -> None:
        if composed_elsewhere or not (path.IsPrimPath() or path.IsPrimVariantSelectionPath()):
            return
        spec = layer.GetPrimAtPath(path)
        if not spec:  # e.g. a variant set's own path
            return
        if spec.hasReferences or spec.hasPayloads:
            found.append(path.StripAllVariantSelections())
        if spec.HasInfo("inheritPaths") or spec.HasInfo("specializes"):
            composed_elsewhere.append(path)

    layer.Traverse(Sdf.Path.absoluteRootPath, visit)
    return None if composed_elsewhere else found


def _prims_from_specs(stage: Usd.Stage, reader: _Reader, root_stack: Pcp.LayerStack, seen: set) -> bool:
    """Add the arcs of the prims the specs point at (see the module docstring); False
    (nothing added) when a layer authors inherits or specializes."""
    paths = reader.stack_arc_paths(root_stack)
    if paths is None:
        return False
    pending = list(reversed(paths))
    visited: set[Sdf.Path] = set()
    while pending:
        path = pending.pop()
        if path in visited:
            continue
        visited.add(path)
        prim = stage.GetPrimAtPath(path)
        if not prim or not prim.IsActive():
            continue
        for stack, target in reader.add_prim(prim, seen):
            below = reader.stack_arc_paths(stack)
            if below is None:
                del reader.arcs[:]
                return False
            pending += [p.ReplacePrefix(target, path) for p in reversed(below) if p.HasPrefix(target)]
    return True


def read_metrics(stage: Usd.Stage, clip_prims: list[Usd.Prim] | None = None, traverse: bool = False) -> StageMetrics:
    """The stage's metrics and every arc's (see the module docstring): the stage's
    sublayers first (prim ``/``), then per prim (sorted by path) its references and payloads
    (strongest first) followed by the sublayers of their targets, then the clips of
    ``clip_prims``.  ``traverse``: find the prims with arcs by asking every prim (what
    a stage whose layers author inherits or specializes gets anyway); the same arcs."""
    reader = _Reader(stage)
    root_stack = stage.GetPseudoRoot().GetPrimIndex().rootNode.layerStack
    stage_metrics = reader.metrics(stage.GetRootLayer())
    reader.add_sublayers(root_stack, "/")
    sublayers = list(reader.arcs)
    seen: set = set()
    if traverse or not _prims_from_specs(stage, reader, root_stack, seen):
        reader.arcs, seen = list(sublayers), set()
        for prim in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()):
            if prim.HasAuthoredReferences() or prim.HasAuthoredPayloads():
                reader.add_prim(prim, seen)
    prim_arcs = sorted(reader.arcs[len(sublayers):], key=lambda a: a.prim)
    reader.arcs = sublayers + prim_arcs
    for prim in clip_prims or ():
        reader.add_clips(prim)
    return StageMetrics(stage_metrics, reader.arcs, reader.layers, stage)
