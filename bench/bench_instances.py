"""Benchmark: ``check_file`` on natively instanced assets, next to a bare open + traversal.

Builds a usdc scene of G x P instanceable references to one small asset whose prototype
has a problem per rule family (a sheared matrix, a reflection, a non-unit orient, a
dangling xformOpOrder entry, a rotation under a non-uniform scale), then times, each
in a fresh process:

(a) ``bare``:      ``Usd.Stage.Open`` + a traversal of every prim, instance proxies included
(b) ``check``:     ``check_file`` (default selection): the repeated instance proxies are
                   not re-checked, a prototype's problem is one finding
(c) ``per-proxy``: the same with every instance proxy checked and the findings folded
                   afterwards (what (b) avoids; same findings)

and prints the figures and the ratios (b)/(a) and (c)/(b).

    python bench/bench_instances.py                  # 10,000 instances
    python bench/bench_instances.py --instances 2000
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ASSET = """#usda 1.0
(
    defaultPrim = "Model"
)

def Xform "Model"
{
    def Xform "Sheared"
    {
        matrix4d xformOp:transform = ((1, 0.5, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))
        uniform token[] xformOpOrder = ["xformOp:transform"]
    }
    def Xform "Flip"
    {
        float3 xformOp:scale = (-1, 1, 1)
        uniform token[] xformOpOrder = ["xformOp:scale"]
    }
    def Xform "Spin"
    {
        quatf xformOp:orient = (2, 0, 0, 0)
        uniform token[] xformOpOrder = ["xformOp:orient"]
    }
    def Xform "Dangling"
    {
        double3 xformOp:translate = (1, 0, 0)
        uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateZ"]
    }
    def Xform "Stretch"
    {
        float3 xformOp:scale = (1, 3, 1)
        uniform token[] xformOpOrder = ["xformOp:scale"]
        def Xform "Rot"
        {
            float xformOp:rotateZ = 45
            uniform token[] xformOpOrder = ["xformOp:rotateZ"]
        }
    }
}
"""


def build(folder: Path, instances: int) -> str:
    from pxr import Sdf

    (folder / "asset.usda").write_text(ASSET)
    layer = Sdf.Layer.CreateNew(str(folder / "scene.usdc"))
    with Sdf.ChangeBlock():
        for k in range(instances):
            path = f"/World/G{k // 100}/I{k % 100}"
            for ancestor in (path.rsplit("/", 2)[0], path.rsplit("/", 1)[0]):
                if not layer.GetPrimAtPath(ancestor):
                    Sdf.CreatePrimInLayer(layer, ancestor).specifier = Sdf.SpecifierDef
            spec = Sdf.CreatePrimInLayer(layer, path)
            spec.specifier, spec.typeName, spec.instanceable = Sdf.SpecifierDef, "Xform", True
            spec.referenceList.Prepend(Sdf.Reference("./asset.usda"))
    layer.Save()
    return str(folder / "scene.usdc")


def phase(name: str, path: str) -> dict:
    from pxr import Usd

    start = time.perf_counter()
    out: dict = {"phase": name}
    if name == "bare":
        stage = Usd.Stage.Open(path)
        out["prims"] = sum(1 for _ in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()))
    else:
        import numpy as np

        from usd_xform.check import check_file, samples, stacks

        if name == "per-proxy":  # every instance proxy read and checked, folded afterwards
            for module in (samples, stacks):
                module.repeated_rows = lambda ctx: np.zeros(len(ctx.xforms), dtype=bool)
        report = check_file(path)
        out["findings"] = len(report.findings)
    out["seconds"] = time.perf_counter() - start
    return out


def run_phase(name: str, path: str) -> dict:
    done = subprocess.run([sys.executable, __file__, "--phase", name, path], capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=10_000)
    parser.add_argument("--phase", nargs=2, metavar=("NAME", "PATH"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.phase:
        print(json.dumps(phase(*args.phase)))
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        path = build(Path(tmp), args.instances)
        results = {name: run_phase(name, path) for name in ("bare", "check", "per-proxy")}
    for r in results.values():
        print(f"{r['phase']:<10} {r['seconds']:8.2f} s  " + (f"{r['prims']} prims" if "prims" in r else f"{r['findings']} findings"))
    bare, check, per_proxy = (results[k]["seconds"] for k in ("bare", "check", "per-proxy"))
    print(f"check / bare = {check / bare:.2f}   per-proxy / check = {per_proxy / check:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
