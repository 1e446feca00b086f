"""Benchmark: ``check`` on 100k-Xform stages next to a naive usd-core read of the same file.

Two stages from ``bench_read.py``'s builder (mixed op stacks: translate/rotateXYZ/scale,
orient, transform, pivots with ``!invert!``; about 5% time-sampled; random nesting):

* ``flood``: non-uniform scales, so most descendants of a scaled prim get a sheared
  world (about 98k ``sheared-world`` findings);
* ``few``: the same stage with uniform scales: nothing shears, few findings.

Baseline (``naive``): ``Usd.Stage.Open`` + a traversal collecting the Xformables + every
``UsdGeom.Xformable.GetLocalTransformation`` + every
``UsdGeom.XformCache.GetLocalToWorldTransform``: what a script reading each prim's
transforms does.  Each figure comes from a fresh process:

* in-process: the naive read and ``check_file`` (default rules) timed after the
  imports (``check_file``'s call only: not the bench's own count of the findings by
  rule, which makes a Finding object of each), with ``jobs=1`` and with the CLI's
  default (one per usable core, ``len(os.sched_getaffinity(0))``); ``check_file``
  split into the reading and rules part and the findings part (building findings,
  folding instances, attaching layers, the report), and the reading into its passes;
* end to end: ``usd-xform check FILE --format json > /dev/null`` with ``--jobs 1`` and
  the default, against the naive read run as a script the same way (interpreter start
  and imports included in both).

    python bench/bench_check.py                   # 100k Xforms, both stages
    python bench/bench_check.py --count 20000 --stages few
    python bench/bench_check.py --keep /tmp/stages --repeat 2

``--rows``: the three ``check`` rows of the speed targets, each end to end (whole
fresh processes, alternated with their floor, the median of ``--repeat`` runs, wall and
CPU; see ``rows.py``):

* small file: ``usd-xform check`` of a 10-prim usda (the pre-commit case) vs the naive
  read as a script on it (target <= 1.5x), and ``usd-xform --version`` (target < 0.1 s);
* clean: ``usd-xform check --format json --report FILE`` of the ``few`` stage vs
  usd-core's UsdValidation running every validator it registers
  (``ValidationRegistry.GetOrLoadAllValidators``) on the same file (target <= 1.0x);
* flood: ``usd-xform check --format json --report FILE`` of the ``flood`` stage vs the
  naive read script (target <= 1.2x).

Bytecode of usd-xform is compiled first (``compileall``, as a wheel install does), so
that neither side compiles sources where ``PYTHONDONTWRITEBYTECODE`` is set.

    python bench/bench_check.py --rows --repeat 5 --keep /tmp/stages
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_read import build, peak_rss_mb, run_phase_command  # noqa: E402  (shared)
from rows import alternate_median, print_row, process_figures  # noqa: E402

STAGES = ("flood", "few")

#: The naive read as a script (``python -c``), timed end to end like the CLI.
NAIVE = """
import sys
from pxr import Usd, UsdGeom
stage = Usd.Stage.Open(sys.argv[1])
prims = [p for p in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()) if p.IsA(UsdGeom.Xformable)]
cache = UsdGeom.XformCache()
local = [UsdGeom.Xformable(p).GetLocalTransformation() for p in prims]
world = [cache.GetLocalToWorldTransform(p) for p in prims]
print(len(prims))
"""

#: Functions whose time counts as the findings part of ``check_file`` (where they
#: exist: how findings are made may change), as ``module:qualified name``.
FINDINGS_PARTS = ("usd_xform.check.rules._base:Rule.finding", "usd_xform.check.rules._base:Rule.batch",
                  "usd_xform.check.rules._base:Rule.batch_at", "usd_xform.check.engine:_fold_instances",
                  "usd_xform.check.engine:_attach_layers", "usd_xform.check.engine:_sorted")
#: The reading passes timed inside ``check_file``.
READING_PARTS = ("usd_xform.check.engine:open_stage", "usd_xform.check.engine:read_stage",
                 "usd_xform.read.xforms:StageXforms._discover_samples", "usd_xform.check.stacks:stack_groups",
                 "usd_xform.check.prototypes:repeated_rows", "usd_xform.read.composition:unresolved_layers",
                 "usd_xform.check.samples:local_rows", "usd_xform.check.samples:world_rows")


#: usd-core's UsdValidation with every validator it registers, as a script.
USDVALIDATION_ALL = """
import sys
from pxr import Usd, UsdValidation
validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
errors = UsdValidation.ValidationContext(validators).Validate(Usd.Stage.Open(sys.argv[1]))
print(len(errors))
"""

#: The pre-commit case: ten Xforms with a translate and a rotate each.
SMALL_FILE = "#usda 1.0\n" + "".join(
    f'def Xform "P{i}"\n{{\n    double3 xformOp:translate = ({i}, 0, 0)\n'
    f'    float3 xformOp:rotateXYZ = (0, {i * 7}, 0)\n'
    '    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ"]\n}\n' for i in range(10))


def naive_read(path: str) -> int:
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(path)
    prims = [p for p in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()) if p.IsA(UsdGeom.Xformable)]
    cache = UsdGeom.XformCache()
    local = [UsdGeom.Xformable(p).GetLocalTransformation() for p in prims]
    world = [cache.GetLocalToWorldTransform(p) for p in prims]
    assert len(local) == len(world)
    return len(prims)


def phase(name: str, path: str, jobs: int) -> dict:
    """Run one phase in this process: seconds after the imports, and peak RSS."""
    out: dict = {"phase": name}
    if name == "naive":
        from pxr import Usd, UsdGeom  # noqa: F401

        start = time.perf_counter()
        out["prims"] = naive_read(path)
    elif name == "check":
        from usd_xform.check import check_file

        import usd_xform.mirror.api  # noqa: F401  (asymmetric-pair imports it on first use: a constant)

        findings, reading = Counter(), Counter()
        for spec in FINDINGS_PARTS:
            _wrap(spec, findings)
        for spec in READING_PARTS:
            _wrap(spec, reading)
        start = time.perf_counter()
        report = check_file(path, jobs=jobs)
        out["seconds"] = time.perf_counter() - start  # not the counting below (it makes every Finding)
        if report.error:
            raise SystemExit(report.error)
        out["findings"] = len(report.findings)
        out["by_rule"] = dict(Counter(f.rule for f in report.findings))
        out["findings_seconds"] = sum(findings.values())
        out["reading_seconds"] = dict(reading)
    else:
        raise ValueError(name)
    out.setdefault("seconds", time.perf_counter() - start)
    out["peak_rss_mb"] = peak_rss_mb()
    return out


def _wrap(spec: str, timings: Counter) -> None:
    """Time every call of ``module:Name.attr`` into ``timings`` (outermost calls only);
    absent names are skipped."""
    import importlib

    module_name, qualified = spec.split(":")
    owner = importlib.import_module(module_name)
    *parents, attr = qualified.split(".")
    for parent in parents:
        owner = getattr(owner, parent, None)
    call = getattr(owner, attr, None) if owner is not None else None
    if call is None:
        return
    depth = [0]

    def timed(*args, **kwargs):
        depth[0] += 1
        start = time.perf_counter()
        try:
            return call(*args, **kwargs)
        finally:
            depth[0] -= 1
            if not depth[0]:
                timings[attr] += time.perf_counter() - start

    setattr(owner, attr, timed)


def wall(command: list[str]) -> float:
    """Seconds of ``command`` run with its output sent to /dev/null (exit 0 or 1: findings)."""
    start = time.perf_counter()
    done = subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, check=False)
    seconds = time.perf_counter() - start
    if done.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(command)} failed ({done.returncode}): {done.stderr.decode()[-2000:]}")
    return seconds


def default_jobs() -> int:
    return len(os.sched_getaffinity(0))


def measure(path: str, repeat: int) -> dict:
    """Every figure of one stage, the best of ``repeat`` runs (phases interleaved, so
    that load from elsewhere hits each alike)."""
    cli = str(Path(sys.executable).with_name("usd-xform"))
    jobs = default_jobs()
    runs: dict[str, list] = {}
    for _ in range(repeat):
        for key, command in (("naive", ["naive", "1"]), ("check-j1", ["check", "1"]), ("check", ["check", str(jobs)])):
            runs.setdefault(key, []).append(run_phase_command(
                key, [sys.executable, __file__, "--phase", command[0], path, command[1]]))
        for key, command in (("naive-wall", [sys.executable, "-c", NAIVE, path]),
                             ("cli-j1", [cli, "check", path, "--no-cache", "--format", "json", "--jobs", "1"]),
                             ("cli", [cli, "check", path, "--no-cache", "--format", "json"])):
            runs.setdefault(key, []).append(wall(command))
    best = {k: min(v, key=lambda r: r if isinstance(r, float) else r["seconds"]) for k, v in runs.items()}
    best["jobs"] = jobs
    return best


def report(name: str, r: dict) -> None:
    naive, j1, jd = r["naive"], r["check-j1"], r["check"]
    base = naive["seconds"]
    target = 1.2 if name == "flood" else 1.0
    print(f"\n{name}: {naive['prims']} Xformables; {jd['findings']} findings "
          f"({', '.join(f'{k} {v}' for k, v in sorted(jd['by_rule'].items()))}); load {os.getloadavg()[0]:.1f}")
    print(f"  naive read (open + traversal + locals + worlds by usd-core): {base:.2f} s, peak {naive['peak_rss_mb']:.0f} MB")
    for label, c in (("check_file jobs=1", j1), (f"check_file jobs={r['jobs']} (default)", jd)):
        rest = c["seconds"] - c["findings_seconds"]
        passes = ", ".join(f"{k} {v:.2f}" for k, v in c["reading_seconds"].items())
        print(f"  {label:<30}: {c['seconds']:.2f} s = {c['seconds'] / base:.2f}x naive (target <= {target}), "
              f"peak {c['peak_rss_mb']:.0f} MB")
        print(f"    reading and rules            : {rest:.2f} s = {rest / base:.2f}x naive  ({passes})")
        print(f"    findings                     : {c['findings_seconds']:.2f} s")
    print(f"  jobs={r['jobs']} / jobs=1 in-process: {jd['seconds'] / j1['seconds']:.2f}")
    nw = r["naive-wall"]
    print(f"  end to end (interpreter, imports, report to /dev/null): naive script {nw:.2f} s; "
          f"usd-xform check --jobs 1 {r['cli-j1']:.2f} s = {r['cli-j1'] / nw:.2f}x; "
          f"default (--jobs {r['jobs']}) {r['cli']:.2f} s = {r['cli'] / nw:.2f}x; "
          f"default / --jobs 1: {r['cli'] / r['cli-j1']:.2f}")


def target_rows(folder: Path, count: int, repeat: int) -> None:
    """The small-file, clean and flood rows (see the module docstring)."""
    import compileall

    import usd_xform

    compileall.compile_dir(str(Path(usd_xform.__file__).parent), quiet=1)
    cli = str(Path(sys.executable).with_name("usd-xform"))
    small = folder / "small10.usda"
    small.write_text(SMALL_FILE)
    stages = {}
    for name in ("few", "flood"):
        stages[name] = folder / f"{name}_{count}.usdc"
        if not stages[name].exists():
            subprocess.run([sys.executable, __file__, "--build", str(stages[name]), str(count), name], check=True)
    report = str(folder / "report.json")
    print(f"usd-xform check rows; {default_jobs()} usable cores; median of {repeat} alternated runs; "
          f"load {os.getloadavg()[0]:.1f}")
    r = alternate_median({"version": lambda: process_figures([cli, "--version"]),
                          "naive": lambda: process_figures([sys.executable, "-c", NAIVE, str(small)]),
                          "check": lambda: process_figures([cli, "check", str(small), "--no-cache"])}, repeat)
    print(f"usd-xform --version: {r['version']['seconds']:.3f} s wall, {r['version']['cpu_seconds']:.3f} s CPU "
          f"(target < 0.1 s)")
    print_row("check of a 10-prim file vs the naive read script", r["check"], r["naive"], 1.5, "naive read")
    print(f"  check - naive: {r['check']['seconds'] - r['naive']['seconds']:.3f} s wall (target <= 0.15 s)")
    r = alternate_median({"usdval": lambda: process_figures([sys.executable, "-c", USDVALIDATION_ALL, str(stages["few"])]),
                          "check": lambda: process_figures([cli, "check", str(stages["few"]), "--no-cache", "--format", "json",
                                                            "--report", report])}, repeat)
    print_row(f"check --format json of the {count} clean (few) stage vs UsdValidation, every validator",
              r["check"], r["usdval"], 1.0, "UsdValidation")
    r = alternate_median({"naive": lambda: process_figures([sys.executable, "-c", NAIVE, str(stages["flood"])]),
                          "check": lambda: process_figures([cli, "check", str(stages["flood"]), "--no-cache", "--format", "json",
                                                            "--report", report])}, repeat)
    print_row(f"check --format json --report FILE of the {count} flood stage vs the naive read script",
              r["check"], r["naive"], 1.2, "naive read")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", action="store_true", help="print the small-file, clean and flood target rows")
    parser.add_argument("--count", type=int, default=100_000, help="Xforms per stage (default 100000)")
    parser.add_argument("--stages", nargs="*", choices=STAGES, default=list(STAGES))
    parser.add_argument("--repeat", type=int, default=1, help="runs per figure; the best is reported (default 1)")
    parser.add_argument("--keep", metavar="DIR", help="build the stages in DIR and keep them (reused when present)")
    parser.add_argument("--phase", nargs=3, metavar=("NAME", "PATH", "JOBS"), help=argparse.SUPPRESS)
    parser.add_argument("--build", nargs=3, metavar=("PATH", "COUNT", "STAGE"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.phase:
        print(json.dumps(phase(args.phase[0], args.phase[1], int(args.phase[2]))))
        return 0
    if args.build:
        build(args.build[0], int(args.build[1]), uniform=args.build[2] == "few")
        return 0

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.keep or tmp)
        folder.mkdir(parents=True, exist_ok=True)
        if args.rows:
            target_rows(folder, args.count, args.repeat)
            return 0
        print(f"usd-xform check vs a naive read; {default_jobs()} usable cores; load {os.getloadavg()[0]:.1f}")
        for name in args.stages:
            path = folder / f"{name}_{args.count}.usdc"
            if not path.exists():  # in a child, so that this process stays small
                subprocess.run([sys.executable, __file__, "--build", str(path), str(args.count), name], check=True)
            report(name, measure(str(path), args.repeat))
    return 0


if __name__ == "__main__":
    sys.exit(main())
