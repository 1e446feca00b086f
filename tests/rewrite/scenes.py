"""Scenes for the rewrite tests, built with usd-core, and usd-core oracles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import Gf, Usd, UsdGeom

from usd_xform.xmath import matrix_from_quaternion

P = UsdGeom.XformOp
DOUBLE = P.PrecisionDouble


def world(stage: Usd.Stage, path: str, time=None) -> np.ndarray:
    """usd-core's world matrix (XformCache), the oracle."""
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    return np.array(UsdGeom.XformCache(code).GetLocalToWorldTransform(stage.GetPrimAtPath(path)))


def worlds(stage: Usd.Stage, time=None) -> dict[str, np.ndarray]:
    """World matrix of every Xformable prim."""
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    cache = UsdGeom.XformCache(code)
    return {str(p.GetPath()): np.array(cache.GetLocalToWorldTransform(p))
            for p in stage.Traverse() if p.IsA(UsdGeom.Xformable)}


def rigid(rng, spread: float = 20.0) -> np.ndarray:
    """A random rotation plus translation (4x4, row vectors)."""
    M = np.eye(4)
    q = rng.normal(size=4)
    M[:3, :3] = matrix_from_quaternion(q / np.linalg.norm(q))
    M[3, :3] = rng.uniform(-spread, spread, 3)
    return M


def scaled_rigid(rng) -> np.ndarray:
    """A uniform scale, a rotation and a translation."""
    M = rigid(rng)
    M[:3, :3] *= rng.uniform(0.5, 2.0)
    return M


def _stack(xf: UsdGeom.Xform, kind: int, rng) -> None:
    """One of several op stack shapes, with random double values."""
    v = lambda lo, hi: Gf.Vec3d(*rng.uniform(lo, hi, 3))  # noqa: E731
    if kind == 0:
        xf.AddTranslateOp(DOUBLE).Set(v(-5, 5))
        xf.AddRotateXYZOp(DOUBLE).Set(v(-90, 90))
        xf.AddScaleOp(DOUBLE).Set(Gf.Vec3d(1.5))
    elif kind == 1:
        xf.AddTranslateOp(DOUBLE).Set(v(-5, 5))
        xf.AddTranslateOp(DOUBLE, "pivot").Set(v(-1, 1))
        xf.AddRotateZXYOp(DOUBLE).Set(v(-90, 90))
        xf.AddScaleOp(DOUBLE).Set(Gf.Vec3d(0.8))
        xf.AddTranslateOp(DOUBLE, "pivot", isInverseOp=True)
    elif kind == 2:
        xf.AddTranslateOp(DOUBLE).Set(v(-5, 5))
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        xf.AddOrientOp(DOUBLE).Set(Gf.Quatd(q[0], Gf.Vec3d(*q[1:])))
    elif kind == 3:
        xf.AddTransformOp().Set(Gf.Matrix4d(*rigid(rng, 5).ravel()))
    else:
        xf.AddTranslateOp(DOUBLE).Set(v(-5, 5))
        xf.AddRotateZOp(DOUBLE).Set(float(rng.uniform(-90, 90)))
        xf.AddRotateYOp(DOUBLE).Set(float(rng.uniform(-90, 90)))
        xf.AddRotateXOp(DOUBLE).Set(float(rng.uniform(-90, 90)))


def deep_scene(path: Path, depth: int = 8, seed: int = 1) -> tuple[Usd.Stage, list[str]]:
    """A chain ``/World/L0/L1/...`` with a sibling at every level, mixed op stacks,
    uniform scales only (so rigid+uniform targets stay representable).  Returns the
    stage and the chain's paths."""
    rng = np.random.default_rng(seed)
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.Xform.Define(stage, "/World")
    chain = []
    parent = "/World"
    for level in range(depth):
        node = f"{parent}/L{level}"
        _stack(UsdGeom.Xform.Define(stage, node), level % 5, rng)
        _stack(UsdGeom.Xform.Define(stage, f"{parent}/Sib{level}"), (level + 2) % 5, rng)
        chain.append(node)
        parent = node
    UsdGeom.Scope.Define(stage, f"{chain[2]}/Group")
    _stack(UsdGeom.Xform.Define(stage, f"{chain[2]}/Group/InScope"), 0, rng)
    UsdGeom.Cube.Define(stage, f"{chain[-1]}/Geo")
    stage.GetRootLayer().Save()
    return stage, chain


