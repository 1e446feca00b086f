"""EditSession: output / overlay / in-place writes, atomic, on real usd-core stages."""

from __future__ import annotations

import gc
import hashlib
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdUtils

from usd_xform.edits import EditMode, EditSession
from usd_xform.errors import InputError, OutputError, UsageError


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _scene(directory: Path, name: str = "shot.usda") -> Path:
    """A Z-up, 30 fps shot that references a model in a sibling folder and has a texture path."""
    (directory / "assets").mkdir(parents=True, exist_ok=True)
    model = Usd.Stage.CreateNew(str(directory / "assets" / "model.usda"))
    UsdGeom.Xform.Define(model, "/Model")
    UsdGeom.Cube.Define(model, "/Model/Geo")
    model.SetDefaultPrim(model.GetPrimAtPath("/Model"))
    model.GetRootLayer().Save()
    (directory / "assets" / "wood.png").write_bytes(b"not really a png")

    stage = Usd.Stage.CreateNew(str(directory / name))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    stage.SetTimeCodesPerSecond(30)
    world = UsdGeom.Xform.Define(stage, "/World")
    chair = UsdGeom.Xform.Define(stage, "/World/Chair")
    chair.GetPrim().GetReferences().AddReference("./assets/model.usda")
    chair.AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    world.GetPrim().CreateAttribute("texture", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath("./assets/wood.png"))
    stage.SetDefaultPrim(world.GetPrim())
    stage.GetRootLayer().Save()
    return directory / name


def _edit(session: EditSession) -> None:
    chair = session.stage.GetPrimAtPath("/World/Chair")
    UsdGeom.Xformable(chair).GetOrderedXformOps()[0].Set(Gf.Vec3d(7, 8, 9))


def _translate(path: Path) -> Gf.Vec3d:
    stage = Usd.Stage.Open(str(path))
    assert not stage.GetCompositionErrors()
    assert stage.GetPrimAtPath("/World/Chair/Geo").IsValid(), "the reference must still resolve"
    return UsdGeom.Xformable(stage.GetPrimAtPath("/World/Chair")).GetLocalTransformation().ExtractTranslation()


def _texture(path: Path) -> str:
    stage = Usd.Stage.Open(str(path))
    return stage.GetPrimAtPath("/World").GetAttribute("texture").Get().resolvedPath


@pytest.mark.parametrize("suffix", [".usda", ".usdc", ".usd"])
def test_output_in_another_directory_keeps_references_resolving(tmp_path, suffix):
    src = _scene(tmp_path / "in")
    before = _digest(src)
    (tmp_path / "out" / "deep").mkdir(parents=True)
    out = tmp_path / "out" / "deep" / f"shot{suffix}"
    session = EditSession.open(src, "output", out)
    _edit(session)
    assert session.save() == out
    assert _translate(out) == Gf.Vec3d(7, 8, 9)
    assert Path(_texture(out)) == tmp_path / "in" / "assets" / "wood.png"
    assert _digest(src) == before
    head = out.read_bytes()[:8]
    assert head.startswith(b"#usda") == (suffix in (".usda", ".usd")), "a .usd output keeps the input's encoding"
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")], "no temporary file left behind"


@pytest.mark.parametrize("mode", ["output", "in_place", "overlay"])
def test_the_input_layer_is_not_edited_in_memory(tmp_path, mode):
    src = _scene(tmp_path)
    held = Usd.Stage.Open(str(src))  # another stage sharing the input's layer
    session = EditSession.open(src, mode, None if mode == "in_place" else tmp_path / "out.usda")
    _edit(session)
    assert not held.GetRootLayer().dirty
    assert _translate_of(held) == Gf.Vec3d(1, 2, 3)
    assert session.edit_layer != held.GetRootLayer()
    session.save()
    assert _translate_of(held) == Gf.Vec3d(1, 2, 3)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")], "the copy is never written"


def _translate_of(stage: Usd.Stage) -> Gf.Vec3d:
    return UsdGeom.Xformable(stage.GetPrimAtPath("/World/Chair")).GetLocalTransformation().ExtractTranslation()


def test_output_same_directory_and_stage_metadata(tmp_path):
    src = _scene(tmp_path)
    out = tmp_path / "edited.usdc"
    session = EditSession.open(src, EditMode.OUTPUT, out)
    _edit(session)
    session.save()
    stage = Usd.Stage.Open(str(out))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert stage.GetTimeCodesPerSecond() == 30
    assert _translate(out) == Gf.Vec3d(7, 8, 9)


