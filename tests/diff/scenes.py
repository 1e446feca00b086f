"""Generated versions of one asset with planted changes, written by usd-core, and the
usd-core oracle of every world a diff reports (XformCache, UsdSkel queries,
ComputeInstanceTransformsAtTime)."""

from __future__ import annotations

import numpy as np
from pxr import Gf, Usd, UsdGeom, UsdSkel, Vt

JOINTS = ["Hips", "Hips/Spine", "Hips/Spine/Head", "Hips/LegL", "Hips/LegR"]
INSTANCES = 1000
NUDGED = 1000
ANIM_TIMES = (1.0, 2.0, 3.0)


def build(path: str, *, parent_move: float = 0.0, rotate: float = 0.0, scale: float = 1.0, removed: bool = False,
          added: bool = False, sample: float = 0.0, bind_move: float = 0.0, instance_move: float = 0.0,
          nudge: float = 0.0, as_matrix: bool = False, anim_move: float = 0.0) -> str:
    """One version of the asset: each keyword plants one change (defaults: the base version).

    /World/Parent (10 children), /World/Rot, /World/Scaled, /World/Gone, /World/Anim
    (translate samples at 1, 2, 3), /World/Many (NUDGED children), /World/Stack
    (translate, rotateXYZ, scale; ``as_matrix`` re-authors the same as one transform op),
    /World/Rig (SkelRoot, Skeleton of JOINTS, an animation at 1, 2, 3) and
    /World/Inst (a PointInstancer of INSTANCES with ids)."""
    stage = Usd.Stage.CreateNew(path)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    world = UsdGeom.Xform.Define(stage, "/World")
    world.AddTranslateOp().Set((0.0, 0.0, 0.0))
    parent = UsdGeom.Xform.Define(stage, "/World/Parent")
    parent.AddTranslateOp().Set((1.0 + parent_move, 2.0, 3.0))
    for i in range(10):
        UsdGeom.Xform.Define(stage, f"/World/Parent/C{i}").AddTranslateOp().Set((float(i), 0.5, 0.0))
    UsdGeom.Xform.Define(stage, "/World/Rot").AddRotateXYZOp().Set((10.0, 20.0 + rotate, 30.0))
    UsdGeom.Xform.Define(stage, "/World/Scaled").AddScaleOp().Set((2.0 * scale, 2.0, 2.0))
    if not removed:
        gone = UsdGeom.Xform.Define(stage, "/World/Gone")
        gone.AddTranslateOp().Set((4.0, 0.0, 0.0))
        UsdGeom.Xform.Define(stage, "/World/Gone/Child")
    if added:
        UsdGeom.Xform.Define(stage, "/World/New").AddTranslateOp().Set((0.0, 4.0, 0.0))
    op = UsdGeom.Xform.Define(stage, "/World/Anim").AddTranslateOp()
    for t in ANIM_TIMES:
        op.Set(Gf.Vec3d(t, 0.0, sample if t == 2.0 else 0.0), t)
    UsdGeom.Xform.Define(stage, "/World/Anim/Kid").AddTranslateOp().Set((0.0, 1.0, 0.0))
    UsdGeom.Xform.Define(stage, "/World/Many")
    for i in range(NUDGED):
        UsdGeom.Xform.Define(stage, f"/World/Many/N{i}").AddTranslateOp().Set((i * 0.01 + nudge, 0.0, nudge))
    stack = UsdGeom.Xform.Define(stage, "/World/Stack")
    values = dict(translate=(1.0, -2.0, 0.5), rotate=(15.0, 25.0, 35.0), scale=(1.5, 0.5, 2.0))
    if as_matrix:
        stack.AddTransformOp().Set(Gf.Matrix4d(*_stack_matrix(**values).ravel()))
    else:
        stack.AddTranslateOp().Set(values["translate"])
        stack.AddRotateXYZOp().Set(values["rotate"])
        stack.AddScaleOp().Set(values["scale"])
    _rig(stage, bind_move, anim_move)
    _instancer(stage, instance_move)
    stage.GetRootLayer().Save()
    return path


def _stack_matrix(translate, rotate, scale) -> np.ndarray:
    """The local of translate, rotateXYZ, scale ops as usd-core composes it."""
    stage = Usd.Stage.CreateInMemory()
    xf = UsdGeom.Xform.Define(stage, "/X")
    xf.AddTranslateOp().Set(translate)
    xf.AddRotateXYZOp().Set(rotate)
    xf.AddScaleOp().Set(scale)
    return np.array(xf.GetLocalTransformation(Usd.TimeCode.Default()))


