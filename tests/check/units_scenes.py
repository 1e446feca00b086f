"""Generated shots for the units and up-axis rules (XF021-XF023): real layers written by
usd-core, assets of known size in known units, composed into shots.

Every asset is a cube of edge ``EDGE`` asset units centred at ``(0, 0, H)`` along its up
axis (so lying on its side shows in the bounds), under an Xform root with the asset as
default prim.
"""

from __future__ import annotations

from pathlib import Path

from pxr import Gf, Sdf, Usd, UsdGeom

EDGE = 2.0
#: Height of the cube's centre above the asset's origin, along its up axis (asset units).
HEIGHT = 3.0


def write_asset(path: Path, mpu: float | None, up: str | None, name: str = "Asset", root_ops=None,
                extra=None) -> Path:
    """A layer with ``/name`` (default prim, Xform) holding a cube; ``mpu`` / ``up``
    None leave the metadata unauthored; ``root_ops(xformable)`` authors ops on the root."""
    stage = Usd.Stage.CreateNew(str(path))
    if mpu is not None:
        stage.SetMetadata("metersPerUnit", mpu)
    if up is not None:
        stage.SetMetadata("upAxis", up)
    root = UsdGeom.Xform.Define(stage, f"/{name}")
    stage.SetDefaultPrim(root.GetPrim())
    cube = UsdGeom.Cube.Define(stage, f"/{name}/Geo")
    cube.CreateSizeAttr(EDGE)
    centre = [0.0, 0.0, 0.0]
    centre["XYZ".index(up or "Y") if (up or "Y") in "XYZ" else 1] = HEIGHT
    cube.AddTranslateOp().Set(Gf.Vec3d(*centre))
    cube.CreateExtentAttr([(-EDGE / 2,) * 3, (EDGE / 2,) * 3])
    if root_ops is not None:
        root_ops(root)
    if extra is not None:
        extra(stage)
    stage.GetRootLayer().Save()
    return path


def write_shot(path: Path, mpu: float | None, up: str | None, arcs, sublayers=()) -> Path:
    """A shot layer: ``arcs`` is ``[(prim path, asset path, kind, ops)]`` with kind
    ``reference`` / ``payload`` / ``instanceable`` and ``ops(xformable)`` authoring the
    prim's placement (or None)."""
    stage = Usd.Stage.CreateNew(str(path))
    if mpu is not None:
        stage.SetMetadata("metersPerUnit", mpu)
    if up is not None:
        stage.SetMetadata("upAxis", up)
    for sub in sublayers:
        stage.GetRootLayer().subLayerPaths.append(str(sub))
    UsdGeom.Xform.Define(stage, "/Shot")
    stage.SetDefaultPrim(stage.GetPrimAtPath("/Shot"))
    for prim_path, asset, kind, ops in arcs:
        xform = UsdGeom.Xform.Define(stage, prim_path)
        prim = xform.GetPrim()
        if kind == "payload":
            prim.GetPayloads().AddPayload(str(asset))
        else:
            prim.GetReferences().AddReference(str(asset))
        if kind == "instanceable":
            prim.SetInstanceable(True)
        if ops is not None:
            ops(xform)
    stage.GetRootLayer().Save()
    return path


def translate(x: float, y: float, z: float):
    def ops(xformable: UsdGeom.Xformable) -> None:
        xformable.AddTranslateOp().Set(Gf.Vec3d(x, y, z))
    return ops


def place(t, rotate_about_up: float, up: str = "Y"):
    """A placement: translate then a rotation about the shot's up axis."""
    def ops(xformable: UsdGeom.Xformable) -> None:
        xformable.AddTranslateOp().Set(Gf.Vec3d(*t))
        (xformable.AddRotateYOp if up == "Y" else xformable.AddRotateZOp)().Set(rotate_about_up)
    return ops


def corrective(scale: float | None = None, rotate_x: float | None = None, suffix: str = "unitsResolve", t=(0, 0, 0)):
    """A placement translate and a hand-made corrective (innermost)."""
    def ops(xformable: UsdGeom.Xformable) -> None:
        xformable.AddTranslateOp().Set(Gf.Vec3d(*t))
        if scale is not None:
            xformable.AddScaleOp(UsdGeom.XformOp.PrecisionDouble, suffix).Set(Gf.Vec3d(scale, scale, scale))
        if rotate_x is not None:
            xformable.AddRotateXOp(UsdGeom.XformOp.PrecisionDouble, suffix).Set(rotate_x)
    return ops


def world_bounds_m(stage: Usd.Stage, path: str) -> Gf.Range3d:
    """The world bounds of ``path`` in metres (BBoxCache, default purpose)."""
    cache = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_])
    box = cache.ComputeWorldBound(stage.GetPrimAtPath(path)).ComputeAlignedRange()
    mpu = UsdGeom.GetStageMetersPerUnit(stage)
    return Gf.Range3d(box.GetMin() * mpu, box.GetMax() * mpu)


def own_bounds_m(asset: Path) -> tuple[Gf.Range3d, str]:
    """The asset's own world bounds in metres (its default prim) and its up axis."""
    stage = Usd.Stage.Open(str(asset))
    return world_bounds_m(stage, str(stage.GetDefaultPrim().GetPath())), UsdGeom.GetStageUpAxis(stage)


def layer_with_metrics(path: Path, mpu: float | None, up: str | None, body: str = "") -> Path:
    """A text layer with raw metadata values (for invalid ones usd-core's API refuses)."""
    meta = []
    if mpu is not None:
        meta.append(f"    metersPerUnit = {mpu}")
    if up is not None:
        meta.append(f'    upAxis = "{up}"')
    path.write_text("#usda 1.0\n(\n" + "\n".join(meta) + "\n)\n" + body)
    Sdf.Layer.FindOrOpen(str(path))  # it opens
    return path