def test_overlay_holds_only_the_edits_and_composes_to_the_edited_stage(tmp_path):
    src = _scene(tmp_path / "in")
    before = _digest(src)
    (tmp_path / "fix").mkdir()
    out = tmp_path / "fix" / "shot.fix.usda"
    session = EditSession.open(src, "overlay", out)
    assert session.stage.GetEditTarget().GetLayer() == session.edit_layer
    _edit(session)
    session.save()
    assert _digest(src) == before
    layer = Sdf.Layer.OpenAsAnonymous(str(out))
    assert list(layer.subLayerPaths) == ["../in/shot.usda"]
    specs = []
    layer.Traverse(Sdf.Path.absoluteRootPath, lambda p: specs.append(p))
    assert {str(p) for p in specs if p.IsPropertyPath()} == {"/World/Chair.xformOp:translate"}
    stage = Usd.Stage.Open(str(out))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert stage.GetTimeCodesPerSecond() == 30
    assert stage.GetDefaultPrim().GetPath() == Sdf.Path("/World")
    assert _translate(out) == Gf.Vec3d(7, 8, 9)
    fresh = Sdf.Layer.OpenAsAnonymous(str(src))
    assert fresh.GetAttributeAtPath("/World/Chair.xformOp:translate").default == Gf.Vec3d(1, 2, 3)


def test_in_place_replaces_atomically_and_keeps_permissions(tmp_path):
    src = _scene(tmp_path)
    os.chmod(src, 0o640)
    inode = src.stat().st_ino
    session = EditSession.open(src, "in_place")
    _edit(session)
    assert session.save() == src
    assert src.stat().st_mode & 0o777 == 0o640
    assert src.stat().st_ino != inode, "replaced by rename, not rewritten in place"
    assert Sdf.Layer.OpenAsAnonymous(str(src)).GetAttributeAtPath(
        "/World/Chair.xformOp:translate").default == Gf.Vec3d(7, 8, 9)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["assets", "shot.usda"]


def _package(tmp_path: Path) -> Path:
    """A usdz whose root layer references a layer and a texture inside the package."""
    src = _scene(tmp_path / "pkgsrc")
    path = tmp_path / "pkg" / "shot.usdz"
    path.parent.mkdir()
    assert UsdUtils.CreateNewUsdzPackage(str(src), str(path))
    return path


def test_usdz_input_to_layer_output_points_into_the_package(tmp_path):
    pkg = _package(tmp_path)
    before = _digest(pkg)
    out = tmp_path / "out" / "shot.usda"
    out.parent.mkdir()
    session = EditSession.open(pkg, "output", out)
    _edit(session)
    session.save()
    assert _translate(out) == Gf.Vec3d(7, 8, 9)
    assert "shot.usdz[" in _texture(out)
    assert _digest(pkg) == before


@pytest.mark.parametrize("in_place", [False, True])
def test_usdz_input_repackaged(tmp_path, in_place):
    pkg = _package(tmp_path)
    members = zipfile.ZipFile(pkg).namelist()
    if in_place:
        session, out = EditSession.open(pkg, "in_place"), pkg
    else:
        out = tmp_path / "shot.edit.usdz"
        session = EditSession.open(pkg, "output", out)
    _edit(session)
    session.save()
    assert zipfile.ZipFile(out).namelist() == members
    assert _translate(out) == Gf.Vec3d(7, 8, 9)
    assert _texture(out).startswith(f"{out}[")
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]


def test_layer_input_packaged_as_usdz(tmp_path):
    src = _scene(tmp_path / "in")
    out = tmp_path / "shot.usdz"
    session = EditSession.open(src, "output", out)
    _edit(session)
    session.save()
    names = zipfile.ZipFile(out).namelist()
    assert names[0] == "shot.usdc" and any(n.endswith("model.usda") for n in names)
    assert _translate(out) == Gf.Vec3d(7, 8, 9)
    assert ".usdz[" in _texture(out)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_corpus_usdz_to_usda_resolves_its_texture(corpus, tmp_path):
    pkg = corpus / "usdwg/test_assets/USDZ/CesiumMan/CesiumMan.usdz"
    before = _digest(pkg)
    out = tmp_path / "cesium.usda"
    EditSession.open(pkg, "output", out).save()
    stage = Usd.Stage.Open(str(out))
    texture = stage.GetPrimAtPath("/CesiumMan/Materials/Cesium_Man_effect/diffuseColor_texture")
    resolved = texture.GetAttribute("inputs:file").Get().resolvedPath
    assert resolved.startswith(str(pkg)) and resolved.endswith("[0/CesiumMan_img0.jpg]")
    assert _digest(pkg) == before


