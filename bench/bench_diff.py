"""Benchmark: ``usd-xform diff`` of two 100k-Xform versions with a few changes, next to
reading both versions naively.

Versions: ``bench_read.py``'s stage (mixed op stacks: translate/rotateXYZ/scale, orient,
transform, pivots with ``!invert!``; about 5% time-sampled; random nesting, uniform
scales) as ``old``, and ``new`` the same layer with :data:`CHANGES` prims' translate
moved (opened with Sdf, edited, exported as usdc).

Baseline (``naive``): for each version, ``Usd.Stage.Open`` + a traversal collecting the
Xformables + every ``UsdGeom.Xformable.GetLocalTransformation`` + every
``UsdGeom.XformCache.GetLocalToWorldTransform`` (what a script reading each prim's
transforms does), one version after the other.  Every figure comes from a fresh
process, timed after the imports:

* ``diff``: :func:`usd_xform.diff.diff_files` as the command runs it (both versions read
  in two isolated workers at once, the comparison here), its report made;
* end to end: ``usd-xform diff OLD NEW --format json > /dev/null`` against the naive read
  of both files run as a script (interpreter start and imports included in both).

Prints seconds and the ratio to the baseline measured in the same run; target: diff
within 2.5x of the naive read.

    python bench/bench_diff.py                    # 100k Xforms
    python bench/bench_diff.py --count 20000 --repeat 3 --keep /tmp/diff-stages
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_check import naive_read, wall  # noqa: E402  (shared)
from bench_read import build, peak_rss_mb, run_phase_command  # noqa: E402

#: Prims of ``new`` whose translate moves.
CHANGES = 5
TARGET = 2.5

NAIVE_BOTH = """
import sys
from pxr import Usd, UsdGeom
for path in sys.argv[1:]:
    stage = Usd.Stage.Open(path)
    prims = [p for p in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()) if p.IsA(UsdGeom.Xformable)]
    cache = UsdGeom.XformCache()
    local = [UsdGeom.Xformable(p).GetLocalTransformation() for p in prims]
    world = [cache.GetLocalToWorldTransform(p) for p in prims]
    print(len(prims))
"""


def build_changed(old: str, new: str) -> list[str]:
    """``new``: ``old`` with :data:`CHANGES` static translates moved by (1, 0, 0); the prims moved."""
    from pxr import Gf, Sdf

    layer = Sdf.Layer.FindOrOpen(old)
    moved = []
    specs = [layer.GetPrimAtPath("/World")]
    while specs and len(moved) < CHANGES:  # breadth first: the first static translates found
        spec = specs.pop(0)
        specs.extend(spec.nameChildren)
        attr = spec.attributes.get("xformOp:translate")
        if attr is not None and attr.default is not None and not layer.ListTimeSamplesForPath(attr.path):
            attr.default = Gf.Vec3d(attr.default) + Gf.Vec3d(1, 0, 0)
            moved.append(str(spec.path))
    layer.Export(new)
    return moved


def phase(name: str, old: str, new: str) -> dict:
    """One phase in this process: seconds after the imports, and peak RSS."""
    out: dict = {"phase": name}
    if name == "naive":
        from pxr import Usd, UsdGeom  # noqa: F401

        start = time.perf_counter()
        out["prims"] = naive_read(old) + naive_read(new)
    elif name == "diff":
        from usd_xform.diff import diff_files

        start = time.perf_counter()
        report = diff_files(old, new)
        out["seconds"] = time.perf_counter() - start
        out["changes"] = [c.prim for c in report.changes]
        out["descendants"] = sum(c.descendants for c in report.changes)
        out["times"] = len(report.compared.times)
    else:
        raise ValueError(name)
    out.setdefault("seconds", time.perf_counter() - start)
    out["peak_rss_mb"] = peak_rss_mb()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=100_000, help="Xforms per version (default 100000)")
    parser.add_argument("--repeat", type=int, default=1, help="runs per figure; the best is reported (default 1)")
    parser.add_argument("--keep", metavar="DIR", help="build the versions in DIR and keep them (reused when present)")
    parser.add_argument("--phase", nargs=3, metavar=("NAME", "OLD", "NEW"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.phase:
        print(json.dumps(phase(*args.phase)))
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.keep or tmp)
        folder.mkdir(parents=True, exist_ok=True)
        old, new = str(folder / f"old_{args.count}.usdc"), str(folder / f"new_{args.count}.usdc")
        if not (os.path.exists(old) and os.path.exists(new)):
            build(old, args.count, uniform=True)
            moved = build_changed(old, new)
            print(f"moved {len(moved)} prims: {', '.join(moved)}")
        cli = str(Path(sys.executable).with_name("usd-xform"))
        runs: dict[str, list] = {}
        for _ in range(args.repeat):  # interleaved, so that load from elsewhere hits each alike
            for name in ("naive", "diff"):
                runs.setdefault(name, []).append(run_phase_command(name, [sys.executable, __file__, "--phase", name, old, new]))
            runs.setdefault("naive-wall", []).append(wall([sys.executable, "-c", NAIVE_BOTH, old, new]))
            runs.setdefault("cli", []).append(wall([cli, "diff", old, new, "--format", "json"]))
        best = {k: min(v, key=lambda r: r if isinstance(r, float) else r["seconds"]) for k, v in runs.items()}
    naive, diff = best["naive"], best["diff"]
    print(f"usd-xform diff vs a naive read of both versions; {naive['prims']} Xformables in all; "
          f"{len(os.sched_getaffinity(0))} usable cores; load {os.getloadavg()[0]:.1f}")
    print(f"  naive read of both (open + traversal + locals + worlds by usd-core): {naive['seconds']:.2f} s, "
          f"peak {naive['peak_rss_mb']:.0f} MB")
    print(f"  diff_files: {diff['seconds']:.2f} s = {diff['seconds'] / naive['seconds']:.2f}x naive (target <= {TARGET}), "
          f"peak {diff['peak_rss_mb']:.0f} MB (this process; the readers are workers); {len(diff['changes'])} changes "
          f"({diff['descendants']} descendants moved with them) at {diff['times']} times")
    print(f"  end to end (interpreter, imports, JSON to /dev/null): naive script {best['naive-wall']:.2f} s; "
          f"usd-xform diff {best['cli']:.2f} s = {best['cli'] / best['naive-wall']:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
