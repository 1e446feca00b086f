"""Scale benchmark: check, mirror and rewrite on a generated 1M-Xform stage next to the
bare usd-core open, and ``usd-xform check DIR --jobs N`` over 1,000 generated files.

Stage: ``/World/G<g>/{Left,Right}<i>`` pairs (translate, rotateXYZ, scale; 1 in 100
with a sheared matrix op, 1 in 20 time-sampled), written as usdc with Sdf.  Every
operation runs in its own fresh process, so that each peak RSS (``VmHWM``) is that
operation's alone:

(a) ``bare``:    ``Usd.Stage.Open`` + a traversal collecting the Xformables (the baseline)
(b) ``check``:   ``usd_xform.check.check_file``, every rule; ``check-j2`` the same with
                 ``jobs=2`` (the prims read by two processes)
(c) ``mirror``:  ``usd_xform.mirror.mirror_file`` (left onto right, plane yz, behavior), written as usdc
(d) ``rewrite``: ``usd_xform.rewrite.rewrite_file`` of 1,000 world targets, written as usdc

then ``usd-xform check DIR --jobs N`` (stderr on a pseudo-terminal, so the progress line
is drawn; its updates are counted) next to ``--jobs 1``.  Prints seconds, peak RSS and
the ratio to (a); target: check within 3x of the bare open's time and 1.5x its peak RSS.

    python bench/bench_scale.py                       # 1,000,000 Xforms, 1,000 files, --jobs 2
    python bench/bench_scale.py --count 100000 --files 200 --jobs 2
    python bench/bench_scale.py --profile check       # also print the top of a cProfile of check
    python bench/bench_scale.py --only bare mirror rewrite --floors --edit-mode overlay --keep DIR
"""

from __future__ import annotations

import argparse
import json
import os
import pty
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_read import peak_rss_mb, print_phase_table, run_phase_command  # noqa: E402
from edit_floors import FLOOR_MODES, floor_phase, floor_phases, is_floor_phase, print_cpu_ratios, print_floors  # noqa: E402

GROUP = 1000  # prims per group
REWRITE_TARGETS = 1000