def nested_scene(path: Path, count: int = 400, seed: int = 3) -> tuple[Usd.Stage, list[str]]:
    """``count`` Xforms under ``/World``, randomly nested (each under a random earlier
    one, or under the last for chains: many prims have a dozen Xformable ancestors),
    with the stacks of :func:`deep_scene` and every sixth one a non-uniform scale (so
    that the worlds below it are sheared).  Returns the stage and the Xforms' paths,
    parents first."""
    rng = np.random.default_rng(seed)
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.Xform.Define(stage, "/World")
    paths = ["/World"]
    for i in range(count):
        parent = paths[int(rng.integers(len(paths)))] if rng.random() < 0.6 else paths[-1]
        xf = UsdGeom.Xform.Define(stage, f"{parent}/x{i}")
        if i % 6 == 5:
            xf.AddTranslateOp(DOUBLE).Set(Gf.Vec3d(*rng.uniform(-5, 5, 3)))
            xf.AddRotateXYZOp(DOUBLE).Set(Gf.Vec3d(*rng.uniform(-90, 90, 3)))
            xf.AddScaleOp(DOUBLE).Set(Gf.Vec3d(*rng.uniform(0.5, 2.0, 3)))
        else:
            _stack(xf, i % 5, rng)
        paths.append(f"{parent}/x{i}")
    stage.GetRootLayer().Save()
    return stage, paths[1:]


def sheared_scene(path: Path) -> Usd.Stage:
    """``/Parent`` scaled (1, 3, 1); ``/Parent/Child`` translate / rotateXYZ / scale;
    ``/Parent/Reset`` with ``!resetXformStack!``."""
    stage = Usd.Stage.CreateNew(str(path))
    parent = UsdGeom.Xform.Define(stage, "/Parent")
    parent.AddScaleOp(DOUBLE).Set(Gf.Vec3d(1, 3, 1))
    child = UsdGeom.Xform.Define(stage, "/Parent/Child")
    child.AddTranslateOp(DOUBLE).Set(Gf.Vec3d(1, 0, 0))
    child.AddRotateXYZOp(DOUBLE)
    child.AddScaleOp(DOUBLE).Set(Gf.Vec3d(1, 1, 1))
    reset = UsdGeom.Xform.Define(stage, "/Parent/Reset")
    reset.SetResetXformStack(True)
    reset.AddTranslateOp(DOUBLE).Set(Gf.Vec3d(0, 0, 1))
    reset.AddRotateXYZOp(DOUBLE)
    stage.GetRootLayer().Save()
    return stage


def animated_scene(path: Path) -> Usd.Stage:
    """``/Root`` translates over samples 0, 10, 20; ``/Root/Arm`` rotates (samples 0, 20)
    with a static translate; ``/Root/Arm/Hand`` static; ``/Other`` static."""
    stage = Usd.Stage.CreateNew(str(path))
    root = UsdGeom.Xform.Define(stage, "/Root")
    t = root.AddTranslateOp(DOUBLE)
    for time, x in ((0, 0.0), (10, 5.0), (20, 10.0)):
        t.Set(Gf.Vec3d(x, 0, 0), time)
    arm = UsdGeom.Xform.Define(stage, "/Root/Arm")
    arm.AddTranslateOp(DOUBLE).Set(Gf.Vec3d(0, 2, 0))
    r = arm.AddRotateXYZOp(DOUBLE)
    r.Set(Gf.Vec3d(0, 0, 0), 0)
    r.Set(Gf.Vec3d(0, 0, 90), 20)
    hand = UsdGeom.Xform.Define(stage, "/Root/Arm/Hand")
    hand.AddTranslateOp(DOUBLE).Set(Gf.Vec3d(1, 0, 0))
    other = UsdGeom.Xform.Define(stage, "/Other")
    other.AddTranslateOp(DOUBLE).Set(Gf.Vec3d(3, 3, 3))
    other.AddRotateXYZOp(DOUBLE).Set(Gf.Vec3d(0, 30, 0))
    stage.GetRootLayer().Save()
    return stage