def _rig(stage: Usd.Stage, bind_move: float, anim_move: float) -> None:
    root = UsdSkel.Root.Define(stage, "/World/Rig")
    root.AddTranslateOp().Set((0.0, 0.0, -5.0))
    skel = UsdSkel.Skeleton.Define(stage, "/World/Rig/Skel")
    skel.CreateJointsAttr(JOINTS)
    rest = [Gf.Matrix4d(1).SetTranslate(Gf.Vec3d(*t)) for t in
            ((0, 1, 0), (0, 0.5, 0), (0, 0.4, 0), (0.2, -0.1, 0), (-0.2, -0.1, 0))]
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray(rest))
    bind = [Gf.Matrix4d(1).SetTranslate(Gf.Vec3d(*t)) for t in
            ((0, 1, 0), (0, 1.5, 0), (0, 1.9 + bind_move, 0), (0.2, 0.9, 0), (-0.2, 0.9, 0))]
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray(bind))
    anim = UsdSkel.Animation.Define(stage, "/World/Rig/Anim")
    anim.CreateJointsAttr(JOINTS[:3])
    for t in ANIM_TIMES:
        move = anim_move if t == 3.0 else 0.0
        anim.CreateTranslationsAttr().Set(Vt.Vec3fArray([(0, 1, 0), (0, 0.5, 0), (move, 0.4, 0)]), t)
        angle = 10.0 * t
        q = Gf.Rotation(Gf.Vec3d(0, 1, 0), angle).GetQuat()
        quat = Gf.Quatf(q.GetReal(), *q.GetImaginary())
        anim.CreateRotationsAttr().Set(Vt.QuatfArray([quat, Gf.Quatf(1), Gf.Quatf(1)]), t)
        anim.CreateScalesAttr().Set(Vt.Vec3hArray([(1, 1, 1)] * 3), t)
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])


def _instancer(stage: Usd.Stage, instance_move: float) -> None:
    inst = UsdGeom.PointInstancer.Define(stage, "/World/Inst")
    inst.AddTranslateOp().Set((0.0, 0.0, 10.0))
    UsdGeom.Xform.Define(stage, "/World/Inst/Proto")
    inst.CreatePrototypesRel().SetTargets(["/World/Inst/Proto"])
    positions = np.stack([np.arange(INSTANCES) * 0.1, np.zeros(INSTANCES), np.zeros(INSTANCES)], axis=1)
    positions[500, 1] += instance_move
    inst.CreatePositionsAttr(Vt.Vec3fArray.FromNumpy(positions.astype(np.float32)))
    inst.CreateProtoIndicesAttr(Vt.IntArray([0] * INSTANCES))
    inst.CreateIdsAttr(Vt.Int64Array(list(range(100, 100 + INSTANCES))))


# -- the usd-core oracle -----------------------------------------------------------

def _code(time: float | None) -> Usd.TimeCode:
    return Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)


def oracle_world(stage: Usd.Stage, change: dict, side: str) -> np.ndarray:
    """usd-core's world of the prim, joint pose or instance a change names, on ``stage``
    (the ``side`` version's); ``change`` as the JSON report has it."""
    code = _code(change["time"])
    cache = UsdGeom.XformCache(code)
    prim = stage.GetPrimAtPath(change["prim"])
    prim_world = np.array(cache.GetLocalToWorldTransform(prim))
    if change["joint"] is not None:
        query = UsdSkel.Cache().GetSkelQuery(UsdSkel.Skeleton(prim))
        joints = [str(j) for j in query.GetJointOrder()]
        j = joints.index(change["joint"])
        if change["pose"] == "bind":
            return np.array(query.GetJointWorldBindTransforms()[j])
        if change["pose"] == "rest":
            return np.array(query.ComputeJointSkelTransforms(Usd.TimeCode.Default(), True)[j]) @ prim_world
        return np.array(query.ComputeJointWorldTransforms(cache)[j])
    if change["instance"] is not None:
        inst = UsdGeom.PointInstancer(prim)
        local = np.asarray(inst.ComputeInstanceTransformsAtTime(code, code, UsdGeom.PointInstancer.ExcludeProtoXform))
        ids = inst.GetIdsAttr().Get(code)
        k = list(ids).index(change["instance"]) if ids else change["instance"]
        return local[k] @ prim_world
    return prim_world


def assert_worlds_match_usd_core(report: dict, old_file: str, new_file: str, atol: float = 1e-9) -> None:
    """Every old and new world of ``report``'s changes is usd-core's."""
    stages = {"old": Usd.Stage.Open(old_file), "new": Usd.Stage.Open(new_file)}
    for change in report["changes"]:
        for side in ("old", "new"):
            if change[side] is not None:
                np.testing.assert_allclose(change[side], oracle_world(stages[side], change, side), atol=atol,
                                           err_msg=f"{side} world of {change}")
