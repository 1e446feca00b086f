"""Benchmark: UsdValidation's ``ValidationContext(keywords=["usdXform"])`` next to ``usd-xform check``.

Builds the 100k-Xform stage of ``bench_read.py`` (most prims sheared by non-uniformly
scaled ancestors, so about as many findings as prims), then times, each in a fresh
process (best of ``--repeat``):

(a) ``check``:  ``Usd.Stage.Open`` + :func:`usd_xform.check.check_stage` (every rule),
                the library call behind ``usd-xform check``
(b) ``usdval``: ``Usd.Stage.Open`` + ``ValidationContext(keywords=["usdXform"]).Validate``
                with the plugin on ``PXR_PLUGINPATH_NAME`` (one ``ValidationError`` per
                finding); building the context (which imports the plugin) is timed apart
(c) ``cli`` / ``client``: the whole processes: ``usd-xform check --format json FILE``
                next to a python client running (b), imports included
(d) ``nvidia`` (with ``--nvidia``): ``nvidia_usd_validate --no-init-rules -c UsdXform``,
                for information (no target)

and prints the ratios (b)/(a) and (c) client/cli, of wall time and of CPU time (user +
system, every thread; on a loaded machine the CPU time is the steadier figure); the
target is <= 1.10.  Phases alternate (a, b, a, b, ...) so that a change of load hits both.

    python bench/bench_usdvalidation.py               # 100k Xforms
    python bench/bench_usdvalidation.py --count 10000 --nvidia
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_read import build, peak_rss_mb, run_phase_command  # noqa: E402  (the shared stage generator)

BIN = Path(sys.executable).parent
CLIENT = """
import sys
from pxr import Usd, UsdValidation
errors = UsdValidation.ValidationContext(keywords=["usdXform"]).Validate(Usd.Stage.Open(sys.argv[1]))
print(len(errors))
"""


def plugin_env() -> dict:
    path = subprocess.run([str(BIN / "usd-xform"), "plugin-path"], capture_output=True, text=True, check=True).stdout
    return {**os.environ, "PXR_PLUGINPATH_NAME": path.strip()}


def phase(name: str, path: str) -> dict:
    """Run one in-process phase: seconds (stage open included) and peak RSS."""
    from pxr import Usd

    out: dict = {"phase": name}
    if name == "check":
        from usd_xform.check import all_rules, check_stage

        import usd_xform.mirror.api  # noqa: F401  (imported by asymmetric-pair on first use: a constant)

        rules = all_rules()
        start, cpu = time.perf_counter(), time.process_time()
        out["findings"] = len(check_stage(Usd.Stage.Open(path), path, rules=rules))
    elif name == "usdval":
        from pxr import UsdValidation

        start = time.perf_counter()
        context = UsdValidation.ValidationContext(keywords=["usdXform"])
        out["context_seconds"] = time.perf_counter() - start  # imports the plugin: constant, reported apart
        import usd_xform.mirror.api  # noqa: F401  (as in the check phase)

        start, cpu = time.perf_counter(), time.process_time()
        out["findings"] = len(context.Validate(Usd.Stage.Open(path)))
    else:
        raise ValueError(name)
    out["seconds"], out["cpu_seconds"] = time.perf_counter() - start, time.process_time() - cpu
    out["peak_rss_mb"] = peak_rss_mb()
    return out


def run_process(name: str, command: list[str], env: dict | None = None) -> dict:
    """Wall and CPU time of a whole process (and its children), everything included."""
    before, start = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, env=env)
    seconds, after = time.perf_counter() - start, resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 1):
        raise SystemExit(f"{name} failed ({done.returncode}):\n{done.stderr[-3000:]}")
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    return {"phase": name, "seconds": seconds, "cpu_seconds": cpu}


def alternate(repeat: int, runs: dict) -> dict:
    """Each of ``runs`` (name -> callable) ``repeat`` times, in turn; the best wall and
    the best CPU time of each (the other figures of its best wall run)."""
    results: dict[str, list[dict]] = {name: [] for name in runs}
    for _ in range(repeat):
        for name, run in runs.items():
            results[name].append(run())
    return {name: {**min(rs, key=lambda r: r["seconds"]), "cpu_seconds": min(r["cpu_seconds"] for r in rs)}
            for name, rs in results.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=100_000, help="Xforms in the stage (default 100000)")
    parser.add_argument("--repeat", type=int, default=2, help="runs per phase; the best is reported")
    parser.add_argument("--nvidia", action="store_true", help="also time NVIDIA's validator CLI")
    parser.add_argument("--phase", nargs=2, metavar=("NAME", "PATH"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.phase:
        print(json.dumps(phase(*args.phase)))
        return 0

    env = plugin_env()
    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / f"bench_{args.count}.usdc")
        build(path, args.count)
        me = [sys.executable, __file__, "--phase"]
        cli_command = [str(BIN / "usd-xform"), "check", "--format", "json", "--fail-on", "never", path]
        r = alternate(args.repeat, {
            "check": lambda: run_phase_command("check", [*me, "check", path]),
            "usdval": lambda: run_phase_command("usdval", [*me, "usdval", path], env=env),
            "cli": lambda: run_process("cli", cli_command),
            "client": lambda: run_process("client", [sys.executable, "-c", CLIENT, path], env),
        })
        check, usdval, cli, client = r["check"], r["usdval"], r["cli"], r["client"]
        nvidia = run_process("nvidia", [str(BIN / "nvidia_usd_validate"), "--no-init-rules", "-c", "UsdXform",
                                        "--json-output", str(Path(tmp) / "nv.json"), path]) if args.nvidia else None

    print(f"{args.count} Xforms, usdc; {check['findings']} findings (usd-xform), {usdval['findings']} errors (UsdValidation)")
    print(f"{'':44}{'wall s':>8}{'CPU s':>8}")
    rows = [("(a) open + check_stage", check), ("(b) open + ValidationContext.Validate", usdval),
            ("(c) usd-xform check --format json (proc)", cli), ("    UsdValidation client (proc)", client)]
    rows += [("(d) nvidia_usd_validate -c UsdXform (info)", nvidia)] if nvidia else []
    for label, res in rows:
        print(f"  {label:<42}{res['seconds']:>8.2f}{res['cpu_seconds']:>8.2f}")
    print(f"  peak RSS: (a) {check['peak_rss_mb']:.0f} MB, (b) {usdval['peak_rss_mb']:.0f} MB; building the context "
          f"(plugin import included, apart): {usdval['context_seconds']:.2f} s")
    for label, a, b in (("(b)/(a)", check, usdval), ("client/cli", cli, client)):
        print(f"  ratio {label:<11}: wall {b['seconds'] / a['seconds']:.3f}, CPU {b['cpu_seconds'] / a['cpu_seconds']:.3f}"
              "  (target <= 1.10)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
