"""PointInstancer and skinned stages written with usd-core, and usd-core's own view of
them (the oracle: ``ComputeInstanceTransformsAtTime``, ``XformCache``, Gf)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pxr import Gf, Usd, UsdGeom, UsdSkel, Vt

#: usd-core's Vt array per instancer attribute (numpy rows: x, y, z[, w]).
_ARRAYS = {
    "positions": Vt.Vec3fArray,
    "orientations": Vt.QuathArray,
    "orientationsf": Vt.QuatfArray,
    "scales": Vt.Vec3fArray,
    "protoIndices": Vt.IntArray,
    "velocities": Vt.Vec3fArray,
}
_DTYPES = {"orientations": np.float16, "protoIndices": np.int32}


def vt(name: str, values) -> object:
    """``values`` (numpy; quaternions as rows (w, x, y, z)) as the attribute's Vt array."""
    values = np.asarray(values)
    if name.startswith("orientations"):
        values = values[:, [1, 2, 3, 0]]  # Vt memory: (x, y, z, w)
    return _ARRAYS[name].FromNumpy(np.ascontiguousarray(values, dtype=_DTYPES.get(name, np.float32)))


def write_instancer(path: Path, arrays: dict, samples: dict | None = None, parent_scale=None,
                    prototypes=("/World/Inst/Proto",), instancer_ops=None) -> Path:
    """A stage with ``/World`` (optional scale op) holding PointInstancer ``/World/Inst``
    with the default ``arrays`` and, per time in ``samples``, sampled arrays; prototype
    ``/World/Inst/Proto`` exists, other ``prototypes`` targets may not."""
    stage = Usd.Stage.CreateNew(str(path))
    world = UsdGeom.Xform.Define(stage, "/World")
    if parent_scale is not None:
        world.AddScaleOp().Set(Gf.Vec3f(*parent_scale))
    inst = UsdGeom.PointInstancer.Define(stage, "/World/Inst")
    if instancer_ops:
        instancer_ops(inst)
    UsdGeom.Xform.Define(stage, "/World/Inst/Proto")
    inst.CreatePrototypesRel().SetTargets(list(prototypes))
    prim = inst.GetPrim()
    for name, values in arrays.items():
        prim.CreateAttribute(name, _type(inst, name)).Set(vt(name, values))
    for time, at in (samples or {}).items():
        for name, values in at.items():
            prim.CreateAttribute(name, _type(inst, name)).Set(vt(name, values), time)
    stage.Save()
    return path


def _type(inst: UsdGeom.PointInstancer, name: str):
    return inst.GetPrim().GetAttribute(name).GetTypeName() or {
        "positions": inst.GetPositionsAttr(), "orientations": inst.GetOrientationsAttr(),
        "orientationsf": inst.GetOrientationsfAttr(), "scales": inst.GetScalesAttr(),
        "protoIndices": inst.GetProtoIndicesAttr(), "velocities": inst.GetVelocitiesAttr(),
    }[name].GetTypeName()


def unit_quaternions(n: int, seed: int = 0) -> np.ndarray:
    """``n`` random unit quaternions (w, x, y, z), float64."""
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _code(time):
    return Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)


def _shear_deg(rows) -> float:
    """Largest deviation from 90 degrees between Gf basis rows (0 for a zero row)."""
    worst = 0.0
    for a, b in ((0, 1), (0, 2), (1, 2)):
        la, lb = rows[a].GetLength(), rows[b].GetLength()
        if la and lb:
            worst = max(worst, math.degrees(math.asin(min(1.0, abs(Gf.Dot(rows[a], rows[b])) / (la * lb)))))
    return worst


def oracle(stage: Usd.Stage, path: str, time, singular_tol: float, shear_tol: float) -> dict[str, set[int]]:
    """usd-core's verdict per instance at ``time``: the indices that are singular,
    reflections, and sheared in world only (``ComputeInstanceTransformsAtTime`` without
    the prototype's own transform, times the instancer's ``XformCache`` world)."""
    inst = UsdGeom.PointInstancer(stage.GetPrimAtPath(path))
    code = _code(time)
    matrices = inst.ComputeInstanceTransformsAtTime(code, code, UsdGeom.PointInstancer.ExcludeProtoXform,
                                                    UsdGeom.PointInstancer.IgnoreMask)
    world = UsdGeom.XformCache(code).GetLocalToWorldTransform(inst.GetPrim())
    found = {"singular": set(), "reflection": set(), "sheared-world": set()}
    for i, m in enumerate(matrices):
        m = Gf.Matrix4d(m)
        if not all(math.isfinite(v) for row in range(4) for v in m.GetRow(row)):
            continue
        rows = [m.GetRow3(k) for k in range(3)]
        det = m.GetDeterminant3()
        longest = max(r.GetLength() for r in rows)
        if abs(det) <= singular_tol * longest**3:
            found["singular"].add(i)
            continue
        if det < 0:
            found["reflection"].add(i)
        w = m * world
        if _shear_deg(rows) <= shear_tol < _shear_deg([w.GetRow3(k) for k in range(3)]):
            found["sheared-world"].add(i)
    return found


def write_skinned(path: Path, binds: dict[str, Gf.Matrix4d], outside: dict[str, Gf.Matrix4d] | None = None) -> Path:
    """Meshes ``/Char/<name>`` under SkelRoot ``/Char`` with ``binds[name]`` as their
    geomBindTransform, and meshes ``/Loose/<name>`` outside any SkelRoot."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdSkel.Root.Define(stage, "/Char")
    UsdSkel.Skeleton.Define(stage, "/Char/Skel").CreateJointsAttr(["Hips"])
    for root, meshes in (("/Char", binds), ("/Loose", outside or {})):
        for name, matrix in meshes.items():
            mesh = UsdGeom.Mesh.Define(stage, f"{root}/{name}")
            UsdSkel.BindingAPI.Apply(mesh.GetPrim()).CreateGeomBindTransformAttr(matrix)
    stage.Save()
    return path