@pytest.mark.parametrize("mode, output, error, match", [
    ("output", "{src}", OutputError, "the output is the input"),
    ("overlay", "{src}", OutputError, "the output is the input"),
    ("output", "{tmp}/missing/out.usda", OutputError, "does not exist"),
    ("output", "{tmp}/out.txt", OutputError, "unsupported output extension"),
    ("overlay", "{tmp}/out.usdz", OutputError, "unsupported output extension"),
    ("output", "{tmp}", OutputError, "unsupported output extension|is a directory"),
    ("output", None, UsageError, "needs an output path"),
    ("in_place", "{tmp}/other.usda", UsageError, "takes no output path"),
    ("sideways", "{tmp}/out.usda", UsageError, "unknown edit mode"),
])
def test_refusals_write_nothing(tmp_path, mode, output, error, match):
    src = _scene(tmp_path)
    before = sorted(tmp_path.rglob("*"))
    digest = _digest(src)
    out = output.format(src=src, tmp=tmp_path) if output else None
    with pytest.raises(error, match=match):
        EditSession.open(src, mode, out)
    assert sorted(tmp_path.rglob("*")) == before
    assert _digest(src) == digest


def test_directory_named_like_a_layer_is_refused(tmp_path):
    src = _scene(tmp_path)
    (tmp_path / "taken.usda").mkdir()
    with pytest.raises(OutputError, match="is a directory"):
        EditSession.open(src, "output", tmp_path / "taken.usda")


def test_missing_input_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="nope.usda"):
        EditSession.open(tmp_path / "nope.usda", "output", tmp_path / "out.usda")


@pytest.mark.parametrize("suffix", [".usda", ".usdc"])  # a work file, an in-memory copy
def test_failed_write_leaves_the_destination_alone(tmp_path, suffix):
    src = _scene(tmp_path / "in")
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    session = EditSession.open(src, "output", out_dir / f"shot{suffix}")
    _edit(session)
    shutil.rmtree(out_dir)  # the destination vanished between open and save
    with pytest.raises(OutputError, match="cannot write"):
        session.save()
    assert not out_dir.exists()


def test_unwritable_destination_is_an_output_error(tmp_path):
    src = _scene(tmp_path)
    with pytest.raises(OutputError, match="/proc/shot.usda: cannot write"):
        EditSession.open(src, "output", "/proc/shot.usda")  # its work file cannot be made there
    session = EditSession.open(src, "output", "/proc/shot.usdc")  # an in-memory copy: refused on save
    with pytest.raises(OutputError, match="/proc/shot.usdc"):
        session.save()


# -- work files, masks ---------------------------------------------------------------


