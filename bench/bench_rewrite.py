"""Benchmark: rewrite K targets on a stage of N Xforms.

In memory (the default): times (CPU time of this process, so that other load on the
machine does not count) :func:`usd_xform.rewrite.rewrite_stage` (preserve op form:
exact solve of each prim's stack, verification by usd-core, report) against a bare
usd-core loop doing the least a rewrite can do (parent world from an XformCache,
``world * parent^-1`` with Gf, one ``xformOp:transform`` per prim), both on fresh
in-memory copies of the same stage, and prints both and the ratio.

    .venv/bin/python bench/bench_rewrite.py [N] [K]      (defaults 10000 and 1000)

On a file (``--file``, e.g. the usdc ``bench_scale.py --keep`` builds): runs, each in a
fresh process, the bare usd-core open (``Usd.Stage.Open`` + traversal, the baseline),
what any edit of the file costs in usd-core whatever the edit (reading the root layer;
saving it in place after one edit; exporting it to a new file), and
:func:`usd_xform.rewrite.rewrite_file` of K world targets (``bench_scale.py``'s: the
``Left`` prims spread over the stage) in each edit mode, and prints wall and CPU
seconds and the peak resident memory (VmHWM) of each, with ratios to the bare open.

    .venv/bin/python bench/bench_rewrite.py --file STAGE.usdc [--targets K] [--modes output overlay in_place]

Every tenth prim (``--every N``): builds ``bench_read.py``'s stage of ``--count`` Xforms
(default 100,000: random nesting, so many targets have targeted ancestors, and
non-uniform scales, so many parents' worlds are sheared) and rewrites every N-th
Xformable (default 10, 10,000 targets) onto a world matrix (a random rotation, scale 2,
a random translation), written as usdc, next to the bare usd-core open in a fresh
process each; then verifies every target's world with usd-core (``XformCache``).

    .venv/bin/python bench/bench_rewrite.py --every 10 [--count 100000] [--keep DIR] [--mode overlay] [--floors]

``--mode`` picks the edit mode of that rewrite (output, the default, overlay or in_place);
``--floors`` adds usd-core's own floor of that mode (``edit_floors.py``: open + save with
nothing edited, open + one edit + save, open + an edit of each target's prim + save: the
floor of any rewrite of that many prims), next to the bare open.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_read import _xformables, peak_rss_mb, print_phase_table, run_phase_command  # noqa: E402
from bench_read import build as build_nested  # noqa: E402
from edit_floors import FLOOR_MODES, floor_phase, floor_phases, is_floor_phase, print_cpu_ratios, print_floors  # noqa: E402

from usd_xform.rewrite import rewrite_stage  # noqa: E402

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
    return world_targets([str(p.GetPath()) for p in stage.Traverse() if p.GetName().startswith("X")][:k])


def world_targets(paths: list[str]) -> dict:
    """A world target per path: a random rotation, uniform scale 2, a random translation."""
    rng = np.random.default_rng(1)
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


def in_memory(n: int, k: int) -> None:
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


# -- on a file, one phase per process ---------------------------------------------------


def scale_targets(stage_path: str, k: int) -> dict:
    """``bench_scale.py``'s rewrite targets: K ``Left`` prims spread over the stage,
    each moved to x = its index (the stage's prim count is read from its name)."""
    count = int("".join(c for c in os.path.basename(stage_path) if c.isdigit()))
    pairs, group = count // 2, 500
    picks = range(0, pairs, max(1, pairs // k))[:k]
    return {"targets": [{"prim": f"/World/G{i // group}/Left{i}",
                         "world": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [float(i), 1.0, 2.0, 1]]}
                        for i in picks]}


def _work_files(stage_path: str) -> dict[str, str]:
    """The files the phases write, beside the stage (as ``bench_scale.py`` writes its
    outputs: no asset path needs re-anchoring)."""
    stem, suffix = os.path.splitext(stage_path)
    return {name: f"{stem}.bench-{name}{suffix}" for name in ("copy", "exported", "output", "overlay")}


def run_phase(name: str, stage_path: str, k: int) -> dict:
    """One phase in this process: wall and CPU seconds, peak memory."""
    from usd_xform.rewrite import rewrite_file

    files = _work_files(stage_path)
    if name in ("layer-save", "in_place"):
        shutil.copyfile(stage_path, files["copy"])  # not timed
    result = {"phase": name}
    wall, cpu = time.perf_counter(), time.process_time()
    if name == "bare":
        stage = Usd.Stage.Open(stage_path)
        result["xformables"] = sum(1 for p in stage.Traverse() if p.IsA(UsdGeom.Xformable))
    elif name == "layer-open":
        Sdf.Layer.FindOrOpen(stage_path)
    elif name == "layer-save":
        layer = Sdf.Layer.FindOrOpen(files["copy"])
        layer.GetPrimAtPath("/World").SetInfo("comment", "edited")
        layer.Save()
    elif name == "layer-export":
        Sdf.Layer.FindOrOpen(stage_path).Export(files["exported"])
    else:
        spec = scale_targets(stage_path, k)
        if name == "in_place":
            report = rewrite_file(files["copy"], spec, mode="in_place")
        else:
            report = rewrite_file(stage_path, spec, output=files[name], mode=name)
        result["targets"] = len(report.targets)
        result["max_residual"] = report.max_residual_world_error
    result["seconds"] = time.perf_counter() - wall
    result["cpu"] = time.process_time() - cpu
    result["peak_mb"] = peak_rss_mb()
    return result


def on_file(stage_path: str, k: int, modes: list[str]) -> None:
    phases = ["bare", "layer-open", "layer-save", "layer-export", *modes]
    size = os.path.getsize(stage_path) / 2**20
    print(f"stage {stage_path} ({size:.0f} MiB), {k} world targets; each phase in a fresh process")
    print(f"{'phase':<14}{'wall s':>9}{'cpu s':>9}{'peak MiB':>10}{'x bare cpu':>12}{'x bare MiB':>12}")
    base = None
    try:
        for name in phases:
            done = subprocess.run([sys.executable, __file__, "--phase", name, "--file", stage_path,
                                   "--targets", str(k)], capture_output=True, text=True, check=False)
            if done.returncode != 0:
                raise SystemExit(f"{name} failed ({done.returncode}):\n{done.stderr[-3000:]}")
            r = json.loads(done.stdout.strip().splitlines()[-1])
            base = base or r
            extra = f"  max residual {r['max_residual']:.2g}" if "max_residual" in r else ""
            print(f"{name:<14}{r['seconds']:>9.2f}{r['cpu']:>9.2f}{r['peak_mb']:>10.0f}"
                  f"{r['cpu'] / base['cpu']:>12.2f}{r['peak_mb'] / base['peak_mb']:>12.2f}{extra}", flush=True)
    finally:
        for path in _work_files(stage_path).values():
            if os.path.exists(path):
                os.remove(path)


# -- every N-th prim of a nested stage -----------------------------------------------


def every_phase(name: str, stage_path: str, targets_path: str, out_dir: str, mode: str = "output") -> dict:
    """One phase of the every-N-th run in this process (``mode``: the rewrite's edit
    mode): seconds and peak memory."""
    from usd_xform.rewrite import rewrite_file

    result: dict = {"phase": name}
    start, cpu = time.perf_counter(), time.process_time()
    if name == "bare":
        result["xformables"] = len(_xformables(Usd.Stage.Open(stage_path)))
    elif is_floor_phase(name):
        return {"phase": name, **floor_phase(name, stage_path), "peak_rss_mb": peak_rss_mb()}
    elif name == "rewrite":
        output = os.path.join(out_dir, f"rewritten-{mode}.usdc")
        if mode == "in_place":
            shutil.copyfile(stage_path, output)  # not timed: the input stands in for itself
            start, cpu = time.perf_counter(), time.process_time()
            report = rewrite_file(output, targets_path, mode="in_place")
        else:
            report = rewrite_file(stage_path, targets_path, output=output, mode=mode)
        result["seconds"] = time.perf_counter() - start
        result["cpu_seconds"] = time.process_time() - cpu
        result["peak_rss_mb"] = peak_rss_mb()
        result["targets"] = len(report.targets)
        result["forms"] = dict(sorted({f: sum(r.op_form == f for r in report.targets)
                                       for f in {r.op_form for r in report.targets}}.items()))
        result["max_residual"] = report.max_residual_world_error
        result["max_xformcache_error"] = _verify(output, targets_path)
        result["output_mb"] = round(os.path.getsize(output) / 1e6, 2)  # an edited crate: as compact as an export
        result["input_mb"] = round(os.path.getsize(stage_path) / 1e6, 2)
        return result
    else:
        raise ValueError(name)
    result["seconds"] = time.perf_counter() - start
    result["cpu_seconds"] = time.process_time() - cpu
    result["peak_rss_mb"] = peak_rss_mb()
    return result


def _verify(output: str, targets_path: str) -> float:
    """Largest |XformCache world - target| over the targets of the written file (an
    overlay composes with the input it sublayers)."""
    with open(targets_path) as f:
        spec = json.load(f)["targets"]
    stage = Usd.Stage.Open(output)
    cache = UsdGeom.XformCache()
    return max(float(np.abs(np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath(t["prim"])))
                            - np.array(t["world"])).max()) for t in spec)


