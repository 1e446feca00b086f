"""Per-prim decomposition records: what ``usd-xform decompose`` prints and
``POST /v1/decompose`` returns.

One record per Xformable prim, in stage order (parents before children)::

    {"prim": "/World/A", "time": None,            # None = the default time
     "local": [[...] * 4], "world": [[...] * 4],  # 4x4, rows (USD row-vector convention)
     "translate": [x, y, z], "rotate": [rx, ry, rz], "rotation_order": "XYZ",
     "quaternion": [w, x, y, z], "scale": [sx, sy, sz], "shear": [xy, xz, yz],
     "determinant": d, "shear_angle": degrees, "singular": bool, "projective": bool}

``rotate`` is in degrees, packed (x, y, z), in ``rotation_order``: the requested order,
else the order of the prim's own ``rotateABC`` op, else ``XYZ``.  The components
recompose to the local matrix by :func:`usd_xform.xmath.compose_matrix`.  The math is
batched: one decomposition per rotation order over all prims, not a per-prim loop.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pxr import Usd

from usd_xform.conventions import RotationOrder
from usd_xform.errors import TargetError
from usd_xform.read import OpStack, read_stage
from usd_xform.xmath import decompose_matrix, euler_from_matrix, matrix_metrics

_ROTATE_PREFIX = "rotate"


def stack_rotation_order(stack: OpStack) -> RotationOrder | None:
    """The order of the first three-axis rotate op (``rotateZXY`` -> ``ZXY``) of a stack, or None."""
    for op in stack.ops:
        name = op.op_type
        if name.startswith(_ROTATE_PREFIX) and len(name) == len(_ROTATE_PREFIX) + 3:
            return RotationOrder(name[len(_ROTATE_PREFIX):])
    return None


def decompose_stage(
    stage: Usd.Stage,
    prims: Sequence[str] | None = None,
    time: float | None = None,
    order: RotationOrder | str | None = None,
) -> list[dict]:
    """Decompose the local matrix of every Xformable (or of ``prims``) at ``time``.

    Parameters
    ----------
    stage : Usd.Stage
    prims : sequence of str, optional
        Prim paths to report, in the given order; default every Xformable.
    time : float, optional
        Time code; ``None`` is the default time.
    order : RotationOrder or str, optional
        Euler order for ``rotate``; default per prim (see the module docstring).

    Returns
    -------
    list of dict
        One JSON-ready record per prim (see the module docstring).

    Raises
    ------
    TargetError
        A prim in ``prims`` does not exist or is not Xformable.
    """
    xforms = read_stage(stage)
    index = {path: i for i, path in enumerate(xforms.paths)}
    if prims is None:
        rows = np.arange(len(xforms.paths))
    else:
        rows = np.array([_prim_index(stage, index, path) for path in prims], dtype=np.int64)
    local = xforms.local(time)[rows]
    world = xforms.world(time)[rows]
    fixed = RotationOrder(order) if order is not None else None
    orders = [fixed or stack_rotation_order(xforms.stacks[i]) or RotationOrder.XYZ for i in rows]

    metrics = matrix_metrics(local)
    euler = np.zeros((len(rows), 3))
    parts = decompose_matrix(local)
    for rotation_order in set(orders):
        chosen = np.array([o == rotation_order for o in orders])
        euler[chosen] = euler_from_matrix(parts.rotation[chosen], order=rotation_order)

    return [
        {
            "prim": xforms.paths[i],
            "time": time,
            "local": local[k].tolist(),
            "world": world[k].tolist(),
            "translate": parts.translate[k].tolist(),
            "rotate": euler[k].tolist(),
            "rotation_order": orders[k].value,
            "quaternion": parts.quaternion[k].tolist(),
            "scale": parts.scale[k].tolist(),
            "shear": parts.shear[k].tolist(),
            "determinant": float(metrics.determinant[k]),
            "shear_angle": float(metrics.shear_angle[k]),
            "singular": bool(parts.singular[k]),
            "projective": bool(parts.projective[k]),
        }
        for k, i in enumerate(rows.tolist())
    ]


def _prim_index(stage: Usd.Stage, index: dict[str, int], path: str) -> int:
    if path in index:
        return index[path]
    prim = stage.GetPrimAtPath(path) if path.startswith("/") else Usd.Prim()
    if not prim:
        raise TargetError(f"{path}: no such prim")
    raise TargetError(f"{path}: prim of type {prim.GetTypeName() or 'untyped'} is not Xformable")