def _crate_scene(path: Path, groups: int = 6, per_group: int = 20) -> None:
    """Groups of Xforms with translate / rotateXYZ / scale, every fifth one animated."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    for g in range(groups):
        UsdGeom.Xform.Define(stage, f"/World/G{g}").AddTranslateOp().Set(Gf.Vec3d(g, 0, 0))
        for i in range(per_group):
            xf = UsdGeom.Xform.Define(stage, f"/World/G{g}/P{i}")
            translate = xf.AddTranslateOp()
            if i % 5 == 0:
                for frame in (1.0, 12.0):
                    translate.Set(Gf.Vec3d(i, frame, 0), frame)
            else:
                translate.Set(Gf.Vec3d(i, 0, g))
            xf.AddRotateXYZOp().Set(Gf.Vec3f(10.0 * i, 0, 5.0 * g))
            xf.AddScaleOp().Set(Gf.Vec3f(1, 1, 1))
    stage.GetRootLayer().Save()


def _many_edits(stage: Usd.Stage) -> None:
    """New values, a new sample, a removed op, a new prim: what edits do to a layer."""
    for g in range(0, 6, 2):
        for i in range(0, 20, 3):
            xf = UsdGeom.Xformable(stage.GetPrimAtPath(f"/World/G{g}/P{i}"))
            ops = xf.GetOrderedXformOps()
            ops[0].Set(Gf.Vec3d(-i, g, 7), 12.0 if i % 5 == 0 else Usd.TimeCode.Default())
            ops[1].Set(Gf.Vec3f(1, 2, 3))
    prim = stage.GetPrimAtPath("/World/G1/P4")
    UsdGeom.Xformable(prim).SetXformOpOrder(UsdGeom.Xformable(prim).GetOrderedXformOps()[:2])
    prim.RemoveProperty("xformOp:scale")
    UsdGeom.Xform.Define(stage, "/World/G1/P4/Added").AddTranslateOp().Set(Gf.Vec3d(1, 1, 1))


def _text(path_or_layer) -> str:
    layer = path_or_layer if isinstance(path_or_layer, Sdf.Layer) else Sdf.Layer.OpenAsAnonymous(str(path_or_layer))
    text = layer.ExportToString()
    return text[text.index("\n"):]  # past the header line (the layer's own doc string differs)


@pytest.mark.parametrize("src_name, out_name, magic", [
    ("s.usdc", "o.usdc", b"PXR-USDC"), ("s.usdc", "o.usd", b"PXR-USDC"), ("s.usd", "o.usdc", b"PXR-USDC"),
    ("s.usda", "o.usda", b"#usda"), ("s.usda", "o.usd", b"#usda"),
])
def test_a_work_file_saved_in_place_holds_exactly_the_edited_layer(tmp_path, src_name, out_name, magic):
    """The input copied by file, read once and saved in place (a crate: exported beside
    it) equals the same edits made on an in-memory copy and exported: every spec, value
    and sample."""
    src = tmp_path / src_name
    if src.suffix == ".usd":
        _crate_scene(tmp_path / "s.usdc")
        (tmp_path / "s.usdc").rename(src)
    else:
        _crate_scene(src)
    digest = _digest(src)
    reference = Usd.Stage.Open(Sdf.Layer.OpenAsAnonymous(str(src)))
    _many_edits(reference)
    session = EditSession.open(src, "output", tmp_path / out_name)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] != [], "the work file, beside the output"
    _many_edits(session.stage)
    assert session.save() == tmp_path / out_name
    assert (tmp_path / out_name).read_bytes()[:len(magic)] == magic
    assert _text(tmp_path / out_name) == _text(reference.GetRootLayer())
    assert _digest(src) == digest
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    out = Usd.Stage.Open(str(tmp_path / out_name))
    assert out.GetPrimAtPath("/World/G1/P4/Added") and UsdGeom.GetStageUpAxis(out) == UsdGeom.Tokens.z
    for prim in reference.Traverse():  # usd-core's worlds, at the default time and a sample
        for time in (Usd.TimeCode.Default(), Usd.TimeCode(12.0)):
            want = UsdGeom.XformCache(time).GetLocalToWorldTransform(prim)
            got = UsdGeom.XformCache(time).GetLocalToWorldTransform(out.GetPrimAtPath(prim.GetPath()))
            assert Gf.IsClose(got, want, 1e-12), prim.GetPath()


def test_in_place_with_a_work_file_replaces_a_crate_input(tmp_path):
    src = tmp_path / "s.usdc"
    _crate_scene(src)
    reference = Usd.Stage.Open(Sdf.Layer.OpenAsAnonymous(str(src)))
    _many_edits(reference)
    with EditSession.open(src, "in_place") as session:
        _many_edits(session.stage)
        session.save()
    assert _text(src) == _text(reference.GetRootLayer())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.usdc"]


def _hidden(directory: Path) -> list[str]:
    return [p.name for p in directory.iterdir() if p.name.startswith(".")]


def test_an_unsaved_work_file_is_removed(tmp_path):
    src = _scene(tmp_path / "in")
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    session = EditSession.open(src, "output", out_dir / "shot.usda")
    (work,) = _hidden(out_dir)
    assert work.startswith(".shot.") and work.endswith(".usda")
    session.close()
    assert _hidden(out_dir) == [] and not (out_dir / "shot.usda").exists()
    assert _translate_of(session.stage) == Gf.Vec3d(1, 2, 3), "the stage stays readable"

    with pytest.raises(RuntimeError):
        with EditSession.open(src, "output", out_dir / "shot.usda") as session:
            _edit(session)
            raise RuntimeError("the edit failed")
    assert list(out_dir.iterdir()) == []

    session = EditSession.open(src, "output", out_dir / "shot.usda")
    assert _hidden(out_dir)
    del session
    gc.collect()
    assert list(out_dir.iterdir()) == []


def test_a_change_of_encoding_makes_no_work_file(tmp_path):
    src = _scene(tmp_path)
    session = EditSession.open(src, "output", tmp_path / "out.usdc")
    assert _hidden(tmp_path) == []
    _edit(session)
    session.save()
    assert (tmp_path / "out.usdc").read_bytes()[:8] == b"PXR-USDC" and _translate(tmp_path / "out.usdc") == Gf.Vec3d(7, 8, 9)


def test_a_second_save_writes_the_same_layer_again(tmp_path):
    src = _scene(tmp_path)
    out = tmp_path / "out.usda"
    session = EditSession.open(src, "output", out)
    _edit(session)
    session.save()
    first = out.read_text()
    out.unlink()
    session.save()
    assert out.read_text() == first and _hidden(tmp_path) == []


@pytest.mark.parametrize("mode", ["output", "overlay", "in_place"])
def test_a_mask_composes_only_the_named_prims_and_the_whole_layer_is_written(tmp_path, mode):
    src = tmp_path / "s.usdc"
    _crate_scene(src)
    out = None if mode == "in_place" else tmp_path / "o.usdc"
    session = EditSession.open(src, mode, out, mask=["/World/G2/P3", "/World/G4", "not a path", "/World/G1.attr"])
    composed = {str(p.GetPath()) for p in session.stage.Traverse()}
    assert composed == {"/World", "/World/G2", "/World/G2/P3", "/World/G4"} | {f"/World/G4/P{i}" for i in range(20)}
    ops = UsdGeom.Xformable(session.stage.GetPrimAtPath("/World/G2/P3")).GetOrderedXformOps()
    ops[0].Set(Gf.Vec3d(9, 9, 9))
    written = session.save()
    stage = Usd.Stage.Open(str(written))
    assert len([p for p in stage.Traverse()]) == 1 + 6 * 21
    assert UsdGeom.Xformable(stage.GetPrimAtPath("/World/G2/P3")).GetOrderedXformOps()[0].Get() == Gf.Vec3d(9, 9, 9)
    assert UsdGeom.Xformable(stage.GetPrimAtPath("/World/G5/P3")).GetOrderedXformOps()[0].Get() == Gf.Vec3d(3, 0, 5)


@pytest.mark.parametrize("name, content, match", [
    ("in.usda", None, "no such file"),
    ("in.txt", b"#usda 1.0\n", "not a USD file name"),
    ("in.usdc", b"", "empty file"),
    ("in.usdc", b"PXR-USDC" + bytes(40), r"in\.usdc: "),  # a truncated crate: read from the work file
    ("in.usda", b"#usda 1.0\ndef Xform \"A\" {\n", r"in\.usda: .*line"),  # a usda syntax error, likewise
])
def test_unreadable_inputs_are_named_and_leave_nothing(tmp_path, name, content, match):
    src = tmp_path / "src" / name
    src.parent.mkdir()
    if content is not None:
        src.write_bytes(content)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    with pytest.raises(InputError, match=match) as raised:
        EditSession.open(src, "output", out_dir / f"o{src.suffix if src.suffix != '.txt' else '.usda'}")
    assert str(raised.value).startswith(str(src)) and ".o." not in str(raised.value), "named after the input"
    assert list(out_dir.iterdir()) == []


def test_a_command_failing_after_the_open_leaves_no_work_file(tmp_path):
    """``mirror`` opens its session before it finds nothing to mirror; its worker process
    leaves without finalizers, and the work file beside the output goes all the same."""
    stage = Usd.Stage.CreateNew(str(tmp_path / "a.usda"))
    UsdGeom.Xform.Define(stage, "/A")
    stage.GetRootLayer().Save()
    proc = subprocess.run([sys.executable, "-m", "usd_xform", "mirror", "a.usda", "-o", "out.usda"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "nothing to mirror" in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.usda"]
