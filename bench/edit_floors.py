"""usd-core's own floor of an edit of a file, per edit mode: what any mirror or rewrite
of that file costs in usd-core whatever the edit, next to the bare open.

Each floor phase opens the stage (``Usd.Stage.Open``, as the bare open does; the
stage must be composed to read the worlds an edit needs), traverses it, makes
``edits`` edits (0: none; 1: one ``xformOp:translate`` default of the first
Xformable, through ``Usd``; N > 1: an ``xformOp:translate`` default on each of the
first N Xformables, through ``Sdf`` in one ``Sdf.ChangeBlock``, the cheapest way
usd-core authors N values: a spec found or created and one value set per prim, so
the floor of any edit of N prims), and writes the result the way the mode writes (as
:class:`usd_xform.edits.EditSession` does it, in usd-core calls only):

``output``
    the input copied by bytes beside the output, the stage opened on the copy,
    the edit, the copy's layer exported to a new file beside it (``Sdf.Layer.Export``,
    a compact crate), the copy removed;
``overlay``
    a new layer sublayering the input, the stage opened on it, the edit in the
    overlay, the overlay saved;
``in_place``
    the stage opened on (a copy of) the input, the edit, the layer exported beside it.

    from edit_floors import floor_phase, floor_phases, is_floor_phase   # "floor-<mode>-<edits>"

Run as a script, it compares the two ways of writing an edited crate layer, each phase
in a fresh process, on ``bench_read.py``'s stage of ``--count`` Xforms: ``save`` (the
copy's layer saved in place, ``Sdf.Layer.Save``: usd-core appends what changed and
leaves the replaced values and the old tables in the file as dead bytes) and
``export`` (the way above), after one edit and after every Xformable's translate is
edited, in ``--rounds`` successive edits (each round edits the previous round's
output).  It prints each way's seconds, CPU seconds, peak RSS and output size (after
each round) and their ratios to ``save`` of the same edits.

    python bench/edit_floors.py [--count 100000] [--rounds 3] [--keep DIR]
"""

from __future__ import annotations

import json
import os
import shutil
import time

FLOOR_MODES = ("output", "overlay", "in_place")
#: Phase names: ``floor-<mode>-0`` (nothing edited) and ``floor-<mode>-1`` (one edit);
#: ``floor-<mode>-<N>`` (N edits) is a floor phase too (:func:`is_floor_phase`).
FLOOR_PHASES = tuple(f"floor-{mode}-{edits}" for mode in FLOOR_MODES for edits in (0, 1))


def floor_phases(mode: str, edits: int = 1) -> list[str]:
    """The floor phases of ``mode``: nothing edited, one edit and, when ``edits`` > 1,
    ``edits`` edits (the number of prims the measured operation edits)."""
    return [f"floor-{mode}-{n}" for n in sorted({0, 1, edits})]


def is_floor_phase(name: str) -> bool:
    """Whether ``name`` is ``floor-<mode>-<edits>``."""
    parts = name.split("-")
    return len(parts) == 3 and parts[0] == "floor" and parts[1] in FLOOR_MODES and parts[2].isdigit()


def floor_work_files(stage_path: str) -> dict[str, str]:
    """The files the floor phases write, beside the stage."""
    stem, suffix = os.path.splitext(stage_path)
    return {"copy": f"{stem}.floor-copy{suffix}", "overlay": f"{stem}.floor-overlay{suffix}",
            "inplace": f"{stem}.floor-inplace{suffix}", "export": f"{stem}.floor-export{suffix}"}


