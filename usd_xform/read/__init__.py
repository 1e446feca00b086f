"""USD -> numpy: op stacks, local and world matrices per time, UsdSkel skeletons,
PointInstancer arrays and skinning binds.

The only layer besides ``edits`` that reads USD; everything downstream works on the
arrays it returns.  Conventions: :mod:`usd_xform.conventions` (row vectors,
``world = local @ parent_world``).
"""

from __future__ import annotations

from usd_xform.read.binds import GEOM_BIND_TRANSFORM, GeomBinds, read_geom_binds
from usd_xform.read.instancers import InstancerData, InstancerSample, read_instancers
from usd_xform.read.composition import (
    LayerCause,
    LayerDependency,
    UnresolvedLayer,
    asset_identifier,
    layer_causes,
    layer_dependencies,
    unresolved_layers,
)
from usd_xform.read.file_formats import PLUGIN_FORMATS, FormatPlugin, missing_plugin
from usd_xform.read.opening import USD_SUFFIXES, captured_diagnostics, composition_errors, open_stage
from usd_xform.read.opstack import (
    ISSUE_KINDS,
    OP_TYPES,
    OpInfo,
    OpStack,
    StackIssue,
    evaluate_stack,
    iter_op_matrices,
    op_value,
    read_op_stack,
    read_op_stacks,
)
from usd_xform.read.skeletons import AnimationData, ArrayIssue, SkeletonData, read_skeletons
from usd_xform.read.xforms import OpValue, OpValues, StageXforms, read_stage

__all__ = [
    # constants
    "GEOM_BIND_TRANSFORM",
    "ISSUE_KINDS",
    "OP_TYPES",
    "USD_SUFFIXES",
    # opening
    "captured_diagnostics",
    "composition_errors",
    "open_stage",
    # composition that failed
    "FormatPlugin",
    "LayerCause",
    "LayerDependency",
    "PLUGIN_FORMATS",
    "UnresolvedLayer",
    "asset_identifier",
    "layer_causes",
    "layer_dependencies",
    "missing_plugin",
    "unresolved_layers",
    # op stacks
    "OpInfo",
    "OpStack",
    "StackIssue",
    "evaluate_stack",
    "iter_op_matrices",
    "op_value",
    "read_op_stack",
    "read_op_stacks",
    # a whole stage
    "OpValue",
    "OpValues",
    "StageXforms",
    "read_stage",
    # UsdSkel
    "AnimationData",
    "ArrayIssue",
    "SkeletonData",
    "read_skeletons",
    # point instancers, skinning binds
    "GeomBinds",
    "InstancerData",
    "InstancerSample",
    "read_geom_binds",
    "read_instancers",
]
