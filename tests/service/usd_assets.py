"""USD files the service tests generate (with usd-core), and httpx upload helpers."""

from __future__ import annotations

from pathlib import Path

from pxr import Gf, Sdf, Usd, UsdGeom, UsdUtils


def write_sheared(path: Path) -> Path:
    """A stage with one clean Xform and one whose matrix op is sheared (XF001)."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    world = UsdGeom.Xform.Define(stage, "/World")
    world.AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    bad = UsdGeom.Xform.Define(stage, "/World/Sheared")
    bad.AddTransformOp().Set(Gf.Matrix4d(1, 0, 0, 0, 0.5, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1))
    stage.GetRootLayer().Save()
    return path


def write_clean(path: Path) -> Path:
    stage = Usd.Stage.CreateNew(str(path))
    a = UsdGeom.Xform.Define(stage, "/A")
    a.AddTranslateOp().Set(Gf.Vec3d(0, 1, 0))
    a.AddRotateXYZOp().Set(Gf.Vec3f(10, 20, 30))
    stage.GetRootLayer().Save()
    return path


def write_many(path: Path, count: int, samples: int = 0) -> Path:
    """``count`` Xforms with a translate each under /Root (written as text, then in
    ``path``'s format by usd-core); with ``samples``, the translates are animated over
    that many time codes (a check then reads every one: seconds for a few thousand prims)."""

    def translate(i: int) -> str:
        if not samples:
            return f"double3 xformOp:translate = ({i}, 0, 0)"
        return "double3 xformOp:translate.timeSamples = {" + ", ".join(f"{t}: ({i}, {t}, 0)" for t in range(samples)) + "}"

    prims = "".join(
        f'    def Xform "P{i}"\n    {{\n        {translate(i)}\n'
        f'        uniform token[] xformOpOrder = ["xformOp:translate"]\n    }}\n'
        for i in range(count)
    )
    text = path.with_suffix(".text.usda")
    text.write_text(f'#usda 1.0\n\ndef Xform "Root"\n{{\n{prims}}}\n')
    if path.suffix != ".usda":
        assert Sdf.Layer.FindOrOpen(str(text)).Export(str(path))
        text.unlink()
    else:
        text.rename(path)
    return path


def write_referencing(path: Path, asset: str) -> Path:
    """A stage whose /World references ``asset`` (as authored)."""
    path.write_text(f'#usda 1.0\n\ndef Xform "World" (\n    references = @{asset}@\n)\n{{\n}}\n')
    return path


def upload(path: Path, name: str | None = None) -> dict:
    """``files=`` for httpx: ``path`` in the form field ``file``."""
    return {"file": (name or path.name, path.read_bytes(), "application/octet-stream")}


def write_quaternion(path: Path, q=(2.0, 0.0, 0.0, 0.0)) -> Path:
    """/World/Spin with an orient op of length != 1 (XF006, safely fixable)."""
    stage = Usd.Stage.CreateNew(str(path))
    spin = UsdGeom.Xform.Define(stage, "/World/Spin")
    spin.AddTranslateOp().Set(Gf.Vec3d(1, 0, 0))
    spin.AddOrientOp().Set(Gf.Quatf(*q))
    stage.GetRootLayer().Save()
    return path


def export(source: Path, target: Path) -> Path:
    """``source`` re-encoded as ``target`` (.usdc by Sdf export, .usdz as a package)."""
    if target.suffix == ".usdz":
        assert UsdUtils.CreateNewUsdzPackage(str(source), str(target))
    else:
        assert Sdf.Layer.FindOrOpen(str(source)).Export(str(target))
    return target


def descendants(pid: int) -> dict[int, int]:
    """``{pid: parent pid}`` of every process below ``pid`` (read from /proc)."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            parents[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    found, frontier = {}, [pid]
    while frontier:
        parent = frontier.pop()
        for child, ppid in parents.items():
            if ppid == parent and child not in found:
                found[child] = ppid
                frontier.append(child)
    return found


def worker_pids(server_pid: int) -> list[int]:
    """The server's worker processes: the children of its forkserver (grandchildren of the server)."""
    tree = descendants(server_pid)
    return sorted(p for p, parent in tree.items() if parent != server_pid)


def cpu_ticks(pid: int) -> int:
    """utime + stime of ``pid`` in clock ticks (0 when it is gone)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0
    return int(fields[11]) + int(fields[12])