def build(path: str, count: int, seed: int = 0) -> None:
    """Write ``count`` Xforms (``count // 2`` left/right pairs) to the usdc ``path``."""
    import numpy as np
    from pxr import Gf, Sdf, Vt

    rng = np.random.default_rng(seed)
    layer = Sdf.Layer.CreateNew(path)
    types = Sdf.ValueTypeNames
    order_tokens = Vt.TokenArray(["xformOp:translate", "xformOp:rotateXYZ", "xformOp:scale"])
    shear_tokens = Vt.TokenArray(["xformOp:transform"])
    translations = rng.normal(size=(count, 3)) * 10
    rotations = rng.normal(size=(count, 3)) * 30
    with Sdf.ChangeBlock():
        world = Sdf.PrimSpec(layer, "World", Sdf.SpecifierDef, "Xform")
        group = world
        for i in range(count // 2):
            if i % (GROUP // 2) == 0:
                group = Sdf.PrimSpec(world, f"G{i // (GROUP // 2)}", Sdf.SpecifierDef, "Xform")
            t, r = translations[i], rotations[i]
            for side, sign in (("Left", 1.0), ("Right", -1.0)):
                spec = Sdf.PrimSpec(group, f"{side}{i}", Sdf.SpecifierDef, "Xform")
                order = Sdf.AttributeSpec(spec, "xformOpOrder", types.TokenArray, variability=Sdf.VariabilityUniform)
                if i % 100 == 7:
                    attr = Sdf.AttributeSpec(spec, "xformOp:transform", types.Matrix4d)
                    attr.default = Gf.Matrix4d(1, 0, 0, 0, 0.3, 1, 0, 0, 0, 0, 1, 0, sign * t[0], t[1], t[2], 1)
                    order.default = shear_tokens
                    continue
                translate = Sdf.AttributeSpec(spec, "xformOp:translate", types.Double3)
                value = Gf.Vec3d(sign * t[0], t[1], t[2])
                if i % 20 == 3:
                    for frame in (1.0, 12.0, 24.0):
                        layer.SetTimeSample(translate.path, frame, value + Gf.Vec3d(0, frame, 0))
                else:
                    translate.default = value
                Sdf.AttributeSpec(spec, "xformOp:rotateXYZ", types.Float3).default = Gf.Vec3f(r[0], sign * r[1], sign * r[2])
                Sdf.AttributeSpec(spec, "xformOp:scale", types.Float3).default = Gf.Vec3f(1, 1, 1)
                order.default = order_tokens
    layer.Save()


def phase(name: str, path: str, out_dir: str, count: int, edit_mode: str = "output") -> dict:
    """Run one operation in this process (mirror and rewrite in ``edit_mode``); seconds and peak RSS."""
    from pxr import Usd, UsdGeom

    from usd_xform.check import check_file
    from usd_xform.mirror.api import MirrorOptions, mirror_file
    from usd_xform.rewrite import rewrite_file

    if is_floor_phase(name):
        return {"phase": name, **floor_phase(name, path), "peak_rss_mb": peak_rss_mb()}
    result: dict = {"phase": name, "rss_after_imports_mb": peak_rss_mb()}
    output = os.path.join(out_dir, f"{name}-{edit_mode}.usdc")
    if edit_mode == "in_place" and name in ("mirror", "rewrite"):
        import shutil

        shutil.copyfile(path, output)  # not timed: the input stands in for itself
        path, output = output, None
    start, cpu = time.perf_counter(), time.process_time()
    if name == "bare":
        stage = Usd.Stage.Open(path)
        result["xformables"] = sum(1 for p in stage.Traverse() if p.IsA(UsdGeom.Xformable))
    elif name in ("check", "check-j2"):
        report = check_file(path, jobs=2 if name == "check-j2" else 1)
        if report.error:
            raise SystemExit(f"{name}: {report.error}")
        result["findings"] = len(report.findings)
    elif name == "mirror":
        options = MirrorOptions(plane="yz", mode="behavior", source="left", geometric=False)
        report = mirror_file(path, options, output=output, mode=edit_mode)
        result["report"] = _brief(report)
    elif name == "rewrite":
        pairs = count // 2
        picks = range(0, pairs, max(1, pairs // REWRITE_TARGETS))[:REWRITE_TARGETS]
        targets = [{"prim": f"/World/G{i // (GROUP // 2)}/Left{i}", "world": _shifted(i)} for i in picks]
        result["targets"] = len(targets)
        report = rewrite_file(path, {"targets": targets}, output=output, mode=edit_mode)
        result["report"] = _brief(report)
    else:
        raise ValueError(name)
    result["seconds"] = time.perf_counter() - start
    result["cpu_seconds"] = time.process_time() - cpu
    result["peak_rss_mb"] = peak_rss_mb()
    if name == "check-j2":  # the forked reader's own peak, pages shared with this process included
        result["reader_peak_rss_mb"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    return result


def _shifted(i: int) -> list[list[float]]:
    return [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [float(i), 1.0, 2.0, 1]]


def _brief(report) -> dict:
    data = report.model_dump(mode="json")
    return {k: (len(v) if isinstance(v, list) else v) for k, v in data.items() if not isinstance(v, dict)}


def run_phase(name: str, path: str, out_dir: str, count: int, profile: bool = False, timeout: float = 1800,
              edit_mode: str = "output") -> dict:
    """One phase in a fresh process; past ``timeout`` seconds it is stopped and reported as such."""
    command = [sys.executable, __file__, "--phase", name, "--stage", path, "--out", out_dir, "--count", str(count),
               "--edit-mode", edit_mode]
    if profile:
        command.append("--profile-phase")
    return run_phase_command(name, command, timeout, show_stderr=profile)


def build_files(folder: Path, count: int) -> None:
    """``count`` small usda files (20 Xforms each, one in ten with a sheared matrix)."""
    folder.mkdir(parents=True, exist_ok=True)
    for n in range(count):
        prims = "".join(
            f'    def Xform "P{i}"\n    {{\n        double3 xformOp:translate = ({n}, {i}, 0)\n'
            f'        float3 xformOp:rotateXYZ = (0, {i * 7 % 360}, 0)\n'
            '        uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ"]\n    }\n'
            for i in range(20)
        )
        sheared = ('    def Xform "Sheared"\n    {\n        matrix4d xformOp:transform = ( (1, 0, 0, 0), (0.5, 1, 0, 0), '
                   '(0, 0, 1, 0), (0, 0, 0, 1) )\n        uniform token[] xformOpOrder = ["xformOp:transform"]\n    }\n'
                   if n % 10 == 0 else "")
        sub = folder / f"d{n // 100:02d}"
        sub.mkdir(exist_ok=True)
        (sub / f"asset{n:04d}.usda").write_text(f'#usda 1.0\n\ndef Xform "Root"\n{{\n{prims}{sheared}}}\n')


def check_dir(folder: Path, jobs: int) -> dict:
    """``usd-xform check DIR --jobs N`` with stderr on a pseudo-terminal (progress drawn)."""
    master, slave = pty.openpty()
    report = tempfile.TemporaryFile()  # not a pipe: the report must not block while progress is read
    start = time.perf_counter()
    process = subprocess.Popen([sys.executable, "-m", "usd_xform", "check", "--format", "json", "--jobs", str(jobs),
                                str(folder)], stdout=report, stderr=slave)
    os.close(slave)
    progress = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:
            break
        if not chunk:
            break
        progress += chunk
    process.wait()
    seconds = time.perf_counter() - start
    os.close(master)
    report.seek(0)
    summary = json.loads(report.read())["summary"]
    return {"jobs": jobs, "seconds": seconds, "exit": process.returncode, "files": summary["files"],
            "findings": summary["findings"], "progress_updates": progress.count(b"\r\x1b[K"),
            "last_progress": progress.decode(errors="replace").rsplit("\r\x1b[K", 1)[-1].strip()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, default=1_000_000, help="Xforms in the stage (default 1,000,000)")
    parser.add_argument("--files", type=int, default=1000, help="files for check DIR (default 1,000)")
    parser.add_argument("--jobs", type=int, default=2, help="--jobs of check DIR (default 2)")
    parser.add_argument("--only", nargs="*", default=["bare", "check", "check-j2", "mirror", "rewrite", "dir"])
    parser.add_argument("--profile", nargs="*", default=[], help="phases to profile (cProfile top 25 by cumtime)")
    parser.add_argument("--phase-timeout", type=float, default=1800, help="seconds a phase may run (default 1800)")
    parser.add_argument("--keep", metavar="DIR", help="build in DIR and keep it (reused when present)")
    parser.add_argument("--edit-mode", default="output", choices=FLOOR_MODES,
                        help="edit mode of the mirror and rewrite phases (output)")
    parser.add_argument("--floors", action="store_true",
                        help="also time usd-core's floor of --edit-mode (edit_floors.py: open + save, open + one edit"
                             " + save, open + an edit of each of the mirror's COUNT/2 targets + save)")
    parser.add_argument("--phase", help=argparse.SUPPRESS)
    parser.add_argument("--stage", help=argparse.SUPPRESS)
    parser.add_argument("--out", help=argparse.SUPPRESS)
    parser.add_argument("--profile-phase", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()

    if args.phase:
        if args.profile_phase:
            import cProfile
            import io
            import pstats

            profiler = cProfile.Profile()
            result = profiler.runcall(phase, args.phase, args.stage, args.out, args.count, args.edit_mode)
            text = io.StringIO()
            pstats.Stats(profiler, stream=text).sort_stats("cumulative").print_stats(25)
            sys.stderr.write(text.getvalue())
        else:
            result = phase(args.phase, args.stage, args.out, args.count, args.edit_mode)
        print(json.dumps(result))
        return

    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="usd-xform-scale-"))
    work.mkdir(parents=True, exist_ok=True)
    stage = work / f"scale{args.count}.usdc"
    if not stage.exists():
        start = time.perf_counter()
        build(str(stage), args.count)
        print(f"built {stage.name}: {args.count} Xforms, {stage.stat().st_size / 2**20:.0f} MiB, "
              f"{time.perf_counter() - start:.1f} s")
    results = {}
    floors = floor_phases(args.edit_mode, args.count // 2) if args.floors else ()  # the mirror's targets
    for name in ("bare", "check", "check-j2", "mirror", "rewrite", *floors):
        if name in args.only or name in floors:
            results[name] = run_phase(name, str(stage), str(work), args.count, profile=name in args.profile,
                                      timeout=args.phase_timeout, edit_mode=args.edit_mode)
    base = results.get("bare")
    if results:
        print()
        print(f"load average {os.getloadavg()[0]:.2f} (1 min) after the phases; mirror and rewrite in {args.edit_mode}")
        print_phase_table(results, "operation")
    if base:
        print_cpu_ratios(results)
    if base and floors:
        print_floors(results, modes=[args.edit_mode])
    for name in ("check", "check-j2"):
        if base and name in results:
            ratio = results[name]["seconds"] / base["seconds"]
            rss = results[name]["peak_rss_mb"] / base["peak_rss_mb"]
            print(f"{name} / bare open: {ratio:.2f}x time (target <= 3), {rss:.2f}x peak RSS (target <= 1.5): "
                  f"{'met' if ratio <= 3 and rss <= 1.5 else 'MISSED'}; load {os.getloadavg()[0]:.1f}")

    if "dir" in args.only:
        folder = work / f"files{args.files}"
        if not folder.exists():
            build_files(folder, args.files)
        serial, parallel = check_dir(folder, 1), check_dir(folder, args.jobs)
        for r in (serial, parallel):
            print(f"check DIR --jobs {r['jobs']}: {r['files']} files in {r['seconds']:.1f} s "
                  f"({r['files'] / r['seconds']:.0f} files/s), exit {r['exit']}, {r['findings']} findings, "
                  f"{r['progress_updates']} progress updates, last: {r['last_progress']!r}")
        print(f"speed-up with --jobs {args.jobs}: {serial['seconds'] / parallel['seconds']:.2f}x")
    if not args.keep:
        print(f"(work files in {work}; remove when done)")


if __name__ == "__main__":
    main()
