"""USD -> numpy: op stacks, local and world matrices per time, UsdSkel skeletons.

The only layer besides ``edits`` that reads USD; everything downstream works on the
arrays it returns.  Conventions: :mod:`usd_xform.conventions` (row vectors,
``world = local @ parent_world``).
"""

from __future__ import annotations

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
)
from usd_xform.read.skeletons import AnimationData, SkeletonData, read_skeletons
from usd_xform.read.xforms import OpValue, OpValues, StageXforms, read_stage

__all__ = [
    "ISSUE_KINDS",
    "OP_TYPES",
    "AnimationData",
    "USD_SUFFIXES",
    "OpInfo",
    "OpStack",
    "OpValue",
    "OpValues",
    "SkeletonData",
    "StackIssue",
    "StageXforms",
    "captured_diagnostics",
    "composition_errors",
    "evaluate_stack",
    "iter_op_matrices",
    "op_value",
    "open_stage",
    "read_op_stack",
    "read_skeletons",
    "read_stage",
]