def every_nth(count: int, every: int, keep: str | None, mode: str = "output", floors: bool = False) -> None:
    import tempfile

    work = keep or tempfile.mkdtemp(prefix="usd-xform-rewrite-")
    os.makedirs(work, exist_ok=True)
    stage_path = os.path.join(work, f"nested{count}.usdc")
    if not os.path.exists(stage_path):
        build_nested(stage_path, count)
    targets_path = os.path.join(work, f"nested{count}-every{every}.json")
    if not os.path.exists(targets_path):
        paths = [str(p.GetPath()) for p in _xformables(Usd.Stage.Open(stage_path))][1::every]
        with open(targets_path, "w") as f:
            json.dump(world_targets(paths), f)
    results = {}
    with open(targets_path) as f:
        edits = len(json.load(f)["targets"])
    for name in ("bare", "rewrite", *(floor_phases(mode, edits) if floors else ())):
        command = [sys.executable, __file__, "--every-phase", name, "--file", stage_path,
                   "--targets-file", targets_path, "--out", work, "--mode", mode]
        results[name] = run_phase_command(name, command)
    print(f"stage {stage_path}: {count} Xforms, every {every}th Xformable a world target ({mode}); "
          f"each phase in a fresh process; load average {os.getloadavg()[0]:.2f} (1 min) after them")
    print_phase_table(results)
    print_cpu_ratios(results)
    if floors:
        print_floors(results, modes=[mode])
    if not keep:
        print(f"(work files in {work}; remove when done)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sizes", nargs="*", type=int, help="N and K of the in-memory run (10000 1000)")
    parser.add_argument("--file", help="a USD file to run the file phases on")
    parser.add_argument("--targets", type=int, default=1000, help="K world targets on --file (default 1000)")
    parser.add_argument("--modes", nargs="*", default=["output", "overlay", "in_place"])
    parser.add_argument("--every", type=int, help="rewrite every N-th Xformable of a nested stage")
    parser.add_argument("--count", type=int, default=100_000, help="Xforms of the --every stage (100,000)")
    parser.add_argument("--keep", metavar="DIR", help="build the --every stage in DIR and keep it")
    parser.add_argument("--mode", default="output", choices=FLOOR_MODES, help="edit mode of the --every rewrite (output)")
    parser.add_argument("--floors", action="store_true",
                        help="also time usd-core's floor of --mode on the --every stage (edit_floors.py)")
    parser.add_argument("--phase", help=argparse.SUPPRESS)
    parser.add_argument("--every-phase", help=argparse.SUPPRESS)
    parser.add_argument("--targets-file", help=argparse.SUPPRESS)
    parser.add_argument("--out", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.every_phase:
        print(json.dumps(every_phase(args.every_phase, args.file, args.targets_file, args.out, args.mode)))
    elif args.every:
        every_nth(args.count, args.every, args.keep, args.mode, args.floors)
    elif args.phase:
        print(json.dumps(run_phase(args.phase, args.file, args.targets)))
    elif args.file:
        on_file(args.file, args.targets, args.modes)
    else:
        in_memory(*(args.sizes + [10000, 1000][len(args.sizes):]))


if __name__ == "__main__":
    main()
