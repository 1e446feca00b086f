"""Benchmark: a library scan on the local pool next to the same scan on a Dask LocalCluster.

Writes N small files (clean and sheared Xforms, as usda and usdc, a few prims each),
then checks all of them, each file in an isolated worker, under a 600 s time limit:

(a) ``local pool``: :func:`usd_xform.check.check_paths` with ``jobs=W``
(b) ``cluster``:    the same over ``usd_xform.cluster.connect("local:W")`` (W worker
                    processes, one thread each): the first scan (the workers import
                    usd-core and usd-xform on their first task) and a second one

and prints files per second side by side, the ratio (b)/(a), the cluster's start-up,
and checks that the reports are equal.

    python bench/bench_scan.py                      # 1,000 files, W = CPU count
    python bench/bench_scan.py --files 300 --workers 2
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from pxr import Gf, Sdf, Usd, UsdGeom


def build(folder: Path, count: int) -> list[str]:
    """``count`` files: every second one has a sheared matrix op, every third is usdc."""
    files = []
    for i in range(count):
        layer = Sdf.Layer.CreateAnonymous(".usda")
        stage = Usd.Stage.Open(layer)
        root = UsdGeom.Xform.Define(stage, "/World")
        root.AddTranslateOp().Set(Gf.Vec3d(i, 0, 0))
        for j in range(3):
            child = UsdGeom.Xform.Define(stage, f"/World/C{j}")
            child.AddRotateXYZOp().Set(Gf.Vec3f(10 * j, 0, 0))
        if i % 2:
            UsdGeom.Xform.Define(stage, "/World/Sheared").AddTransformOp().Set(Gf.Matrix4d(1, 0, 0, 0, 0.5, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1))
        path = folder / f"asset-{i:05}.{'usdc' if i % 3 == 0 else 'usda'}"
        layer.Export(str(path))
        files.append(str(path))
    return files


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--files", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()

    from usd_xform.check import check_paths
    from usd_xform.cluster import BATCH_FILES, batches, connect
    from usd_xform.isolation import Limits

    limits = Limits(timeout=600)
    with tempfile.TemporaryDirectory(prefix="bench-scan-") as tmp:
        files = build(Path(tmp), args.files)
        start = time.perf_counter()
        local = check_paths(files, jobs=args.workers, limits=limits)
        local_s = time.perf_counter() - start

        start = time.perf_counter()
        with connect(f"local:{args.workers}") as client:
            startup_s = time.perf_counter() - start
            timings = []
            for _ in range(2):
                start = time.perf_counter()
                remote = check_paths(files, limits=limits, client=client)
                timings.append(time.perf_counter() - start)
                if remote != local:
                    raise SystemExit("the cluster's report differs from the local one")
        tasks = len(batches([0.0] * len(files), args.workers))

    rate = args.files / local_s
    print(f"{args.files} files, {args.workers} workers ({os.cpu_count()} CPUs); cluster tasks: {tasks} "
          f"(at most {BATCH_FILES} files each); reports equal")
    print(f"{'':24}{'seconds':>10}{'files/s':>10}{'ratio':>8}")
    print(f"{'local pool':24}{local_s:10.2f}{rate:10.1f}{1.0:8.2f}")
    for name, seconds in zip(("cluster, first scan", "cluster, second scan"), timings):
        print(f"{name:24}{seconds:10.2f}{args.files / seconds:10.1f}{rate and (args.files / seconds) / rate:8.2f}")
    print(f"{'cluster start-up':24}{startup_s:10.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
