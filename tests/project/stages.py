"""Small real stages for the project tests (config, baseline, cache), written by usd-core."""

from __future__ import annotations

from pathlib import Path

from pxr import Gf, Sdf, Usd, UsdGeom


def write_stage(path: Path, prims: dict[str, tuple[float, float, float]], references: dict[str, str] = (),
                fmt: str | None = None) -> Path:
    """A stage at ``path`` with an Xform per entry of ``prims`` (path -> scale: a
    negative one is an XF003 warning, a zero one an XF004 error) and, per entry of
    ``references``, a prim referencing that asset path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    stage = Usd.Stage.CreateNew(str(path))
    for prim_path, scale in prims.items():
        UsdGeom.Xform.Define(stage, prim_path).AddScaleOp().Set(Gf.Vec3f(*scale))
    if prims:
        stage.SetDefaultPrim(stage.GetPrimAtPath(next(iter(prims))))
    for prim_path, asset in dict(references).items():
        stage.DefinePrim(prim_path, "Xform").GetReferences().AddReference(asset)
    stage.GetRootLayer().Save()
    if fmt is not None:
        Sdf.Layer.FindOrOpen(str(path)).Export(str(path.with_suffix(fmt)))
    return path
