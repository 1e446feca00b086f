"""Benchmark: the reader and batched checks against usd-core's own per-prim loop.

Builds usdc stages of 10k (and, with ``--large``, 100k) Xforms in a temporary
directory (mixed op stacks: translate/rotateXYZ/scale, orient, transform, pivots
with ``!invert!``; about 5% time-sampled; random nesting), then times, each phase in
a fresh process so that its peak RSS is its own:

(a) ``bare``:     ``Usd.Stage.Open`` + a traversal collecting the Xformables
(b) ``read``:     ``open_stage`` + ``read_stage`` + ``local()`` + ``world()`` (default time)
(b') ``read+t``:  (b) + finding the time-sampled prims + ``local(t)``/``world(t)`` at one sample
(c) ``loop``:     open + traversal + per prim ``GetLocalTransformation``,
                  ``XformCache.GetLocalToWorldTransform`` and, with Gf calls, the metrics
                  ``matrix_metrics`` computes (shear angle between basis rows, 3x3
                  determinant, handedness, singular, non-finite, projective) of both;
                  also timed: only the four cheapest Gf checks (HasOrthogonalRows3,
                  GetDeterminant3, IsLeftHanded, GetColumn(3))
(d) ``batched``:  open + (b) + ``matrix_metrics`` on the local and world arrays

and prints the per-prim figures and the ratios: (b)/(a) (target <= 2) and the math
alone, (c)'s Gf checks over (d)'s ``matrix_metrics`` (target >= 10).

    python bench/bench_read.py            # 10k
    python bench/bench_read.py --large    # 10k and 100k
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: Fraction of prims whose ops are time-sampled.
ANIMATED = 0.05
SAMPLE_TIMES = (0.0, 12.0, 24.0)


def build(path: str, count: int, seed: int = 0, uniform: bool = False) -> None:
    """Write a usdc stage of ``count`` Xforms under /World with mixed op stacks.

    The scale ops are non-uniform, so most descendants of a rotated, scaled prim get a
    sheared world (a stage that floods ``sheared-world`` findings); with ``uniform``
    every scale op scales its three axes alike, so nothing shears (few findings)."""
    import numpy as np
    from pxr import Gf, Sdf, Vt

    rng = np.random.default_rng(seed)
    layer = Sdf.Layer.CreateNew(path)
    world = Sdf.PrimSpec(layer, "World", Sdf.SpecifierDef, "Xform")
    specs = [world]
    types = Sdf.ValueTypeNames

    def attribute(spec, name, type_name, value, animated):
        attr = Sdf.AttributeSpec(spec, name, type_name)
        if animated:
            for t in SAMPLE_TIMES:
                layer.SetTimeSample(attr.path, t, value)
        else:
            attr.default = value

    with Sdf.ChangeBlock():
        for i in range(count):
            # mostly shallow-and-wide, some deep chains
            parent = specs[int(rng.integers(len(specs)))] if rng.random() < 0.7 else specs[-1]
            spec = Sdf.PrimSpec(parent, f"x{i}", Sdf.SpecifierDef, "Xform")
            animated = rng.random() < ANIMATED
            kind = i % 4
            translate = Gf.Vec3d(*rng.normal(size=3).tolist())
            if kind == 0:
                order = ["xformOp:translate", "xformOp:rotateXYZ", "xformOp:scale"]
                attribute(spec, order[0], types.Double3, translate, animated)
                attribute(spec, order[1], types.Float3, Gf.Vec3f(*(rng.normal(size=3) * 40).tolist()), False)
                scale = rng.uniform(0.5, 2, 3)
                attribute(spec, order[2], types.Float3, Gf.Vec3f(*(scale[:1].repeat(3) if uniform else scale).tolist()),
                          False)
            elif kind == 1:
                order = ["xformOp:translate", "xformOp:orient"]
                q = rng.normal(size=4)
                q /= np.linalg.norm(q)
                attribute(spec, order[0], types.Double3, translate, False)
                attribute(spec, order[1], types.Quatf, Gf.Quatf(*q.tolist()), animated)
            elif kind == 2:
                order = ["xformOp:transform"]
                m = Gf.Matrix4d().SetRotate(Gf.Rotation(Gf.Vec3d(*rng.normal(size=3).tolist()), 30.0))
                attribute(spec, order[0], types.Matrix4d, m.SetTranslateOnly(translate), animated)
            else:
                order = ["xformOp:translate", "xformOp:translate:pivot", "xformOp:rotateXYZ",
                         "!invert!xformOp:translate:pivot"]
                attribute(spec, order[0], types.Double3, translate, False)
                attribute(spec, order[1], types.Float3, Gf.Vec3f(*rng.normal(size=3).tolist()), False)
                attribute(spec, order[2], types.Float3, Gf.Vec3f(*(rng.normal(size=3) * 40).tolist()), animated)
            op_order = Sdf.AttributeSpec(spec, "xformOpOrder", types.TokenArray, variability=Sdf.VariabilityUniform)
            op_order.default = Vt.TokenArray(order)
            specs.append(spec)
    layer.Save()


def gf_metrics(m, Gf, tolerance: float, zero, affine_column) -> tuple:
    """What ``xmath.matrix_metrics`` computes, for one ``Gf.Matrix4d``, with Gf calls:
    shear angle (largest deviation from 90 degrees between basis rows), 3x3
    determinant, handedness, singular (relative volume), non-finite, projective.
    ``zero`` is ``Gf.Matrix4d(0)``, ``affine_column`` ``Gf.Vec4d(0, 0, 0, 1)``."""
    rows = (m.GetRow3(0), m.GetRow3(1), m.GetRow3(2))
    lengths = (rows[0].GetLength(), rows[1].GetLength(), rows[2].GetLength())
    largest_cos = 0.0
    for a, b in ((0, 1), (0, 2), (1, 2)):
        norms = lengths[a] * lengths[b]
        if norms > 0.0:
            largest_cos = max(largest_cos, abs(Gf.Dot(rows[a], rows[b])) / norms)
    shear_angle = math.degrees(math.asin(min(largest_cos, 1.0)))
    determinant = m.GetDeterminant3()
    non_finite = not (m * 0.0 == zero)  # nan and inf entries give nan
    singular = not non_finite and abs(determinant) <= tolerance * max(lengths) ** 3
    handedness = 0 if singular or non_finite else (1 if determinant > 0 else -1)
    projective = m.GetColumn(3) != affine_column
    return shear_angle, determinant, handedness, singular, non_finite, projective


def _xformables(stage):
    from pxr import Usd, UsdGeom

    xformable = UsdGeom.Xformable
    return [p for p in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()) if p.IsA(xformable)]


def phase(name: str, path: str) -> dict:
    """Run one phase in this process: seconds (imports excluded; every phase imports
    the same modules first) and peak RSS, also after the imports alone."""
    from pxr import Gf, Usd, UsdGeom

    from usd_xform.conventions import SINGULAR_TOLERANCE
    from usd_xform.read import open_stage, read_stage
    from usd_xform.xmath import matrix_metrics

    out: dict = {"phase": name, "import_rss_mb": peak_rss_mb()}
    start = time.perf_counter()
    if name == "bare":
        stage = Usd.Stage.Open(path)
        out["prims"] = len(_xformables(stage))
    elif name in ("read", "read+t", "batched"):
        stage = open_stage(path)
        xforms = read_stage(stage)
        local, world = xforms.local(), xforms.world()
        if name == "read+t":
            xforms.local(SAMPLE_TIMES[1])
            xforms.world(SAMPLE_TIMES[1])
            out["animated"] = int(len(xforms.animated))
        out["prims"] = len(xforms)
        if name == "batched":
            math_start = time.perf_counter()
            flagged = 0
            for metrics in (matrix_metrics(local), matrix_metrics(world)):
                flagged += int((metrics.singular | metrics.non_finite | metrics.projective).sum())
            out["math_seconds"] = time.perf_counter() - math_start
            out["flagged"] = flagged
    elif name == "loop":
        stage = Usd.Stage.Open(path)
        prims = _xformables(stage)
        cache = UsdGeom.XformCache()
        matrices = [m for p in prims
                    for m in (UsdGeom.Xformable(p).GetLocalTransformation(), cache.GetLocalToWorldTransform(p))]
        zero, last_column = Gf.Matrix4d(0.0), Gf.Vec4d(0.0, 0.0, 0.0, 1.0)
        math_start = time.perf_counter()
        flagged = 0
        for m in matrices:
            _, _, _, singular, non_finite, projective = gf_metrics(m, Gf, SINGULAR_TOLERANCE, zero, last_column)
            flagged += singular + non_finite + projective
        out["math_seconds"] = time.perf_counter() - math_start
        quick_start = time.perf_counter()
        for m in matrices:  # the cheapest Gf checks: booleans at Gf's own tolerances
            flagged += (not m.HasOrthogonalRows3()) + (abs(m.GetDeterminant3()) < SINGULAR_TOLERANCE) \
                + m.IsLeftHanded() + (m.GetColumn(3) != last_column)
        out["quick_math_seconds"] = time.perf_counter() - quick_start
        out["flagged"] = flagged
        out["prims"] = len(prims)
    else:
        raise ValueError(name)
    out["seconds"] = time.perf_counter() - start
    out["peak_rss_mb"] = peak_rss_mb()
    return out


def add_phase_arguments(parser: argparse.ArgumentParser) -> None:
    """``--repeat`` (runs per phase, the best reported) and the hidden ``--phase NAME PATH``."""
    parser.add_argument("--repeat", type=int, default=2, help="runs per phase; the best is reported")
    parser.add_argument("--phase", nargs=2, metavar=("NAME", "PATH"), help=argparse.SUPPRESS)


def peak_rss_mb() -> float:
    """This process's peak resident set, MiB: ``VmHWM`` of ``/proc/self/status`` (per
    address space, so a fresh exec starts from zero; ``ru_maxrss`` survives fork + exec and
    would report at least the parent's peak)."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_phase_command(name: str, command: list[str], timeout: float | None = None, show_stderr: bool = False,
                      env: dict | None = None) -> dict:
    """Run one benchmark phase as ``command`` (a fresh process printing its result as
    the last line of JSON); past ``timeout`` seconds it is stopped and reported as such."""
    try:
        done = subprocess.run(command, capture_output=True, text=True, check=False, timeout=timeout, env=env)
    except subprocess.TimeoutExpired:
        return {"phase": name, "seconds": float("inf"), "peak_rss_mb": float("nan"), "stopped": f"after {timeout:g} s"}
    if done.returncode != 0:
        raise SystemExit(f"{name} failed ({done.returncode}):\n{done.stderr[-3000:]}")
    if show_stderr:
        print(done.stderr)
    return json.loads(done.stdout.strip().splitlines()[-1])