def floor_phase(name: str, stage_path: str) -> dict:
    """Run the floor phase ``name`` (``floor-<mode>-<edits>``) on ``stage_path`` in
    this process; returns ``{"seconds": wall seconds, "cpu_seconds": this process's CPU
    seconds, "xformables": count}``.  The files
    it writes are removed before it returns (not timed)."""
    from pxr import Gf, Sdf, Usd, UsdGeom

    _, mode, edits = name.split("-")
    edits = int(edits)
    files = floor_work_files(stage_path)
    if mode == "in_place":
        shutil.copyfile(stage_path, files["inplace"])  # the input stands in for itself: not timed
    start, cpu = time.perf_counter(), time.process_time()
    if mode == "output":
        shutil.copyfile(stage_path, files["copy"])
        stage = Usd.Stage.Open(files["copy"])
    elif mode == "overlay":
        overlay = Sdf.Layer.CreateNew(files["overlay"])
        overlay.subLayerPaths.append(os.path.basename(stage_path))
        stage = Usd.Stage.Open(overlay)
    else:
        stage = Usd.Stage.Open(files["inplace"])
    xformables = [p for p in stage.Traverse() if p.IsA(UsdGeom.Xformable)]
    if edits == 1:
        prim = xformables[0]
        attr = prim.GetAttribute("xformOp:translate") or UsdGeom.Xformable(prim).AddTranslateOp(opSuffix="floor")
        attr.Set(Gf.Vec3d(1.0, 2.0, 3.0))
    elif edits:
        _author_translates(stage.GetRootLayer(), [p.GetPath() for p in xformables[:edits]])
    if mode == "overlay":
        stage.GetRootLayer().Save(force=not edits)
    else:
        _write(stage.GetRootLayer(), files["export"], "export", force=not edits)
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    for path in files.values():
        if os.path.exists(path):
            os.remove(path)
    return {"seconds": seconds, "cpu_seconds": cpu, "xformables": len(xformables)}


def _author_translates(layer, paths) -> None:
    """An ``xformOp:translate`` default on each prim path in ``layer``: the spec found
    (or the prim and attribute specs created), one value set, in one change block."""
    from pxr import Gf, Sdf

    name, double3 = "xformOp:translate", Sdf.ValueTypeNames.Double3
    with Sdf.ChangeBlock():
        for i, path in enumerate(paths):
            spec = layer.GetAttributeAtPath(path.AppendProperty(name))
            if spec is None:
                spec = Sdf.AttributeSpec(Sdf.CreatePrimInLayer(layer, path), name, double3)
            spec.default = Gf.Vec3d(1.0, i, 3.0)


def _write(layer, path: str, way: str, force: bool = False) -> None:
    """Write the edited ``layer``: ``save`` in place (``force``: even when nothing changed),
    or ``export`` to ``path``."""
    if not (layer.Save(force=force) if way == "save" else layer.Export(path)):
        raise RuntimeError(f"{way} of {layer.identifier} failed")


#: Ways of writing an edited crate layer compared by the script; ``save`` is the baseline.
WRITE_WAYS = ("save", "export")
#: What the compared phases edit: one translate, or every Xformable's authored translate.
WRITE_EDITS = ("1", "all")


def write_phase(way: str, edits: str, rounds: int, stage_path: str, out_dir: str) -> dict:
    """``rounds`` successive edits of ``stage_path``, each of the previous round's output:
    copy beside the output, open, edit, write the ``way`` way (:data:`WRITE_WAYS`), the
    copy removed (``export``) or renamed to the output (``save``).  Returns per-round
    wall and CPU seconds and output sizes (MB), and whether usd-core reads back the last
    round's values."""
    from pxr import Gf, Sdf, Usd, UsdGeom

    source, seconds, cpu_seconds, sizes = stage_path, [], [], []
    for round_ in range(rounds):
        work = os.path.join(out_dir, f".{way}-{edits}.work.usdc")
        out = os.path.join(out_dir, f"{way}-{edits}-{round_}.usdc")
        start, cpu = time.perf_counter(), time.process_time()
        shutil.copyfile(source, work)
        stage = Usd.Stage.Open(work)
        layer = stage.GetRootLayer()
        xformables = [p for p in stage.Traverse() if p.IsA(UsdGeom.Xformable)]
        specs = [s for s in (layer.GetAttributeAtPath(p.GetPath().AppendProperty("xformOp:translate"))
                             for p in xformables) if s is not None]
        specs = specs if edits == "all" else specs[:1]
        with Sdf.ChangeBlock():
            for i, spec in enumerate(specs):
                spec.default = Gf.Vec3d(round_ + 1.0, i, 0.5)
        if way == "save":
            _write(layer, out, way)
            os.replace(work, out)
        else:
            _write(layer, out, way)
            os.remove(work)
        seconds.append(time.perf_counter() - start)
        cpu_seconds.append(time.process_time() - cpu)
        sizes.append(os.path.getsize(out) / 1e6)
        paths = [s.path for s in specs]
        del stage, layer, specs, xformables
        if source != stage_path:
            os.remove(source)
        source = out
    written = Sdf.Layer.OpenAsAnonymous(source)
    exact = all(written.GetAttributeAtPath(path).default == Gf.Vec3d(rounds, i, 0.5) for i, path in enumerate(paths))
    os.remove(source)
    return {"seconds": sum(seconds), "cpu_seconds": sum(cpu_seconds), "round_seconds": seconds,
            "input_mb": os.path.getsize(stage_path) / 1e6, "output_mb": sizes, "edited": len(paths),
            "read_back": exact}


