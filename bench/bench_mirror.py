"""Mirror benchmark: ``mirror_file`` on the scale stage of ``bench_scale.py`` (left onto
right, plane yz, behavior) next to the bare usd-core open, batched and, as the baseline
of the same run, prim by prim (every target through ``author_local``); and the
``asymmetric-pair`` rule's rig measurement (``find_rigs`` + ``measure_rig``) and
``check --select asymmetric-pair``.

Every phase runs in a fresh process and reports its own seconds and peak RSS
(``VmHWM`` from ``/proc/self/status``).

    python bench/bench_mirror.py --count 100000 --keep /tmp/k100          # bare, mirror, measure, check
    python bench/bench_mirror.py --count 100000 --only bare mirror per-prim  # with the per-prim baseline
    python bench/bench_mirror.py --count 1000000 --only bare mirror --keep /tmp/k1m
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_read import peak_rss_mb, print_phase_table, run_phase_command  # noqa: E402
from bench_scale import build  # noqa: E402

PHASES = ("bare", "mirror", "per-prim", "measure", "check")


def phase(name: str, path: str, out_dir: str) -> dict:
    """Run one phase in this process."""
    from pxr import Usd, UsdGeom

    from usd_xform.check import check_file
    from usd_xform.check.options import CheckOptions
    from usd_xform.edits import batch
    from usd_xform.mirror.api import MirrorOptions, find_rigs, measure_rig, mirror_file
    from usd_xform.read import open_stage, read_stage

    result: dict = {"phase": name}
    options = MirrorOptions(plane="yz", mode="behavior", source="left", geometric=False)
    start = time.perf_counter()
    if name == "bare":
        stage = Usd.Stage.Open(path)
        result["xformables"] = sum(1 for p in stage.Traverse() if p.IsA(UsdGeom.Xformable))
    elif name in ("mirror", "per-prim"):
        if name == "per-prim":
            batch._plan = lambda *args: None  # every target through author_local
        report = mirror_file(path, options, output=os.path.join(out_dir, f"{name}.usdc"), mode="output")
        rig = report.rigs[0]
        result.update(pairs=len(rig.pairs), written=len(rig.written), residual=rig.residual, notes=len(rig.notes))
    elif name == "measure":
        stage = open_stage(path)
        xforms = read_stage(stage)
        opened = time.perf_counter()
        rig = find_rigs(stage, options, xforms=xforms, skeletons=[])[0]
        measure = measure_rig(rig, MirrorOptions(angle_tolerance=1.0, geometric=False))  # as asymmetric-pair
        result.update(open_read_seconds=opened - start, measure_seconds=time.perf_counter() - opened,
                      pairs=len(measure.pairing.pairs))
    elif name == "check":
        report = check_file(path, CheckOptions(select=["asymmetric-pair"]))
        result["findings"] = len(report.findings)
    else:
        raise ValueError(name)
    result["seconds"] = time.perf_counter() - start
    result["peak_rss_mb"] = peak_rss_mb()
    return result


def run_phase(name: str, path: str, out_dir: str, timeout: float) -> dict:
    command = [sys.executable, __file__, "--phase", name, "--stage", path, "--out", out_dir]
    return run_phase_command(name, command, timeout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, default=100_000, help="Xforms in the stage (default 100,000)")
    parser.add_argument("--only", nargs="*", default=["bare", "mirror", "measure", "check"], choices=PHASES)
    parser.add_argument("--keep", metavar="DIR", help="build the stage in DIR and keep it (reused when present)")
    parser.add_argument("--phase-timeout", type=float, default=3600)
    parser.add_argument("--phase", help=argparse.SUPPRESS)
    parser.add_argument("--stage", help=argparse.SUPPRESS)
    parser.add_argument("--out", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.phase:
        print(json.dumps(phase(args.phase, args.stage, args.out)))
        return

    import tempfile

    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="usd-xform-mirror-"))
    work.mkdir(parents=True, exist_ok=True)
    stage = work / f"scale{args.count}.usdc"
    if not stage.exists():
        build(str(stage), args.count)
    results = {name: run_phase(name, str(stage), str(work), args.phase_timeout) for name in PHASES if name in args.only}
    print_phase_table(results)
    if "mirror" in results and "per-prim" in results:
        print(f"batched mirror speed-up over per-prim: {results['per-prim']['seconds'] / results['mirror']['seconds']:.1f}x")
    if not args.keep:
        print(f"(work files in {work}; remove when done)")


if __name__ == "__main__":
    main()
