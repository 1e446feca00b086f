"""Benchmark: rewrite K targets on a stage of N Xforms.

Times (CPU time of this process, so that other load on the machine does not count)
:func:`usd_xform.rewrite.rewrite_stage` (preserve op form: exact solve of each
prim's stack, verification by usd-core, report) against a bare usd-core loop doing the
least a rewrite can do (parent world from an XformCache, ``world * parent^-1`` with Gf,
one ``xformOp:transform`` per prim), both on fresh in-memory copies of the same stage,
and prints both and the ratio.

    .venv/bin/python bench/bench_rewrite.py [N] [K]      (defaults 10000 and 1000)
"""

from __future__ import annotations

import sys
import time

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom

from usd_xform.rewrite import rewrite_stage

DOUBLE = UsdGeom.XformOp.PrecisionDouble


def build(n: int) -> Usd.Stage:
    """N Xforms, 100 per group, mixed op stacks (translate/rotateXYZ/scale, pivots, orient, matrix)."""
    rng = np.random.default_rng(0)
    stage = Usd.Stage.CreateInMemory()
    groups = max(1, n // 100)
    for g in range(groups):
        group = UsdGeom.Xform.Define(stage, f"/World/G{g}")
        group.AddTranslateOp(DOUBLE).Set(Gf.Vec3d(*rng.uniform(-100, 100, 3)))
        group.AddScaleOp(DOUBLE).Set(Gf.Vec3d(2.0))
        for i in range(min(100, n - g * 100)):
            xf = UsdGeom.Xform.Define(stage, f"/World/G{g}/X{i}")
            kind = i % 4
            xf.AddTranslateOp(DOUBLE).Set(Gf.Vec3d(*rng.uniform(-10, 10, 3)))
            if kind == 1:
                xf.AddTranslateOp(DOUBLE, "pivot").Set(Gf.Vec3d(0, 1, 0))
            if kind == 2:
                xf.AddOrientOp(DOUBLE).Set(Gf.Quatd(1, Gf.Vec3d(0)))
            elif kind != 3:
                xf.AddRotateXYZOp(DOUBLE).Set(Gf.Vec3d(*rng.uniform(-90, 90, 3)))
            xf.AddScaleOp(DOUBLE).Set(Gf.Vec3d(1.0))
            if kind == 1:
                xf.AddTranslateOp(DOUBLE, "pivot", isInverseOp=True)
    return stage


def fresh(source: Usd.Stage) -> Usd.Stage:
    copy = Sdf.Layer.CreateAnonymous(".usda")
    copy.TransferContent(source.GetRootLayer())
    return Usd.Stage.Open(copy)


def targets(stage: Usd.Stage, k: int) -> dict:
    rng = np.random.default_rng(1)
    paths = [str(p.GetPath()) for p in stage.Traverse() if p.GetName().startswith("X")][:k]
    spec = []
    for path in paths:
        m = np.eye(4)
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        w, x, y, z = q
        m[:3, :3] = np.array(Gf.Matrix3d(Gf.Rotation(Gf.Quatd(w, Gf.Vec3d(x, y, z))))) * 2.0
        m[3, :3] = rng.uniform(-100, 100, 3)
        spec.append({"prim": path, "world": m.tolist()})
    return {"targets": spec}


def baseline(stage: Usd.Stage, spec: dict) -> None:
    cache = UsdGeom.XformCache()
    for target in spec["targets"]:
        prim = stage.GetPrimAtPath(target["prim"])
        parent = cache.GetParentToWorldTransform(prim)
        local = Gf.Matrix4d(target["world"]) * parent.GetInverse()
        UsdGeom.Xformable(prim).MakeMatrixXform().Set(local)


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10000
    k = int(sys.argv[2]) if len(sys.argv) > 2 else 1000
    layer = build(n)  # kept alive: its in-memory layer is copied for each run
    spec = targets(fresh(layer), k)
    stage = fresh(layer)
    start = time.process_time()
    baseline(stage, spec)
    base = time.process_time() - start
    stage = fresh(layer)
    start = time.process_time()
    results, _ = rewrite_stage(stage, spec)
    ours = time.process_time() - start
    forms = {}
    for r in results:
        forms[r.op_form] = forms.get(r.op_form, 0) + 1
    worst = max(r.residual_world_error for r in results)
    print(f"stage: {n} Xforms, {k} world targets")
    print(f"usd-core loop (matrix op, no checks): {base:8.3f} s  {base / k * 1e6:8.1f} us/target")
    print(f"rewrite_stage (preserve, verified):   {ours:8.3f} s  {ours / k * 1e6:8.1f} us/target")
    print(f"ratio rewrite / loop: {ours / base:.2f}x; forms {forms}; max residual world error {worst:.2g}")


if __name__ == "__main__":
    main()
