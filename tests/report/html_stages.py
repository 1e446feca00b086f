"""USD files for the HTML report tests: one of every matrix problem (prims and joints),
strings with HTML special characters, a mirrored rig and rewrite targets."""

from __future__ import annotations

import json
from pathlib import Path

from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

#: An xformOpOrder token (tokens, unlike prim and attribute names, take any text).
HOSTILE_TOKEN = "xformOp:bogus<script>alert('token')</script>&amp;\"q\""
#: A file name with HTML special characters (the layer identifier of every finding).
HOSTILE_FILE = "report <b>&amp; 'x'>.usda"


def _xform(stage, path: str) -> UsdGeom.Xform:
    return UsdGeom.Xform.Define(stage, path)


def write_problems(path: Path) -> Path:
    """Every matrix rule on prims (local and world) and joints (bind, rest, animation),
    an orient quaternion of length 2, and an op order token with markup."""
    stage = Usd.Stage.CreateNew(str(path))
    world = _xform(stage, "/World")
    world.AddScaleOp().Set(Gf.Vec3f(1, 3, 1))
    _xform(stage, "/World/Child").AddRotateZOp().Set(30.0)
    _xform(stage, "/Sheared").AddTransformOp().Set(Gf.Matrix4d((1, 0.5, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (2, 0, 0, 1)))
    _xform(stage, "/Mirrored").AddScaleOp().Set(Gf.Vec3f(-1, 1, 1))
    _xform(stage, "/Flat").AddScaleOp().Set(Gf.Vec3f(1, 0, 1))
    _xform(stage, "/Spin").AddOrientOp().Set(Gf.Quatf(2, 0, 0, 0))
    _xform(stage, "/NotFinite").AddTranslateOp().Set(Gf.Vec3d(float("nan"), 0, 0))
    _xform(stage, "/Projective").AddTransformOp().Set(
        Gf.Matrix4d((1, 0, 0, 0.25), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1)))
    animated = _xform(stage, "/Animated").AddTransformOp()
    animated.Set(Gf.Matrix4d(1), 1.0)
    animated.Set(Gf.Matrix4d((1, 0, 0, 0), (0.8, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1)), 2.0)
    broken = _xform(stage, "/Broken")
    broken.AddTranslateOp()
    broken.GetXformOpOrderAttr().Set(Vt.TokenArray(["xformOp:translate", HOSTILE_TOKEN]))
    broken.GetPrim().SetCustomDataByKey("note", "<img src=x onerror=alert(1)>")

    skel = UsdSkel.Skeleton.Define(stage, "/Rig/Skel")
    skel.CreateJointsAttr(["Hips", "Hips/Arm"])
    sheared = Gf.Matrix4d((1, 0, 0, 0), (0.6, 1, 0, 0), (0, 0, 1, 0), (0, 1, 0, 1))
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray([Gf.Matrix4d(1), sheared]))
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray([Gf.Matrix4d(1), Gf.Matrix4d(1).SetScale(Gf.Vec3d(1, -1, 1))]))
    anim = UsdSkel.Animation.Define(stage, "/Rig/Anim")
    anim.CreateJointsAttr(["Hips/Arm"])
    anim.CreateTranslationsAttr().Set(Vt.Vec3fArray([Gf.Vec3f(0, 1, 0)]), 1.0)
    anim.CreateRotationsAttr().Set(Vt.QuatfArray([Gf.Quatf(1, 0, 0, 0)]), 1.0)
    anim.CreateScalesAttr().Set(Vt.Vec3hArray([Gf.Vec3h(2, 0, 1)]), 1.0)
    binding = UsdSkel.BindingAPI.Apply(skel.GetPrim())
    binding.CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    stage.GetRootLayer().Save()
    return path


def write_rig(path: Path) -> Path:
    """A skeleton with two left/right pairs (mirror images across YZ) and a spine."""
    stage = Usd.Stage.CreateNew(str(path))
    skel = UsdSkel.Skeleton.Define(stage, "/Rig/Skel")
    joints = ["Hips", "Hips/LeftLeg", "Hips/RightLeg", "Hips/LeftLeg/LeftFoot", "Hips/RightLeg/RightFoot"]
    worlds = [(0, 10, 0), (2, 9, 0), (-2, 9, 0), (2.5, 1, 1), (-2.5, 1, 1)]
    bind = [Gf.Matrix4d(1).SetTranslate(Gf.Vec3d(*p)) for p in worlds]
    parents = [-1, 0, 0, 1, 2]
    rest = [bind[i] * (bind[parents[i]].GetInverse() if parents[i] >= 0 else Gf.Matrix4d(1)) for i in range(5)]
    skel.CreateJointsAttr(joints)
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray(bind))
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray(rest))
    stage.GetRootLayer().Save()
    return path


def write_targets(path: Path) -> Path:
    """Rewrite targets for :func:`write_problems`' prims."""
    path.write_text(json.dumps({"targets": [
        {"prim": "/Sheared", "world": [[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 1, 0], [5, 0, 0, 1]]},
        {"prim": "/World/Child", "world": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 2, 3, 1]]},
    ]}))
    return path


def layer_of(path: Path) -> Sdf.Layer:
    return Sdf.Layer.FindOrOpen(str(path))
