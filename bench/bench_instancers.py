"""Benchmark: PointInstancer checking throughput next to the bare array read.

Writes a usdc stage holding one PointInstancer of N instances (positions, half
``orientations`` normalized then rounded as exporters write them, scales, protoIndices;
clean data, so the check finds nothing), under a parent that is either uniformly
scaled (``plain``: the instance worlds cannot be sheared, the closed forms decide
everything) or non-uniformly scaled (``stretched``: every instance's world matrix is
built and measured).  Then times, each in a fresh process:

(a) ``read``:   ``np.asarray(attr.Get())`` of the four arrays (usd-core maps the file:
                no value is touched yet)
(b) ``touch``:  (a), then one float64 sum over every array: every byte read from the
                file and converted once, the least any check must do
(c) ``check``:  the per-instance pass of ``usd_xform.check`` (``instance_checks``: every
                instancer rule's data, the arrays read by it) on a context read first
                (``setup``: the stage's prims, the instancers' metadata; per prim, not
                per instance, and timed apart), and ``check_file`` whole

and prints instances/s of each and the ratios (c)/(b) and (c)/(a).

    python bench/bench_instancers.py                       # 1M and 10M instances
    python bench/bench_instancers.py --count 1000000 --parent plain
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_read import add_phase_arguments, peak_rss_mb, run_phase_command  # noqa: E402  (shared)

ARRAYS = ("positions", "orientations", "scales", "protoIndices")


def build(path: str, count: int, parent: str) -> None:
    import numpy as np
    from pxr import Gf, Usd, UsdGeom, Vt

    rng = np.random.default_rng(0)
    stage = Usd.Stage.CreateNew(path)
    world = UsdGeom.Xform.Define(stage, "/World")
    world.AddScaleOp().Set(Gf.Vec3f(2, 2, 2) if parent == "plain" else Gf.Vec3f(1, 3, 1))
    inst = UsdGeom.PointInstancer.Define(stage, "/World/Trees")
    UsdGeom.Xform.Define(stage, "/World/Trees/Tree")
    inst.CreatePrototypesRel().SetTargets(["/World/Trees/Tree"])
    chunk = 1 << 22
    q = np.empty((count, 4), dtype=np.float16)
    for start in range(0, count, chunk):  # normalized in float64, then rounded to half
        part = rng.normal(size=(min(chunk, count - start), 4))
        q[start:start + len(part)] = part / np.linalg.norm(part, axis=1, keepdims=True)
    if parent == "stretched":
        q[:] = (1, 0, 0, 0)  # unrotated: a stretched world shears none of them, but every one is measured
    inst.CreateOrientationsAttr(Vt.QuathArray.FromNumpy(q))
    del q
    inst.CreatePositionsAttr(Vt.Vec3fArray.FromNumpy(rng.random((count, 3), dtype=np.float32) * 100))
    inst.CreateScalesAttr(Vt.Vec3fArray.FromNumpy(rng.uniform(0.5, 2.0, (count, 3)).astype(np.float32)))
    inst.CreateProtoIndicesAttr(Vt.IntArray.FromNumpy(np.zeros(count, dtype=np.int32)))
    stage.Save()


def phase(name: str, path: str) -> dict:
    import numpy as np
    import numpy.ma  # noqa: F401  (np.unique imports it on first use: an import, not checking)

    from usd_xform.check import check_file
    from usd_xform.check.engine import read_geom_binds, read_instancers, read_skeletons, read_stage
    from usd_xform.check.instances import instance_checks
    from usd_xform.check.rules import CheckContext
    from usd_xform.read import open_stage

    stage = open_stage(path)
    prim = stage.GetPrimAtPath("/World/Trees")
    out: dict = {"phase": name}
    start = time.perf_counter()
    if name in ("read", "touch"):
        arrays = [np.asarray(prim.GetAttribute(a).Get()) for a in ARRAYS]
        if name == "touch":
            out["sum"] = float(sum(a.sum(dtype=np.float64) for a in arrays))
        out["instances"] = len(arrays[-1])
    elif name == "check":
        xforms = read_stage(stage)
        ctx = CheckContext(file=path, stage=stage, xforms=xforms, skeletons=read_skeletons(stage, xforms.skeleton_prims),
                           instancers=read_instancers(stage, xforms.instancer_prims),
                           geom_binds=read_geom_binds(stage, xforms.skel_root_prims))
        out["setup_seconds"] = time.perf_counter() - start
        start = time.perf_counter()
        found = instance_checks(ctx)
        out["instances"] = found.instances
        out["hits"] = sum(h.total for h in found.hits.values()) + len(found.sheared) + len(found.mismatches)
        out["seconds"] = time.perf_counter() - start
        start = time.perf_counter()
        report = check_file(path)
        out["check_file_seconds"] = time.perf_counter() - start
        out["findings"] = len(report.findings)
        out["peak_rss_mb"] = peak_rss_mb()
        return out
    else:
        raise ValueError(name)
    out["seconds"] = time.perf_counter() - start
    out["peak_rss_mb"] = peak_rss_mb()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, action="append", help="instances (repeatable; default 1M and 10M)")
    parser.add_argument("--parent", choices=("plain", "stretched"), action="append",
                        help="instancer parent (repeatable; default both)")
    add_phase_arguments(parser)
    args = parser.parse_args(argv)
    if args.phase:
        print(json.dumps(phase(*args.phase)))
        return 0
    for count in args.count or (1_000_000, 10_000_000):
        for parent in args.parent or ("plain", "stretched"):
            with tempfile.TemporaryDirectory() as tmp:
                path = str(Path(tmp) / f"instancer_{count}.usdc")
                build(path, count, parent)
                best = {name: min((run_phase_command(name, [sys.executable, __file__, "--phase", name, path]) for _ in range(args.repeat)), key=lambda r: r["seconds"])
                        for name in ("read", "touch", "check")}
            read, touch, check = best["read"], best["touch"], best["check"]
            assert check["instances"] == count and check["hits"] == 0 and check["findings"] == 0, check

            def rate(r):
                return f"{count / r['seconds'] / 1e6:8.1f} M instances/s ({r['seconds']:.3f} s)"

            print(f"{count:,} instances, usdc, {parent} parent")
            print(f"  (a) read  (np.asarray of Get)   : {rate(read)}")
            print(f"  (b) read + touch every value    : {rate(touch)}")
            print(f"  (c) check (every instancer rule): {rate(check)}, peak {check['peak_rss_mb']:.0f} MB; "
                  f"setup {check['setup_seconds']:.3f} s, check_file whole {check['check_file_seconds']:.2f} s")
            print(f"  ratio (c)/(b) {check['seconds'] / touch['seconds']:.2f}, (c)/(a) {check['seconds'] / read['seconds']:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
