"""Benchmark: ``check_file`` on a 100k-Xform stage next to a bare usd-core open + traversal.

Builds the stage of ``bench_read.py`` (mixed op stacks: translate/rotateXYZ/scale,
orient, transform, pivots with ``!invert!``; about 5% time-sampled; random nesting, so
non-uniform scales shear most descendants), then times, each in a fresh process:

(a) ``bare``:   ``Usd.Stage.Open`` + a traversal collecting the Xformables
(b) ``check``:  ``usd_xform.check.check_file`` with every rule (findings built, layers
                attached), and inside it the time of the reading (open, ``read_stage``,
                ``read_skeletons``) and of each rule

and prints both, the findings, and the ratio (b)/(a) (target <= 2).

    python bench/bench_check.py               # 100k Xforms
    python bench/bench_check.py --count 10000
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_read import _xformables, add_phase_arguments, build, peak_rss_mb, run_phase_command  # noqa: E402  (shared)


def phase(name: str, path: str) -> dict:
    """Run one phase in this process: seconds and peak RSS."""
    from pxr import Usd

    out: dict = {"phase": name}
    start = time.perf_counter()
    if name == "bare":
        stage = Usd.Stage.Open(path)
        out["prims"] = len(_xformables(stage))
    elif name == "check":
        from usd_xform.check import CheckOptions, check_file
        from usd_xform.check import rules as registry

        import usd_xform.mirror.api  # noqa: F401  (imported by asymmetric-pair on first use: a constant)
        from usd_xform.check import engine

        timings: Counter = Counter()
        for rule in registry.all_rules():  # time each rule's check inside the real run
            object.__setattr__(rule, "check", _timed(rule.code, rule.check, timings))
        reading: Counter = Counter()
        for name in ("open_stage", "read_stage", "read_skeletons"):  # and the reading before the rules
            setattr(engine, name, _timed_call(name, getattr(engine, name), reading))
        out["import_seconds"] = time.perf_counter() - start  # constant, not per prim: reported apart
        start = time.perf_counter()
        report = check_file(path, CheckOptions(select=["ALL"]))
        if report.error:
            raise SystemExit(report.error)
        out["findings"] = len(report.findings)
        out["by_rule"] = dict(Counter(f.rule for f in report.findings))
        out["rule_seconds"] = dict(timings)
        out["read_seconds"] = dict(reading)
    else:
        raise ValueError(name)
    out["seconds"] = time.perf_counter() - start
    out["peak_rss_mb"] = peak_rss_mb()
    return out


def _timed(code, check, timings):
    def run(ctx):
        start = time.perf_counter()
        found = list(check(ctx))
        timings[code] += time.perf_counter() - start
        return found

    run.__module__ = check.__module__
    return run


def _timed_call(name, call, timings):
    def run(*args, **kwargs):
        start = time.perf_counter()
        try:
            return call(*args, **kwargs)
        finally:
            timings[name] += time.perf_counter() - start

    return run


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=100_000, help="Xforms in the stage (default 100000)")
    add_phase_arguments(parser)
    args = parser.parse_args(argv)
    if args.phase:
        print(json.dumps(phase(*args.phase)))
        return 0

    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / f"bench_{args.count}.usdc")
        build(path, args.count)
        results = {}
        for name in ("bare", "check"):
            results[name] = min((run_phase_command(name, [sys.executable, __file__, "--phase", name, path]) for _ in range(args.repeat)), key=lambda r: r["seconds"])
    bare, check = results["bare"], results["check"]
    n = bare["prims"]
    print(f"{n} Xformables, usdc")
    print(f"  bare open + traversal : {bare['seconds']:.2f} s ({bare['seconds'] / n * 1e6:.1f} us/prim), "
          f"peak {bare['peak_rss_mb']:.0f} MB")
    print(f"  check_file            : {check['seconds']:.2f} s ({check['seconds'] / n * 1e6:.1f} us/prim), "
          f"peak {check['peak_rss_mb']:.0f} MB, {check['findings']} findings")
    print("    findings by rule    : " + ", ".join(f"{k} {v}" for k, v in sorted(check["by_rule"].items())))
    read = check["read_seconds"]
    rules = sum(check["rule_seconds"].values())
    print(f"    reading             : open_stage {read['open_stage']:.2f}, read_stage {read['read_stage']:.2f}, "
          f"read_skeletons {read['read_skeletons']:.2f} s (time samples are found lazily, inside the first rule)")
    print("    seconds per rule    : " + ", ".join(f"{k} {v:.2f}" for k, v in sorted(check["rule_seconds"].items()))
          + f"; all rules {rules:.2f}")
    print(f"    rest (sort, layers) : {check['seconds'] - rules - sum(read.values()):.2f} s")
    print(f"    (importing usd_xform.check and the rules, not included: {check['import_seconds']:.2f} s)")
    without = check["seconds"] - check["rule_seconds"].get("XF020", 0.0)
    print(f"  ratio check / bare    : {check['seconds'] / bare['seconds']:.2f}  (target <= 2); "
          f"without XF020 asymmetric-pair: {without / bare['seconds']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
