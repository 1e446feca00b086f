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

Then (d) ``reader``: in one fresh process, the reader's pass (``read_stage`` as the check
calls it) without and with the customData probe, alternated ``--repeat`` times on the
same open stage (best of each): the probe's own cost, less exposed to the machine's
load than whole checks in separate processes.

    python bench/bench_suppressions.py                    # 100,000 Xforms
    python bench/bench_suppressions.py --count 1000000 --repeat 2 --only reader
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
READER = "reader"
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


def reader(path: str, repeat: int) -> dict:
    """Best seconds of the check's ``read_stage`` pass without and with the probe."""
    from operator import methodcaller

    from pxr import Usd

    from usd_xform.check.suppressions import KEY
    from usd_xform.read import open_stage, read_stage

    stage = open_stage(path)
    prims = list(Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()))
    probe = methodcaller("HasCustomDataKey", KEY)
    best = {"without": float("inf"), "with": float("inf"), "probe": float("inf"), "prims": len(prims)}
    for _ in range(repeat):
        for name, key in (("without", None), ("with", KEY)):
            start = time.perf_counter()
            read_stage(stage, samples=True, clips=True, custom_data=key)
            best[name] = min(best[name], time.perf_counter() - start)
        start = time.perf_counter()
        list(map(probe, prims))
        best["probe"] = min(best["probe"], time.perf_counter() - start)
    return best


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
    parser.add_argument("--only", nargs="+", choices=(*PHASES, READER), default=(*PHASES, READER),
                        help="run only these phases")
    parser.add_argument("--phase", nargs=3, metavar=("NAME", "PATH", "JOBS"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.phase:
        name, path, number = args.phase
        print(json.dumps(reader(path, int(number)) if name == READER else phase(name, path, int(number))))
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
        phases = [name for name in PHASES if name in args.only]
        runs: dict[str, list[dict]] = {name: [] for name in phases}
        for _ in range(args.repeat if phases else 0):
            for name in phases:
                runs[name].append(_run(name, inputs[name], args.jobs))
        read = _run(READER, stage, args.repeat) if READER in args.only else None
    print(f"{args.count:,} Xforms, check_file jobs={args.jobs}, best of {args.repeat} fresh processes per phase")
    best = {name: min(results, key=lambda r: r["seconds"]) for name, results in runs.items()}
    base = best["baseline"]["seconds"] if "baseline" in best else None
    for name in phases:
        r = best[name]
        steps = ", ".join(f"{spec.rsplit(':', 1)[1]} {seconds:.3f}" for spec, seconds in r["steps"].items())
        ratio = f" = {r['seconds'] / base:.3f}x baseline" if base else ""
        print(f"  {name:<10}: {r['seconds']:7.2f} s{ratio}; {r['findings']} findings, "
              f"{r['suppressed']} suppressed{'; steps ' + steps if steps else ''}")
        every = ", ".join(f"{run['seconds']:.2f}" for run in runs[name])
        print(f"               all runs: {every}")
    if base and "check" in best:
        print(f"overhead without suppressions (check / baseline): {best['check']['seconds'] / base:.3f}")
    if read is not None:
        extra = read["with"] - read["without"]
        share = f" = {extra / base:.2%} of the baseline check" if base else ""
        print(f"  reader pass, best of {args.repeat} alternated: {read['without']:.2f} s without the probe, "
              f"{read['with']:.2f} s with it: +{extra:.2f} s = {read['with'] / read['without']:.3f}x{share}")
        probe = read["probe"]
        share = f" = {probe / base:.2%} of the baseline check" if base else ""
        print(f"  the probe alone (HasCustomDataKey on {read['prims']:,} prims): {probe:.3f} s = "
              f"{probe / read['without']:.2%} of the reader pass{share}")
    return 0


def _run(name: str, path: Path, number: int) -> dict:
    out = subprocess.run([sys.executable, __file__, "--phase", name, str(path), str(number)],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


if __name__ == "__main__":
    sys.exit(main())