def print_floors(results: dict[str, dict], base: str = "bare", modes=FLOOR_MODES) -> None:
    """One line per mode: the floors' seconds and their ratio to ``results[base]`` (wall,
    and CPU where both have it)."""
    for mode in modes:
        cells = []
        counts = sorted(int(name.rsplit("-", 1)[1]) for name in results
                        if is_floor_phase(name) and name.split("-")[1] == mode)
        for edits in counts:
            what = {0: "open+save", 1: "open+1 edit+save"}.get(edits, f"open+{edits:,} edits+save")
            cells.append(f"{what} {_ratios(results[f'floor-{mode}-{edits}'], results[base])}")
        if cells:
            print(f"usd-core floor, {mode:<9}: " + "; ".join(cells) + " the bare open")


def print_cpu_ratios(results: dict[str, dict], base: str = "bare") -> None:
    """One line: each phase's CPU seconds and ratio to ``results[base]`` (the process's
    own CPU time, less sensitive than wall time to the other load of the machine)."""
    bare = results.get(base, {}).get("cpu_seconds")
    if bare:
        print("cpu seconds: " + "; ".join(f"{name} {r['cpu_seconds']:.2f} ({r['cpu_seconds'] / bare:.2f}x)"
                                          for name, r in results.items() if "cpu_seconds" in r))


def _ratios(r: dict, base: dict) -> str:
    text = f"{r['seconds']:.2f} s = {r['seconds'] / base['seconds']:.2f}x"
    if r.get("cpu_seconds") and base.get("cpu_seconds"):
        text += f" (cpu {r['cpu_seconds']:.2f} s = {r['cpu_seconds'] / base['cpu_seconds']:.2f}x)"
    return text


def main() -> None:
    import argparse
    import sys
    import tempfile

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from bench_read import build, peak_rss_mb, run_phase_command

    parser = argparse.ArgumentParser(description="save in place against export, for an edited crate layer")
    parser.add_argument("--count", type=int, default=100_000, help="Xforms of bench_read.py's stage (100,000)")
    parser.add_argument("--rounds", type=int, default=3, help="successive edits, each of the last output (3)")
    parser.add_argument("--keep", metavar="DIR", help="build the stage in DIR and keep it (reused when present)")
    parser.add_argument("--phase", nargs=5, metavar=("WAY", "EDITS", "ROUNDS", "STAGE", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.phase:
        way, edits, rounds, stage, out = args.phase
        print(json.dumps({**write_phase(way, edits, int(rounds), stage, out), "peak_rss_mb": peak_rss_mb()}))
        return
    directory = args.keep or tempfile.mkdtemp(prefix="edit-floors-")
    stage = os.path.join(directory, f"nested{args.count}.usdc")
    if not os.path.exists(stage):
        build(stage, args.count)
    print(f"{stage}: {os.path.getsize(stage) / 1e6:.1f} MB, {args.count} Xforms, {args.rounds} rounds;"
          f" load average {os.getloadavg()[0]:.2f} before")
    print(f"{'way':<8}{'edits':>7}{'seconds':>9}{'cpu s':>8}{'RSS MiB':>9}{'x save time':>13}{'x save cpu':>12}"
          f"{'x save RSS':>12}  output MB per round (x input)  read back")
    for edits in WRITE_EDITS:
        base = None
        for way in WRITE_WAYS:
            r = run_phase_command(way, [sys.executable, __file__, "--phase", way, edits, str(args.rounds), stage, directory])
            base = base or r
            sizes = ", ".join(f"{mb:.1f} ({mb / r['input_mb']:.2f}x)" for mb in r["output_mb"])
            print(f"{way:<8}{r['edited']:>7}{r['seconds']:>9.2f}{r['cpu_seconds']:>8.2f}{r['peak_rss_mb']:>9.0f}"
                  f"{r['seconds'] / base['seconds']:>13.2f}{r['cpu_seconds'] / base['cpu_seconds']:>12.2f}"
                  f"{r['peak_rss_mb'] / base['peak_rss_mb']:>12.2f}  {sizes}  {r['read_back']}")
    print(f"load average (1, 5, 15 min) after: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if not args.keep:
        shutil.rmtree(directory)


if __name__ == "__main__":
    main()
