"""The floor of ``check`` against a bare open: what the usd-core calls alone cost.

A complete check must make a few usd-core calls per Xformable beyond a bare open and
traversal: the prim's path, its local matrix, its ``xformOpOrder`` value and authored
property names (the op-stack shape), and its ops' time samples (on a stage with any).
From Python each is a separate call of a few microseconds that holds the GIL.  This
script times each call over every Xformable of a stage (the stage of
``bench_scale.py``) next to ``Usd.Stage.Open`` + traversal, and prints the ratio that
those calls alone put a check at, in one process and split over N processes.

    python bench/check_floor.py STAGE.usdc [--jobs 2]
    python bench/check_floor.py --count 100000        # builds the bench_scale stage first
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def per_prim_costs(path: str) -> dict[str, float]:
    """Microseconds per Xformable of the bare open, the traversal, and each call."""
    from pxr import Usd, UsdGeom

    start = time.perf_counter()
    stage = Usd.Stage.Open(path)
    opened = time.perf_counter() - start
    start = time.perf_counter()
    prims = [p for p in stage.Traverse() if p.IsA(UsdGeom.Xformable)]
    traversed = time.perf_counter() - start
    n = len(prims)
    cache = UsdGeom.XformCache()
    calls = {
        "path string": lambda p: p.GetPath().pathString,
        "local matrix (XformCache)": cache.GetLocalTransformation,
        "xformOpOrder value": lambda p: p.GetAttribute("xformOpOrder").Get(),
        "authored property names": lambda p: p.GetAuthoredPropertyNames(),
        "op time samples": lambda p: UsdGeom.Xformable(p).GetTimeSamples(),
    }
    costs = {"bare: Usd.Stage.Open": opened / n * 1e6, "bare: traversal + IsA": traversed / n * 1e6}
    for name, call in calls.items():
        start = time.perf_counter()
        for prim in prims:
            call(prim)
        costs[name] = (time.perf_counter() - start) / n * 1e6
    costs["prims"] = n
    return costs


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("stage", nargs="?", help="a usd file (default: build the bench_scale stage)")
    parser.add_argument("--count", type=int, default=100_000, help="Xforms of the stage to build (default 100000)")
    parser.add_argument("--jobs", type=int, default=2, help="processes the calls could be split over (default 2)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = args.stage
        if path is None:
            from bench_scale import build

            path = str(Path(tmp) / "floor.usdc")
            build(path, args.count)
        costs = per_prim_costs(path)
    n = int(costs.pop("prims"))
    bare = sum(v for k, v in costs.items() if k.startswith("bare"))
    own = sum(v for k, v in costs.items() if not k.startswith("bare"))
    print(f"{n} Xformables of {path}")
    for name, us in costs.items():
        print(f"  {name:28s} {us:6.2f} us/prim")
    print(f"bare open + traversal {bare:.1f} us/prim; the check's own usd-core calls {own:.1f} us/prim")
    print(f"floor of check / bare: {(bare + own) / bare:.2f}x in one process, "
          f"{(bare + own / args.jobs) / bare:.2f}x with the calls split over {args.jobs} processes "
          "(nothing else counted: no numpy, no rules, no findings)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
