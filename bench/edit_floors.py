"""usd-core's own floor of an edit of a file, per edit mode: what any mirror or rewrite
of that file costs in usd-core whatever the edit, next to the bare open.

Each floor phase opens the stage (``Usd.Stage.Open``, as the bare open does; the
stage must be composed to read the worlds an edit needs), traverses it, makes
``edits`` edits (0: none; 1: one ``xformOp:translate`` default of the first
Xformable), and writes the result the way the mode writes (as
:class:`usd_xform.edits.EditSession` does it, in usd-core calls only):

``output``
    the input copied by bytes beside the output, the stage opened on the copy,
    the edit, the copy's layer saved in place (``Sdf.Layer.Save``; with no edit
    ``Save(force=True)``, which writes it whole);
``overlay``
    a new layer sublayering the input, the stage opened on it, the edit in the
    overlay, the overlay saved;
``in_place``
    the stage opened on (a copy of) the input, the edit, the layer saved in place.

    from edit_floors import floor_phase, FLOOR_PHASES   # phases "floor-<mode>-<edits>"
"""

from __future__ import annotations

import os
import shutil
import time

FLOOR_MODES = ("output", "overlay", "in_place")
#: Phase names: ``floor-<mode>-0`` (nothing edited) and ``floor-<mode>-1`` (one edit).
FLOOR_PHASES = tuple(f"floor-{mode}-{edits}" for mode in FLOOR_MODES for edits in (0, 1))


def floor_work_files(stage_path: str) -> dict[str, str]:
    """The files the floor phases write, beside the stage."""
    stem, suffix = os.path.splitext(stage_path)
    return {"copy": f"{stem}.floor-copy{suffix}", "overlay": f"{stem}.floor-overlay{suffix}",
            "inplace": f"{stem}.floor-inplace{suffix}"}


def floor_phase(name: str, stage_path: str) -> dict:
    """Run the floor phase ``name`` (one of :data:`FLOOR_PHASES`) on ``stage_path`` in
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
    if edits:
        prim = xformables[0]
        attr = prim.GetAttribute("xformOp:translate") or UsdGeom.Xformable(prim).AddTranslateOp(opSuffix="floor")
        attr.Set(Gf.Vec3d(1.0, 2.0, 3.0))
    stage.GetRootLayer().Save(force=not edits)
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    for path in files.values():
        if os.path.exists(path):
            os.remove(path)
    return {"seconds": seconds, "cpu_seconds": cpu, "xformables": len(xformables)}


def print_floors(results: dict[str, dict], base: str = "bare", modes=FLOOR_MODES) -> None:
    """One line per mode: the floors' seconds and their ratio to ``results[base]`` (wall,
    and CPU where both have it)."""
    for mode in modes:
        cells = []
        for edits, what in ((0, "open+save"), (1, "open+1 edit+save")):
            r = results.get(f"floor-{mode}-{edits}")
            if r is not None:
                cells.append(f"{what} {_ratios(r, results[base])}")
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
