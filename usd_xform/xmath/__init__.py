"""Batched transform math in pure numpy (no pxr, no FastAPI).

Every function takes float64 arrays with any leading batch shape ``(...)`` and keeps
it: matrices ``(..., 4, 4)`` / ``(..., 3, 3)``, vectors ``(..., 3)``, quaternions
``(..., 4)`` as ``(w, x, y, z)``.  Conventions are USD's (:mod:`usd_xform.conventions`):
row vectors (``p' = p @ M``, translation in row 3), ``world = local @ parent_world``,
``rotateXYZ = Rx @ Ry @ Rz`` with angles packed ``(x, y, z)``, degrees by default.
Rotation orders are :class:`usd_xform.conventions.RotationOrder` or their names
(``"XYZ"`` ...).

Where each convention is defined exactly:

* xformOp matrices and stack composition (usd-core's rules): :func:`op_matrix`,
  :func:`compose_ops`;
* euler ranges, gimbal lock and continuity: :func:`euler_from_matrix`,
  :func:`unroll_euler`;
* the component order ``inv(Tp) @ S @ H @ R @ Tp @ T``, Maya's shear and the
  reflection rule: :mod:`usd_xform.xmath._decompose` (:func:`decompose_matrix`);
* the four mirror conventions (``behavior``, ``orientation``, ``symmetric``,
  ``reflection``) and plane offsets: :func:`mirror_matrix`;
* metric definitions and tolerances: :class:`Metrics`;
* aim world-up modes and fallbacks: :func:`aim_matrix`;
* what corrects an arc between layer stacks of other units or up axis: :func:`judge_arcs`.
"""

from __future__ import annotations

from ._aim import AIM_PARALLEL_TOLERANCE, WORLD_UP_MODES, aim_matrix
from ._decompose import Decomposition, compose_matrix, decompose_matrix, shear_matrix
from ._euler import GIMBAL_TOLERANCE, axis_rotation, euler_from_matrix, matrix_from_euler, unroll_euler
from ._metrics import PROJECTIVE_TOLERANCE, Metrics, matrix_metrics, shear_angle
from ._mirror import mirror_matrix, reflection_matrix
from ._ops import OP_VALUE_SHAPES, cancelled_inverse_pairs, compose_ops, op_matrix, orient_matrix
from ._polar import nearest_rotation, orthonormalize
from ._quaternion import matrix_from_quaternion, quaternion_from_matrix, quaternion_multiply
from ._space import (
    affine_inverse,
    depths_from_parents,
    det3,
    is_affine,
    local_from_world,
    world_from_local,
    worlds_from_locals,
)
from ._units import (
    UNITS_TOLERANCE,
    UP_AXES,
    Judgement,
    arc_corrective,
    judge_arcs,
    rotation_between,
    up_axis_rotation,
    up_vector,
)

__all__ = [
    # euler angles
    "GIMBAL_TOLERANCE",
    "axis_rotation",
    "euler_from_matrix",
    "matrix_from_euler",
    "unroll_euler",
    # quaternions
    "matrix_from_quaternion",
    "quaternion_from_matrix",
    "quaternion_multiply",
    # xformOps
    "OP_VALUE_SHAPES",
    "cancelled_inverse_pairs",
    "compose_ops",
    "op_matrix",
    "orient_matrix",
    # compose / decompose
    "Decomposition",
    "compose_matrix",
    "decompose_matrix",
    "shear_matrix",
    # metrics
    "PROJECTIVE_TOLERANCE",
    "Metrics",
    "matrix_metrics",
    "shear_angle",
    # fixes
    "nearest_rotation",
    "orthonormalize",
    # spaces
    "affine_inverse",
    "depths_from_parents",
    "det3",
    "is_affine",
    "local_from_world",
    "world_from_local",
    "worlds_from_locals",
    # mirror
    "mirror_matrix",
    "reflection_matrix",
    # units and up axis
    "UNITS_TOLERANCE",
    "UP_AXES",
    "Judgement",
    "arc_corrective",
    "judge_arcs",
    "rotation_between",
    "up_axis_rotation",
    "up_vector",
    # aim
    "AIM_PARALLEL_TOLERANCE",
    "WORLD_UP_MODES",
    "aim_matrix",
]
