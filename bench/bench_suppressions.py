"""Suppressions benchmark: what reading ``usdXform:ignore`` costs a check.

Stage: bench_scale's generated Xforms (``/World/G<g>/{Left,Right}<i>``, 1 in 100 sheared,
1 in 20 time-sampled), usdc.  Every phase runs ``check_file`` (every default rule,
``--jobs`` processes) in its own fresh process, phases interleaved ``--repeat`` times
(best of each):

(a) ``baseline``:   the check without suppressions: the reader's customData probe and
                    the matching turned off (the engine as it was before them)
(b) ``check``:      the check as shipped, on the same stage (no suppressions in it):
                    the overhead that every check pays
(c) ``suppressed``: the check of a layer sublayering the stage and adding, on every
                    group prim ``/World/G<g>``, ``usdXform:ignore = ["XF001", "XF014"]``
                    (XF014 suppresses nothing there: one unused-suppression finding
                    per group); its sheared-local findings are suppressed

Prints seconds, the time inside the suppression steps (reading the entries, matching,
unused-suppression) and the ratios (b)/(a), (c)/(a); target: (b)/(a) near 1.

    python bench/bench_suppressions.py                    # 100,000 Xforms
    python bench/bench_suppressions.py --count 1000000 --repeat 1
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_scale import GROUP, build  # noqa: E402

PHASES = ("baseline", "check", "suppressed")
#: The suppression steps timed inside ``check_file``, as ``module:name``.
STEPS = ("usd_xform.check.engine:read_suppressions", "usd_xform.check.suppressions:Suppressions.apply",
         "usd_xform.check.rules.xf025_unused_suppression:_entries")


def write_overlay(path: str, stage_path: str, count: int) -> None:
    """A layer sublayering ``stage_path`` with entries on every group prim."""
    from pxr import Sdf, Vt

    layer = Sdf.Layer.CreateNew(path)
    layer.subLayerPaths.append(stage_path)
    world = Sdf.PrimSpec(layer, "World", Sdf.SpecifierOver)
    for g in range((count // 2 + GROUP // 2 - 1) // (GROUP // 2)):
        group = Sdf.PrimSpec(world, f"G{g}", Sdf.SpecifierOver)
        group.customData = {"usdXform": {"ignore": Vt.StringArray(["XF001", "XF014"])}}
    layer.Save()


def _timed(spec: str, timings: dict) -> None:
    import importlib

    module_name, qualified = spec.split(":")
    owner = importlib.import_module(module_name)
    *parents, attr = qualified.split(".")
    for parent in parents:
        owner = getattr(owner, parent)
    call = getattr(owner, attr)

    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return call(*args, **kwargs)
        finally:
            timings[spec] = timings.get(spec, 0.0) + time.perf_counter() - start

    setattr(owner, attr, timed)


def phase(name: str, path: str, jobs: int) -> dict:
    """Run one phase in this process; seconds of ``check_file`` after the imports."""
    from usd_xform.check import check_file, engine
    from usd_xform.check.suppressions import Suppressions

    import usd_xform.mirror.api  # noqa: F401  (asymmetric-pair imports it on first use: a constant)

    if name == "baseline":
        engine.SUPPRESSIONS_KEY = None  # no probe in the reader's pass
        engine.read_suppressions = lambda prims: Suppressions()
    timings: dict = {}
    if name != "baseline":
        for spec in STEPS:
            _timed(spec, timings)
    start = time.perf_counter()
    report = check_file(path, jobs=jobs)
    seconds = time.perf_counter() - start
    if report.error:
        raise SystemExit(report.error)
    return {"seconds": seconds, "findings": len(report.findings), "suppressed": len(report.suppressed),
            "steps": timings}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, default=100_000, help="Xforms in the stage (default 100000)")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each phase, best kept (default 3)")
    parser.add_argument("--jobs", type=int, default=1, help="check_file jobs (default 1)")
    parser.add_argument("--keep", metavar="DIR", help="build (or reuse) the stages in DIR")
    parser.add_argument("--phase", nargs=3, metavar=("NAME", "PATH", "JOBS"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.phase:
        print(json.dumps(phase(args.phase[0], args.phase[1], int(args.phase[2]))))
        return 0
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(args.keep or scratch)
        folder.mkdir(parents=True, exist_ok=True)
        stage, overlay = folder / f"xforms{args.count}.usdc", folder / f"ignore{args.count}.usda"
        if not stage.exists():
            build(str(stage), args.count)
        if not overlay.exists():
            write_overlay(str(overlay), stage.name, args.count)
        inputs = {"baseline": stage, "check": stage, "suppressed": overlay}
        runs: dict[str, list[dict]] = {name: [] for name in PHASES}
        for _ in range(args.repeat):
            for name in PHASES:
                out = subprocess.run([sys.executable, __file__, "--phase", name, str(inputs[name]), str(args.jobs)],
                                     capture_output=True, text=True, check=True)
                runs[name].append(json.loads(out.stdout))
    best = {name: min(results, key=lambda r: r["seconds"]) for name, results in runs.items()}
    base = best["baseline"]["seconds"]
    print(f"{args.count:,} Xforms, check_file jobs={args.jobs}, best of {args.repeat} fresh processes per phase")
    for name in PHASES:
        r = best[name]
        steps = ", ".join(f"{spec.rsplit(':', 1)[1]} {seconds:.3f}" for spec, seconds in r["steps"].items())
        print(f"  {name:<10}: {r['seconds']:7.2f} s = {r['seconds'] / base:.3f}x baseline; {r['findings']} findings, "
              f"{r['suppressed']} suppressed{'; steps ' + steps if steps else ''}")
        every = ", ".join(f"{run['seconds']:.2f}" for run in runs[name])
        print(f"               all runs: {every}")
    print(f"overhead without suppressions (check / baseline): {best['check']['seconds'] / base:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
