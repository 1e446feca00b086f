"""Mirror benchmark: ``mirror_file`` on the scale stage of ``bench_scale.py`` (left onto
right, plane yz, behavior) next to the bare usd-core open, batched and, as the baseline
of the same run, prim by prim (every target through ``author_local``); and the
``asymmetric-pair`` rule's rig measurement (``find_rigs`` + ``measure_rig``) and
``check --select asymmetric-pair``.

With ``--skeleton J``: ``mirror_file`` of a UsdSkel skeleton of J joints (a root and
``J // 20`` chains of ten joints a side, ``Left<b>_<k>`` / ``Right<b>_<k>``) whose
SkelAnimation drives every joint over ``--frames`` time samples, next to usd-core
opening the file and reading the whole animation into numpy (``skel-read``: the
baseline of time and of peak memory), in ``output`` mode (``skel-mirror``) and in
``overlay`` mode (``skel-overlay``).  Beside each, usd-core's own floor for that mode
(``skel-floor``, ``skel-floor-overlay``): open, write arrays of the animation's size
(its own, in reversed joint order: one Vt array per attribute and time, in one
``Sdf.ChangeBlock``) and save, nothing computed; the table then shows the part of
each mirror above its floor.

Every phase runs in a fresh process and reports its own seconds and peak RSS
(``VmHWM`` from ``/proc/self/status``).  The Xform mirror writes in ``--mode`` (output,
the default, overlay or in_place); ``--floors`` adds usd-core's own floor of that
mode (``edit_floors.py``: open + save with nothing edited, open + one edit + save, open
+ an edit of each of the rig's ``COUNT / 2`` targets + save: the floor of any mirror that
writes them), each next to the bare open.

    python bench/bench_mirror.py --count 20000 --only bare mirror --floors    # the 20k-prim rig row
    python bench/bench_mirror.py --count 20000 --only bare mirror --floors --mode overlay
    python bench/bench_mirror.py --count 100000 --keep /tmp/k100          # bare, mirror, measure, check
    python bench/bench_mirror.py --count 100000 --only bare mirror per-prim  # with the per-prim baseline
    python bench/bench_mirror.py --count 1000000 --only bare mirror --keep /tmp/k1m
    python bench/bench_mirror.py --skeleton 20000 --frames 48              # skel-read, floors, mirrors
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_read import peak_rss_mb, print_phase_table, run_phase_command  # noqa: E402
from bench_scale import build  # noqa: E402
from edit_floors import (  # noqa: E402
    FLOOR_MODES,
    FLOOR_PHASES,
    floor_phase,
    floor_phases,
    is_floor_phase,
    print_cpu_ratios,
    print_floors,
)

PHASES = ("bare", "mirror", "per-prim", "measure", "check")
SKELETON_PHASES = ("skel-read", "skel-floor", "skel-mirror", "skel-floor-overlay", "skel-overlay")
ANIM = "/Rig/Skel/Anim"
CHAIN = 10  # joints per chain of the skeleton


def build_skeleton(path: str, joints: int, frames: int, seed: int = 0) -> None:
    """A SkelRoot ``/Rig`` with Skeleton ``/Rig/Skel`` of about ``joints`` joints and a
    SkelAnimation ``/Rig/Skel/Anim`` driving all of them at ``frames`` time samples
    (float3 translations, quatf rotations, half3 scales)."""
    import numpy as np
    from pxr import Usd, UsdSkel, Vt

    from usd_xform.xmath import compose_matrix, worlds_from_locals

    rng = np.random.default_rng(seed)
    names, parents = ["root"], [-1]
    for b in range(max(1, joints // (2 * CHAIN))):
        for side in ("Left", "Right"):
            joint, parent = "root", 0
            for k in range(CHAIN):
                joint = f"{joint}/{side}{b}_{k}"
                names.append(joint)
                parents.append(parent)
                parent = len(names) - 1
    count = len(names)
    translate = rng.normal(size=(count, 3))
    rotate = rng.uniform(-60, 60, (count, 3))
    rest = compose_matrix(translate=translate, rotate=rotate)
    stage = Usd.Stage.CreateNew(path)
    UsdSkel.Root.Define(stage, "/Rig")
    skel = UsdSkel.Skeleton.Define(stage, "/Rig/Skel")
    skel.CreateJointsAttr(names)
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray.FromNumpy(rest))
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray.FromNumpy(worlds_from_locals(rest, np.array(parents))))
    anim = UsdSkel.Animation.Define(stage, "/Rig/Skel/Anim")
    anim.CreateJointsAttr(names)
    translations, rotations, scales = anim.CreateTranslationsAttr(), anim.CreateRotationsAttr(), anim.CreateScalesAttr()
    for frame in range(frames):
        q = rng.normal(size=(count, 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        translations.Set(Vt.Vec3fArray.FromNumpy((translate + 0.01 * frame).astype(np.float32)), float(frame))
        rotations.Set(Vt.QuatfArray.FromNumpy(q.astype(np.float32)), float(frame))  # (x, y, z, w)
        scales.Set(Vt.Vec3hArray.FromNumpy(np.ones((count, 3), dtype=np.float16)), float(frame))
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    stage.GetRootLayer().Save()


def phase(name: str, path: str, out_dir: str, mode: str = "output") -> dict:
    """Run one phase in this process (``mode``: the Xform mirror's edit mode)."""
    from pxr import Usd, UsdGeom

    from usd_xform.check import check_file
    from usd_xform.check.options import CheckOptions
    from usd_xform.edits import batch
    from usd_xform.mirror.api import MirrorOptions, find_rigs, measure_rig, mirror_file
    from usd_xform.read import open_stage, read_stage

    result: dict = {"phase": name}
    options = MirrorOptions(plane="yz", mode="behavior", source="left", geometric=False)
    if is_floor_phase(name):
        return {"phase": name, **floor_phase(name, path), "peak_rss_mb": peak_rss_mb()}
    start, cpu = time.perf_counter(), time.process_time()
    if name == "bare":
        stage = Usd.Stage.Open(path)
        result["xformables"] = sum(1 for p in stage.Traverse() if p.IsA(UsdGeom.Xformable))
    elif name in ("mirror", "per-prim"):
        if name == "per-prim":
            batch._plan = lambda *args: None  # every target through author_local
        if mode == "in_place":
            copy = os.path.join(out_dir, f"{name}-in-place.usdc")
            shutil.copyfile(path, copy)  # not timed: the input stands in for itself
            start, cpu = time.perf_counter(), time.process_time()
            report = mirror_file(copy, options, mode="in_place")
        else:
            report = mirror_file(path, options, output=os.path.join(out_dir, f"{name}-{mode}.usdc"), mode=mode)
        rig = report.rigs[0]
        result.update(mode=mode, pairs=len(rig.pairs), written=len(rig.written), residual=rig.residual,
                      notes=len(rig.notes))
    elif name == "measure":
        stage = open_stage(path)
        xforms = read_stage(stage)
        opened = time.perf_counter()
        rig = find_rigs(stage, options, xforms=xforms, skeletons=[])[0]
        measure = measure_rig(rig, MirrorOptions(angle_tolerance=1.0, geometric=False))  # as asymmetric-pair
        result.update(open_read_seconds=opened - start, measure_seconds=time.perf_counter() - opened,
                      pairs=len(measure.pairing.pairs))
    elif name == "check":
        report = check_file(path, CheckOptions(select=["asymmetric-pair"]))
        result["findings"] = len(report.findings)
    elif name in SKELETON_PHASES:
        return skeleton_phase(name, path, out_dir)
    else:
        raise ValueError(name)
    result["seconds"] = time.perf_counter() - start
    result["cpu_seconds"] = time.process_time() - cpu
    result["peak_rss_mb"] = peak_rss_mb()
    return result


def run_phase(name: str, path: str, out_dir: str, timeout: float, mode: str = "output") -> dict:
    command = [sys.executable, __file__, "--phase", name, "--stage", path, "--out", out_dir, "--mode", mode]
    return run_phase_command(name, command, timeout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, default=100_000, help="Xforms in the stage (default 100,000)")
    parser.add_argument("--only", nargs="*", default=None, choices=PHASES + FLOOR_PHASES + SKELETON_PHASES,
                        help="phases (default: bare mirror measure check; skel-read skel-mirror with --skeleton)")
    parser.add_argument("--skeleton", type=int, metavar="J", help="mirror a skeleton of J joints instead")
    parser.add_argument("--frames", type=int, default=48, help="animation time samples of --skeleton (48)")
    parser.add_argument("--mode", default="output", choices=FLOOR_MODES, help="the Xform mirror's edit mode (output)")
    parser.add_argument("--floors", action="store_true", help="also time usd-core's floor of --mode (edit_floors.py)")
    parser.add_argument("--keep", metavar="DIR", help="build the stage in DIR and keep it (reused when present)")
    parser.add_argument("--phase-timeout", type=float, default=3600)
    parser.add_argument("--phase", help=argparse.SUPPRESS)
    parser.add_argument("--stage", help=argparse.SUPPRESS)
    parser.add_argument("--out", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.phase:
        print(json.dumps(phase(args.phase, args.stage, args.out, args.mode)))
        return

    import tempfile

    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="usd-xform-mirror-"))
    work.mkdir(parents=True, exist_ok=True)
    if args.skeleton:
        stage = work / f"skeleton{args.skeleton}x{args.frames}.usdc"
        if not stage.exists():
            build_skeleton(str(stage), args.skeleton, args.frames)
        only = args.only or list(SKELETON_PHASES)
    else:
        stage = work / f"scale{args.count}.usdc"
        if not stage.exists():
            build(str(stage), args.count)
        only = args.only or ["bare", "mirror", "measure", "check"]
    if args.floors and not args.skeleton:
        only = [*only, "bare", *floor_phases(args.mode, args.count // 2)]  # the rig's pairs: its targets
    results = {name: run_phase(name, str(stage), str(work), args.phase_timeout, args.mode)
               for name in dict.fromkeys([*PHASES, *FLOOR_PHASES, *SKELETON_PHASES, *only]) if name in only}
    print(f"load average {os.getloadavg()[0]:.2f} (1 min) after the phases")
    print_phase_table(results, baseline="skel-read" if args.skeleton else "bare")
    if not args.skeleton:
        print_cpu_ratios(results)
    if any(is_floor_phase(name) for name in results):
        print_floors(results, modes=[args.mode])
    if "mirror" in results and "per-prim" in results:
        print(f"batched mirror speed-up over per-prim: {results['per-prim']['seconds'] / results['mirror']['seconds']:.1f}x")
    if not args.keep:
        print(f"(work files in {work}; remove when done)")
    _above_floors(results)


def _animation_arrays(stage) -> list[list]:
    """The animation's translations, rotations and scales: one numpy view of each
    attribute's Vt array per time sample."""
    import numpy as np
    from pxr import UsdSkel

    anim = UsdSkel.Animation(stage.GetPrimAtPath(ANIM))
    return [[np.asarray(attr.Get(t)) for t in attr.GetTimeSamples()]
            for attr in (anim.GetTranslationsAttr(), anim.GetRotationsAttr(), anim.GetScalesAttr())]


def _write_floor(stage, layer, arrays: list[list]) -> None:
    """usd-core writing arrays of the animation's size on ``layer``: each attribute's
    arrays in reversed joint order, one Vt array per time, in one change block."""
    import numpy as np
    from pxr import Sdf, Vt

    values = [[kind.FromNumpy(np.ascontiguousarray(a[::-1])) for a in samples]
              for kind, samples in zip((Vt.Vec3fArray, Vt.QuatfArray, Vt.Vec3hArray), arrays)]
    prim = stage.GetPrimAtPath(ANIM)
    with Sdf.ChangeBlock():
        owner = Sdf.CreatePrimInLayer(layer, prim.GetPath())
        for name, samples in zip(("translations", "rotations", "scales"), values):
            attr = prim.GetAttribute(name)
            spec = layer.GetAttributeAtPath(attr.GetPath()) or Sdf.AttributeSpec(owner, name, attr.GetTypeName())
            for t, value in zip(attr.GetTimeSamples(), samples):
                layer.SetTimeSample(spec.path, t, value)


def skeleton_phase(name: str, path: str, out_dir: str) -> dict:
    """Run one ``--skeleton`` phase in this process (imports before the clock starts)."""
    import numpy as np
    from pxr import Sdf, Usd, UsdSkel, Vt  # noqa: F401  (UsdSkel, Vt: loaded before the clock)

    import usd_xform.edits  # noqa: F401  (the writer imports it on first use: loaded before the clock too)
    from usd_xform.mirror.api import MirrorOptions, mirror_file

    result: dict = {"phase": name}
    options = MirrorOptions(plane="yz", mode="behavior", source="left", geometric=False)
    start, cpu = time.perf_counter(), time.process_time()
    if name == "skel-read":
        arrays = [np.stack(samples) for samples in _animation_arrays(Usd.Stage.Open(path))]
        result.update(joints=arrays[0].shape[1], frames=len(arrays[0]),
                      animation_mb=sum(a.nbytes for a in arrays) / 2**20)
    elif name == "skel-floor":
        stage = Usd.Stage.Open(path)
        _write_floor(stage, stage.GetRootLayer(), _animation_arrays(stage))
        stage.GetRootLayer().Export(os.path.join(out_dir, f"{name}.usdc"))
    elif name == "skel-floor-overlay":
        layer = Sdf.Layer.CreateNew(os.path.join(out_dir, f"{name}.usdc"))
        layer.subLayerPaths.append(path)
        stage = Usd.Stage.Open(layer)
        _write_floor(stage, layer, _animation_arrays(stage))
        layer.Save()
    elif name in ("skel-mirror", "skel-overlay"):
        mode = "overlay" if name == "skel-overlay" else "output"
        report = mirror_file(path, options, output=os.path.join(out_dir, f"{name}.usdc"), mode=mode)
        rig = report.rigs[0]
        result.update(pairs=len(rig.pairs), samples=rig.animation.samples, joints_written=rig.animation.joints,
                      output_mb=round(os.path.getsize(os.path.join(out_dir, f"{name}.usdc")) / 1e6, 2),
                      input_mb=round(os.path.getsize(path) / 1e6, 2))
    else:
        raise ValueError(name)
    result["seconds"] = time.perf_counter() - start
    result["cpu_seconds"] = round(time.process_time() - cpu, 3)  # steadier than wall time on a loaded machine
    result["peak_rss_mb"] = peak_rss_mb()
    return result


def _above_floors(results: dict) -> None:
    """Each skeleton mirror's time above usd-core's floor of its mode, in units of the
    read: wall and CPU time."""
    read = results.get("skel-read")
    for mirror, floor in (("skel-mirror", "skel-floor"), ("skel-overlay", "skel-floor-overlay")):
        if read and mirror in results and floor in results:
            for key, what in (("seconds", "wall"), ("cpu_seconds", "CPU")):
                m, f, r = results[mirror][key], results[floor][key], read[key]
                print(f"{mirror} ({what}): {m / r:.2f}x the read = floor {f / r:.2f}x ({floor})"
                      f" + {(m - f) / r:.2f}x above it")
    if read:
        print("load average (1, 5, 15 min) after the runs: " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
