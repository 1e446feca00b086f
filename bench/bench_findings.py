"""Benchmark: what the findings cost beyond the numpy, on a stage that floods them.

Builds the flood stage of ``bench_read.py`` (100k Xforms; non-uniform scales shear
most descendants: ~98k ``sheared-world`` findings), then times, each phase in a fresh
process (peak RSS its own):

(a) ``naive``:    open + traversal + every ``GetLocalTransformation`` and
                  ``XformCache.GetLocalToWorldTransform`` (the baseline)
(b) ``cli``:      ``usd-xform check STAGE --format json > /dev/null``, wall time
(c) ``api``:      ``check_file``, the worker's answer pickled and unpickled, ``render_json``
(d) ``findings``: inside one check, the findings' work apart: the numpy of
                  ``sheared-world`` (its world rows) against the rest of the rule (the
                  batch), the engine's sort, layers and instance folding, the answer's
                  pickle round trip, the JSON, SARIF and text renderings; and, timed in
                  the same process as the reference, the per-finding path: a
                  ``Finding.model_construct`` per finding, the pickle round trip of those
                  objects, and pydantic's ``model_dump_json`` of them

With ``--base DIR`` (a directory holding another ``usd_xform`` package, e.g.
``git archive main usd_xform | tar -x -C DIR``), (b) and (c) also run that version on
the same stage, for before/after figures in one run.

    python bench/bench_findings.py                     # 100k Xforms
    python bench/bench_findings.py --count 300000      # the trend towards 1M (peak RSS)
    python bench/bench_findings.py --base /tmp/base
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_read import _xformables, build, peak_rss_mb  # noqa: E402  (shared)

#: Set in a phase's environment: import ``usd_xform`` from this directory instead.
BASE_ENV = "USD_XFORM_BENCH_BASE"
#: Makes ``import usd_xform`` find the package in $USD_XFORM_BENCH_BASE (an editable
#: install's finder would find this checkout's first).
PREFER_BASE = ("import os, sys; base = os.environ.get('USD_XFORM_BENCH_BASE')\n"
               "if base:\n"
               "    sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in getattr(f, '__module__', '')]\n"
               "    sys.path.insert(0, base)\n")
exec(PREFER_BASE)


def _naive(path: str) -> dict:
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(path)
    prims = _xformables(stage)
    cache = UsdGeom.XformCache()
    for prim in prims:
        UsdGeom.Xformable(prim).GetLocalTransformation()
        cache.GetLocalToWorldTransform(prim)
    return {"prims": len(prims)}


def _api(path: str) -> dict:
    from usd_xform.check import check_file
    from usd_xform.report import CheckReport, render_json

    out: dict = {}
    start = time.perf_counter()
    report = check_file(path)
    out["check_file"] = time.perf_counter() - start
    start = time.perf_counter()
    answer = pickle.dumps(report, protocol=pickle.HIGHEST_PROTOCOL)
    out["pickle_dumps"] = time.perf_counter() - start
    start = time.perf_counter()
    report = pickle.loads(answer)
    out["pickle_loads"] = time.perf_counter() - start
    out["answer_mb"] = len(answer) / 1e6
    start = time.perf_counter()
    text = render_json(CheckReport.of([report]))
    out["render_json"] = time.perf_counter() - start
    out["json_mb"] = len(text.encode()) / 1e6
    out["findings"] = len(report.findings)
    return out


def _timed(out: dict, name: str, function, *args):
    start = time.perf_counter()
    value = function(*args)
    out[name] = time.perf_counter() - start
    return value


def _findings(path: str) -> dict:
    from usd_xform.check import engine, samples
    from usd_xform.check.rules import CheckContext, get_rule, selected_rules
    from usd_xform.check.options import CheckOptions
    from usd_xform.read import open_stage, read_geom_binds, read_instancers, read_skeletons, read_stage
    from usd_xform.report import CheckReport, FileReport, Finding, render_json, render_sarif, render_text
    from usd_xform.report.columns import batches_of

    out: dict = {}
    stage = open_stage(path)
    xforms = read_stage(stage)
    options = CheckOptions()
    ctx = CheckContext(file=path, stage=stage, xforms=xforms, skeletons=read_skeletons(stage, xforms.skeleton_prims),
                       options=options, instancers=read_instancers(stage, xforms.instancer_prims),
                       geom_binds=read_geom_binds(stage, xforms.skel_root_prims))
    rules = selected_rules(options)
    _timed(out, "xf002_numpy", samples.world_rows, ctx)  # (cached on ctx: the rule then makes only its batch)
    _timed(out, "xf002_batch", lambda: list(batches_of(get_rule("sheared-world").check(ctx))))
    batches = [b for rule in rules for b in batches_of(rule.check(ctx))]
    start = time.perf_counter()
    batches = engine._fold_instances(stage, batches, rules)
    engine._attach_layers(stage, batches)
    findings = engine._sorted(batches)
    out["sort_layers"] = time.perf_counter() - start
    report = FileReport(file=path, findings=findings)
    answer = _timed(out, "pickle_dumps", pickle.dumps, report, pickle.HIGHEST_PROTOCOL)
    _timed(out, "pickle_loads", pickle.loads, answer)
    out["answer_mb"] = len(answer) / 1e6
    whole = CheckReport.of([report])
    _timed(out, "render_json", render_json, whole)
    _timed(out, "render_sarif", render_sarif, whole, rules)
    _timed(out, "render_text", render_text, whole)
    out["findings"] = len(findings)
    # the per-finding path, as the reference
    made = list(findings)
    objects = _timed(out, "ref_model_construct", lambda: [Finding.model_construct(**f.__dict__) for f in made])
    old = FileReport.model_construct(file=path, findings=objects)
    answer = _timed(out, "ref_pickle_dumps", pickle.dumps, old, pickle.HIGHEST_PROTOCOL)
    _timed(out, "ref_pickle_loads", pickle.loads, answer)
    out["ref_answer_mb"] = len(answer) / 1e6
    _timed(out, "ref_model_dump_json", lambda: CheckReport.model_construct(findings=objects, summary=whole.summary)
           .model_dump_json(indent=2))
    return out


PHASES = {"naive": _naive, "api": _api, "findings": _findings}


def _run(name: str, path: str, base: str | None = None) -> dict:
    env = {**os.environ, BASE_ENV: base} if base else dict(os.environ)
    start = time.perf_counter()
    done = subprocess.run([sys.executable, __file__, "--phase", name, path], capture_output=True, text=True,
                          check=True, env=env)
    result = json.loads(done.stdout.strip().splitlines()[-1])
    result["wall"] = time.perf_counter() - start
    return result


#: Runs ARGV in a child and prints its wall time, exit status and peak RSS (the largest
#: of it and its workers: a fresh process per measure, so no other child counts).
_MEASURE = ("import json, resource, subprocess, sys, time, os\n"
            "start = time.perf_counter()\n"
            "code = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL).returncode\n"
            "wall = time.perf_counter() - start\n"
            "peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024\n"
            "print(json.dumps({'wall': wall, 'exit': code, 'peak_rss_mb': peak}))\n")


def _cli(path: str, base: str | None = None) -> dict:
    """``usd-xform check PATH --format json > /dev/null``: wall time, exit status, peak RSS."""
    env = {**os.environ, BASE_ENV: base} if base else dict(os.environ)
    command = [str(Path(sys.executable).with_name("usd-xform")), "check", path, "--format", "json"]
    if base:
        command = [sys.executable, "-c", PREFER_BASE + "from usd_xform.cli import main; sys.exit(main(sys.argv[1:]))",
                   *command[1:]]
    done = subprocess.run([sys.executable, "-c", _MEASURE, *command], capture_output=True, text=True, env=env,
                          check=True)
    return json.loads(done.stdout)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=100_000, help="Xforms in the flood stage (default 100k)")
    parser.add_argument("--stage", help="use this stage instead of building one")
    parser.add_argument("--base", help="a directory with another usd_xform package to time beside this one")
    parser.add_argument("--phase", nargs=2, metavar=("NAME", "PATH"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.phase:
        name, path = args.phase
        result = PHASES[name](path)
        result["peak_rss_mb"] = peak_rss_mb()
        print(json.dumps(result))
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        path = args.stage or str(Path(tmp) / "flood.usdc")
        if not args.stage:
            build(path, args.count)
        print(f"stage: {path} ({os.path.getsize(path) / 1e6:.1f} MB); load {os.getloadavg()[0]:.2f}")
        naive = _run("naive", path)
        print(f"(a) naive read: {naive['wall']:.2f} s wall, {naive['prims']:,} prims, peak {naive['peak_rss_mb']:.0f} MB")
        for label, base in [("this", None)] + ([("base", args.base)] if args.base else []):
            cli = _cli(path, base)
            api = _run("api", path, base)
            print(f"[{label}] (b) usd-xform check --format json: {cli['wall']:.2f} s wall "
                  f"({cli['wall'] / naive['wall']:.2f}x the naive read), exit {cli['exit']}, "
                  f"peak {cli['peak_rss_mb']:.0f} MB")
            print(f"[{label}] (c) check_file {api['check_file']:.2f} s; answer {api['answer_mb']:.1f} MB pickled in "
                  f"{api['pickle_dumps']:.2f} s, unpickled in {api['pickle_loads']:.2f} s; render_json "
                  f"{api['render_json']:.2f} s ({api['json_mb']:.0f} MB); {api['findings']:,} findings; "
                  f"peak {api['peak_rss_mb']:.0f} MB")
        f = _run("findings", path)
        ours = f["xf002_batch"] + f["sort_layers"] + f["pickle_dumps"] + f["pickle_loads"] + f["render_json"]
        ref = f["ref_model_construct"] + f["ref_pickle_dumps"] + f["ref_pickle_loads"] + f["ref_model_dump_json"]
        print(f"(d) {f['findings']:,} findings. sheared-world: numpy (world rows) {f['xf002_numpy']:.3f} s, "
              f"the batch beyond it {f['xf002_batch']:.3f} s; sort + layers + instances "
              f"{f['sort_layers']:.3f} s; answer {f['answer_mb']:.1f} MB, pickle {f['pickle_dumps']:.3f} + "
              f"unpickle {f['pickle_loads']:.3f} s; render json {f['render_json']:.3f} s, sarif "
              f"{f['render_sarif']:.3f} s, text {f['render_text']:.3f} s")
        print(f"    reference, per finding: model_construct {f['ref_model_construct']:.3f} s, answer "
              f"{f['ref_answer_mb']:.1f} MB, pickle {f['ref_pickle_dumps']:.3f} + unpickle {f['ref_pickle_loads']:.3f} s, "
              f"model_dump_json {f['ref_model_dump_json']:.3f} s")
        print(f"    findings cost beyond the numpy (batch + sort/layers + pickle round trip + JSON): {ours:.3f} s; "
              f"the per-finding reference (construct + pickle round trip + JSON) {ref:.3f} s: {ref / ours:.1f}x; "
              f"against the numpy of the rule {ours / f['xf002_numpy']:.2f}x")
        print(f"load {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