def print_phase_table(results: dict[str, dict], first: str = "phase", baseline: str = "bare") -> None:
    """One line per phase: seconds, peak RSS and their ratios to the ``baseline`` phase
    (when it ran), then the phase's other figures."""
    base = results.get(baseline)
    time_label, rss_label = f"x {baseline} time", f"x {baseline} RSS"
    width = max(13, len(time_label) + 2)
    print(f"{first:<12}{'seconds':>10}{'peak RSS MiB':>14}{time_label:>{width}}{rss_label:>{width}}  details")
    for name, r in results.items():
        ratio = f"{r['seconds'] / base['seconds']:.2f}" if base else "-"
        rss = f"{r['peak_rss_mb'] / base['peak_rss_mb']:.2f}" if base else "-"
        details = {k: v for k, v in r.items() if k not in ("phase", "seconds", "peak_rss_mb")}
        print(f"{name:<12}{r['seconds']:>10.2f}{r['peak_rss_mb']:>14.0f}{ratio:>{width}}{rss:>{width}}  {details}")


def run_phase(name: str, path: str) -> dict:
    done = subprocess.run([sys.executable, __file__, "--phase", name, path], capture_output=True, text=True,
                          check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--large", action="store_true", help="also run 100k Xforms")
    parser.add_argument("--repeat", type=int, default=3, help="runs per phase; the best is reported")
    parser.add_argument("--phase", nargs=2, metavar=("NAME", "PATH"), help=argparse.SUPPRESS)
    parser.add_argument("--build", nargs=2, metavar=("PATH", "COUNT"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.phase:
        print(json.dumps(phase(*args.phase)))
        return 0
    if args.build:
        build(args.build[0], int(args.build[1]))
        return 0

    sizes = [10_000, 100_000] if args.large else [10_000]
    with tempfile.TemporaryDirectory() as tmp:
        for count in sizes:
            path = str(Path(tmp) / f"xforms_{count}.usdc")
            # in a child, so that the parent stays small
            subprocess.run([sys.executable, __file__, "--build", path, str(count)], check=True)
            names = ("bare", "read", "read+t", "loop", "batched")
            runs: dict[str, list[dict]] = {name: [] for name in names}
            for _ in range(args.repeat):  # interleaved, so that load from elsewhere hits every phase alike
                for name in names:
                    runs[name].append(run_phase(name, path))
            results = {name: min(found, key=lambda r: r["seconds"]) for name, found in runs.items()}
            n = results["bare"]["prims"]
            print(f"\n{count} Xforms ({n} Xformables incl. /World; {results['read+t']['animated']} time-sampled)")
            print(f"{'phase':<10} {'total s':>9} {'us/prim':>9} {'math s':>9} {'peak RSS MB':>12} {'(imports)':>10}")
            for name, r in results.items():
                math = f"{r['math_seconds']:9.4f}" if "math_seconds" in r else f"{'':9}"
                print(f"{name:<10} {r['seconds']:9.3f} {r['seconds'] / n * 1e6:9.2f} {math} "
                      f"{r['peak_rss_mb']:12.1f} {r['import_rss_mb']:10.1f}")
            bare, read, loop, batched = (results[k] for k in ("bare", "read", "loop", "batched"))
            ratios = [
                ("read / bare open+traversal", read["seconds"] / bare["seconds"], "target <= 2"),
                ("read+t / bare open+traversal", results["read+t"]["seconds"] / bare["seconds"], ""),
                ("Gf loop, same metrics / matrix_metrics", loop["math_seconds"] / batched["math_seconds"],
                 "target >= 10"),
                ("Gf loop, 4 boolean checks / matrix_metrics", loop["quick_math_seconds"] / batched["math_seconds"],
                 ""),
                ("loop (read + checks) / batched (read + checks)", loop["seconds"] / batched["seconds"], ""),
            ]
            for label, ratio, target in ratios:
                print(f"{label:<48} {ratio:8.2f}x  {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
