"""The metrics pass of the units rules (XF021-XF023) against the whole check, on a shot
of 1,000 references.

    python bench/bench_units.py [--references 1000] [--assets 10] [--repeat 3]

The shot (metres, Y-up) references ``--assets`` assets (centimetres, half of them
Z-up, 20 prims each) ``--references`` times, half of the prims with the corrective;
the references are nested one level (each asset also references a part in metres).
Each figure is the best of ``--repeat`` fresh processes, each importing usd-xform and opening the shot first
(not timed): the baseline is ``check_stage`` with the default rules (which include the
metrics pass), the figure ``read_metrics`` plus the judgement of every mismatched arc
(:func:`usd_xform.check.units.judge`, given the prims' locals the check has read by then,
``read_stage``, not timed).  The target: the pass is below 10% of the check.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from pxr import Gf, Usd, UsdGeom

TIMED = r"""
import json, sys, time
from usd_xform.check import all_rules, check_stage
from usd_xform.check.units import judge
from usd_xform.read import open_stage, read_stage
from usd_xform.read.metrics import read_metrics
all_rules()
stage = open_stage(sys.argv[1])
xforms = read_stage(stage, samples=True) if sys.argv[2] == "metrics" else None
start = time.perf_counter()
if sys.argv[2] == "metrics":
    count = len(judge(read_metrics(stage), xforms).arcs)
else:
    count = len(check_stage(stage, sys.argv[1]))
print(json.dumps({"seconds": time.perf_counter() - start, "count": count}))
"""


def write_shot(folder: Path, references: int, assets: int) -> Path:
    part = Usd.Stage.CreateNew(str(folder / "part.usda"))
    part.SetMetadata("metersPerUnit", 1.0)
    part.SetDefaultPrim(UsdGeom.Xform.Define(part, "/Part").GetPrim())
    UsdGeom.Cube.Define(part, "/Part/Geo")
    part.Save()
    for a in range(assets):
        stage = Usd.Stage.CreateNew(str(folder / f"asset{a}.usda"))
        stage.SetMetadata("metersPerUnit", 0.01)
        stage.SetMetadata("upAxis", "Z" if a % 2 else "Y")
        root = UsdGeom.Xform.Define(stage, "/Asset")
        stage.SetDefaultPrim(root.GetPrim())
        for k in range(18):
            UsdGeom.Xform.Define(stage, f"/Asset/G{k}").AddTranslateOp().Set(Gf.Vec3d(k, 0, 0))
        nested = UsdGeom.Xform.Define(stage, "/Asset/Part")
        nested.GetPrim().GetReferences().AddReference("./part.usda")
        nested.AddScaleOp(UsdGeom.XformOp.PrecisionDouble, "unitsResolve").Set(Gf.Vec3d(100, 100, 100))
        stage.Save()
    shot = Usd.Stage.CreateNew(str(folder / "shot.usda"))
    shot.SetMetadata("metersPerUnit", 1.0)
    UsdGeom.Xform.Define(shot, "/Shot")
    for i in range(references):
        xform = UsdGeom.Xform.Define(shot, f"/Shot/R{i}")
        xform.GetPrim().GetReferences().AddReference(f"./asset{i % assets}.usda")
        xform.AddTranslateOp().Set(Gf.Vec3d(i, 0, 0))
        if i % 2:
            xform.AddScaleOp(UsdGeom.XformOp.PrecisionDouble, "unitsResolve").Set(Gf.Vec3d(0.01, 0.01, 0.01))
    shot.Save()
    return folder / "shot.usda"


def timed(shot: Path, what: str, repeat: int) -> dict:
    runs = [json.loads(subprocess.run([sys.executable, "-c", TIMED, str(shot), what], capture_output=True, text=True,
                                      check=True).stdout) for _ in range(repeat)]
    return min(runs, key=lambda r: r["seconds"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--references", type=int, default=1000)
    parser.add_argument("--assets", type=int, default=10)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        shot = write_shot(Path(tmp), args.references, args.assets)
        check = timed(shot, "check", args.repeat)
        metrics = timed(shot, "metrics", args.repeat)
    print(f"shot: {args.references} references to {args.assets} assets ({args.references * 21} prims)")
    print(f"check (baseline, default rules): {check['seconds'] * 1e3:8.1f} ms, {check['count']} findings")
    print(f"metrics pass (read + judge):     {metrics['seconds'] * 1e3:8.1f} ms, {metrics['count']} mismatched arcs")
    print(f"ratio metrics / check: {metrics['seconds'] / check['seconds']:.3f} (target < 0.10)")


if __name__ == "__main__":
    main()
