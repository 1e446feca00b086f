"""Benchmark: ``check_file`` on natively instanced assets, next to a bare open + traversal.

Builds the scene of ``tests/check/test_instances.py`` (groups of 100 instanceable
references to one asset whose prototype has a problem per rule family; one group's own
Xform non-uniformly scaled), then times, each in a fresh process:

(a) ``bare``:      ``Usd.Stage.Open`` + a traversal of every prim, instance proxies included
(b) ``check``:     ``check_file`` (default selection): the repeated instance proxies are
                   not re-checked, a prototype's problem is one finding
(c) ``per-proxy``: the same with every instance proxy checked and the findings folded
                   afterwards (what (b) avoids; same findings)

and prints the figures and the ratios (b)/(a) and (c)/(b).

    python bench/bench_instances.py                  # 10,000 instances
    python bench/bench_instances.py --instances 2000
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE), str(HERE.parent)]
from bench_read import peak_rss_mb, print_phase_table, run_phase_command  # noqa: E402
from tests.check.test_instances import PER_GROUP, write_scene  # noqa: E402  (the scene the tests check)


def phase(name: str, path: str) -> dict:
    from pxr import Usd

    start = time.perf_counter()
    out: dict = {"phase": name}
    if name == "bare":
        stage = Usd.Stage.Open(path)
        out["prims"] = sum(1 for _ in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()))
    else:
        import numpy as np

        from usd_xform.check import check_file, samples, stacks

        if name == "per-proxy":  # every instance proxy read and checked, folded afterwards
            for module in (samples, stacks):
                module.repeated_rows = lambda ctx: np.zeros(len(ctx.xforms), dtype=bool)
        report = check_file(path)
        out["findings"] = len(report.findings)
    out["seconds"] = time.perf_counter() - start
    out["peak_rss_mb"] = peak_rss_mb()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=10_000)
    parser.add_argument("--phase", nargs=2, metavar=("NAME", "PATH"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.phase:
        print(json.dumps(phase(*args.phase)))
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        path = str(write_scene(Path(tmp), groups=max(1, args.instances // PER_GROUP)))
        results = {name: run_phase_command(name, [sys.executable, __file__, "--phase", name, path])
                   for name in ("bare", "check", "per-proxy")}
    print_phase_table(results)
    print(f"per-proxy / check = {results['per-proxy']['seconds'] / results['check']['seconds']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
