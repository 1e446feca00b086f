"""XF019 unresolved-layer: sublayers, references, payloads and value clips that did not
resolve or did not open, on generated usda and usdc stages, checked against usd-core."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from pxr import Sdf, Usd

from usd_xform.check import CheckOptions, check_file
from usd_xform.read import open_stage, unresolved_layers

RULE = CheckOptions(select=["unresolved-layer"])


def _layer(path: Path) -> Sdf.Layer:
    layer = Sdf.Layer.CreateNew(str(path))
    assert layer is not None
    return layer


def _xform(layer: Sdf.Layer, path: str) -> Sdf.PrimSpec:
    spec = Sdf.CreatePrimInLayer(layer, path)
    spec.specifier = Sdf.SpecifierDef
    spec.typeName = "Xform"
    return spec


def _translate(layer: Sdf.Layer, path: str, value=(1.0, 2.0, 3.0)) -> None:
    attr = Sdf.AttributeSpec(layer.GetPrimAtPath(path), "xformOp:translate", Sdf.ValueTypeNames.Double3)
    attr.default = value
    order = Sdf.AttributeSpec(layer.GetPrimAtPath(path), "xformOpOrder", Sdf.ValueTypeNames.TokenArray,
                              variability=Sdf.VariabilityUniform)
    order.default = ["xformOp:translate"]


def write_scene(folder: Path, fmt: str) -> Path:
    """A root layer whose arcs point at files that are missing or not USD, beside
    arcs that work (an asset, a clip), in ``fmt`` (usda or usdc)."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "broken_sub.usda").write_text('#usda 1.0\ndef Xform "A" {\n')  # truncated: does not parse
    (folder / "not_usd.usda").write_text("this is a text file, not a layer\n")

    ok_sub = _layer(folder / f"ok_sub.{fmt}")
    _xform(ok_sub, "/World/FromSublayer")
    ok_sub.Save()

    asset = _layer(folder / f"asset.{fmt}")
    asset.subLayerPaths.append("./asset_missing_sub.usda")
    _xform(asset, "/Model")
    asset.defaultPrim = "Model"
    _xform(asset, "/Model/Part").referenceList.Prepend(Sdf.Reference("./deep_missing.usda"))
    _xform(asset, "/Model/Geo")
    _translate(asset, "/Model/Geo")
    asset.Save()

    fine = _layer(folder / f"fine.{fmt}")
    _xform(fine, "/Fine")
    fine.defaultPrim = "Fine"
    fine.Save()

    clip = _layer(folder / f"clip_ok.{fmt}")
    _xform(clip, "/Clip")
    clip.Save()

    root = _layer(folder / f"root.{fmt}")
    root.subLayerPaths.append("./missing_sub.usda")
    root.subLayerPaths.append("./broken_sub.usda")
    root.subLayerPaths.append(f"./ok_sub.{fmt}")
    _xform(root, "/World")
    _xform(root, "/World/Set").referenceList.Prepend(Sdf.Reference("./missing_ref.usda"))
    _xform(root, "/World/Set/Child")
    _xform(root, "/World/Set/Child/Leaf")
    _xform(root, "/World/NotUsd").referenceList.Prepend(Sdf.Reference("./not_usd.usda"))
    _xform(root, "/World/Pay").payloadList.Prepend(Sdf.Payload(f"./missing_payload.{fmt}", "/Root"))
    _xform(root, "/World/Asset").referenceList.Prepend(Sdf.Reference(f"./asset.{fmt}"))
    _xform(root, "/World/Fine").referenceList.Prepend(Sdf.Reference(f"./fine.{fmt}"))
    _xform(root, "/World/Clipped")
    _translate(root, "/World/Clipped")
    _xform(root, "/World/Template")
    root.Save()

    stage = Usd.Stage.Open(root)
    clips = Usd.ClipsAPI(stage.GetPrimAtPath("/World/Clipped"))
    clips.SetClipAssetPaths(Sdf.AssetPathArray(["./missing_clip.usda", f"./clip_ok.{fmt}"]))
    clips.SetClipPrimPath("/Clip")
    clips.SetClipActive([(0.0, 0.0), (10.0, 1.0)])
    clips.SetClipManifestAssetPath(Sdf.AssetPath("./missing_manifest.usda"))
    template = Usd.ClipsAPI(stage.GetPrimAtPath("/World/Template"))
    template.SetClipTemplateAssetPath("./frames/shot.#.usda")
    template.SetClipTemplateStartTime(1)
    template.SetClipTemplateEndTime(3)
    template.SetClipTemplateStride(1)
    template.SetClipPrimPath("/Clip")
    root.Save()
    return folder / f"root.{fmt}"


def _subtree(stage: Usd.Stage, path: str) -> int:
    top = stage.GetPseudoRoot() if path == "/" else stage.GetPrimAtPath(path)
    return len(list(Usd.PrimRange(top, Usd.TraverseInstanceProxies()))) - 1


@pytest.fixture(params=["usda", "usdc"])
def scene(request, tmp_path):
    return write_scene(tmp_path / request.param, request.param)


def test_every_failed_arc_is_a_finding(scene):
    fmt = scene.suffix[1:]
    report = check_file(scene, RULE)
    assert report.error is None
    got = {(f.prim, f.data["arc"], f.data["asset_path"], f.data["resolved"], f.layer) for f in report.findings}
    root, asset = str(scene), str(scene.parent / f"asset.{fmt}")
    assert got == {
        ("/", "sublayer", "./missing_sub.usda", False, root),
        ("/", "sublayer", "./broken_sub.usda", True, root),
        ("/World/Set", "reference", "./missing_ref.usda", False, root),
        ("/World/NotUsd", "reference", "./not_usd.usda", True, root),
        ("/World/Pay", "payload", f"./missing_payload.{fmt}", False, root),
        ("/World/Clipped", "clip", "./missing_clip.usda", False, root),
        ("/World/Clipped", "clip manifest", "./missing_manifest.usda", False, root),
        ("/World/Template", "clip template", "./frames/shot.#.usda", False, root),
        ("/World/Asset/Part", "reference", "./deep_missing.usda", False, asset),
        ("/World/Asset", "sublayer", "./asset_missing_sub.usda", False, asset),
    }
    assert all(f.severity == "error" and f.code == "XF019" and f.attr is None for f in report.findings)
    by_asset = {f.data["asset_path"]: f for f in report.findings}
    assert by_asset["./missing_ref.usda"].data["identifier"] == str(scene.parent / "missing_ref.usda")
    assert by_asset["./deep_missing.usda"].data["identifier"] == str(scene.parent / "deep_missing.usda")
    assert "not a valid usda layer" in by_asset["./not_usd.usda"].data["reason"]
    assert "Expected }" in by_asset["./broken_sub.usda"].data["reason"]
    assert by_asset["./missing_ref.usda"].message == (
        "reference @./missing_ref.usda@ did not resolve (no such file): "
        "/World/Set and its whole subtree were checked without it (2 prims composed below it)")
    assert by_asset["./deep_missing.usda"].message.startswith(f"reference @./deep_missing.usda@ (authored in {asset}) did not resolve")
    assert by_asset["./asset_missing_sub.usda"].message.startswith(f"sublayer @./asset_missing_sub.usda@ of {asset} did not resolve")


def test_findings_agree_with_usd_core(scene):
    """The reference, payload and sublayer failures are usd-core's composition errors;
    the clip failures are the assets ``Usd.ClipsAPI`` did not resolve or Sdf cannot open;
    ``prims_below`` is what usd-core composed below the prim."""
    stage = Usd.Stage.Open(str(scene), Usd.Stage.LoadAll)
    errors = stage.GetCompositionErrors()
    failed = [u for u in unresolved_layers(open_stage(scene))]
    arcs = sorted(str(e.rootSite.path) for e in errors if type(e).__name__ == "ErrorInvalidAssetPath")
    assert sorted(u.prim for u in failed if u.kind in ("reference", "payload")) == arcs
    sublayers = {str(e).split("@")[1] for e in errors if type(e).__name__ == "ErrorInvalidSublayerPath"}
    assert {u.identifier for u in failed if u.kind == "sublayer"} == sublayers
    for u in failed:
        assert u.prims_below == _subtree(stage, u.prim), u
    assert {u.prim: u.prims_below for u in failed}["/World/Set"] == 2
    clips = Usd.ClipsAPI(stage.GetPrimAtPath("/World/Clipped"))
    unresolved = {a.authoredPath for a in clips.ComputeClipAssetPaths() if not a.resolvedPath}
    assert unresolved == {u.asset_path for u in failed if u.kind == "clip"} == {"./missing_clip.usda"}
    assert not Usd.ClipsAPI(stage.GetPrimAtPath("/World/Template")).ComputeClipAssetPaths()


def test_a_scene_whose_dependencies_all_exist_has_no_finding(scene):
    folder = scene.parent
    fmt = scene.suffix[1:]
    for name in ("missing_sub.usda", "broken_sub.usda", "missing_ref.usda", "not_usd.usda", f"missing_payload.{fmt}",
                 "missing_clip.usda", "missing_manifest.usda", "asset_missing_sub.usda", "deep_missing.usda",
                 "frames/shot.1.usda"):
        (folder / name).parent.mkdir(exist_ok=True)
        layer = Sdf.Layer.CreateAnonymous(".usda")
        _xform(layer, "/Root" if "payload" in name else "/Clip" if "clip" in name or "shot" in name else "/X")
        layer.defaultPrim = layer.rootPrims[0].name
        (folder / name).unlink(missing_ok=True)
        assert layer.Export(str(folder / name))
    assert check_file(scene, RULE).findings == []


def test_cli_exits_1_and_names_each_arc(scene, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "usd_xform", "check", str(scene)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 1, proc.stderr
    assert (f"{scene}: /World/Pay: XF019 unresolved-layer: payload @./missing_payload{scene.suffix}@ did not resolve "
            "(no such file): /World/Pay and its whole subtree were checked without it (0 prims composed below it)") in proc.stdout
    total = _subtree(Usd.Stage.Open(str(scene)), "/")
    assert (f"{scene}: /: XF019 unresolved-layer: sublayer @./missing_sub.usda@ did not resolve (no such file): "
            f"every prim was checked without it ({total} prims)") in proc.stdout
    data = json.loads(subprocess.run([sys.executable, "-m", "usd_xform", "check", str(scene), "--format", "json",
                                      "--select", "XF019"], capture_output=True, text=True, timeout=120).stdout)
    assert data["summary"]["by_rule"] == {"unresolved-layer": 10}
    assert proc.stderr == ""


def test_a_missing_reference_empties_the_stage_but_not_the_report(tmp_path):
    """The scene that motivated the rule: a shot whose only content comes from a
    reference that is absent checks as an empty stage; it now fails."""
    shot = tmp_path / "shot.usda"
    shot.write_text('#usda 1.0\n(\n    defaultPrim = "Shot"\n)\n\ndef Xform "Shot" (\n'
                    '    references = @./assets/set.usda@\n)\n{\n}\n')
    report = check_file(shot)
    (finding,) = report.findings
    assert (finding.code, finding.prim, finding.data["prims_below"]) == ("XF019", "/Shot", 0)
    proc = subprocess.run([sys.executable, "-m", "usd_xform", "check", str(shot)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1 and "XF019 unresolved-layer" in proc.stdout
    assert subprocess.run([sys.executable, "-m", "usd_xform", "check", str(shot), "--ignore", "XF019"],
                          capture_output=True, text=True, timeout=120).returncode == 0


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads are forked on Linux only")
@pytest.mark.parametrize("jobs", [1, 3])
def test_clip_prims_found_with_the_locals_are_those_of_the_separate_probe(monkeypatch, jobs):
    """read_stage(clips=True) asks every prim (Xformable or not) in its pass over the
    Xformables, split over processes: the prims, in stage order, of the separate probe."""
    from usd_xform.read import forked, read_stage
    from usd_xform.read.composition import _clip_prims

    stage = Usd.Stage.CreateInMemory()
    for k in range(120):
        kind = ("Xform", "Scope", "")[k % 3]
        path = f"/World/G{k // 10}/P{k}" if kind else f"/Loose{k}"
        prim = stage.DefinePrim(path, kind)
        if k % 7 in (0, 4):  # clips on every kind of prim, here and there
            Usd.ClipsAPI(prim).SetClipAssetPaths(Sdf.AssetPathArray([f"./clip{k}.usda"]))
    monkeypatch.setattr(forked, "MIN_ROWS_PER_JOB", 10)  # so that the 40-odd Xformables are split
    found = read_stage(stage, jobs=jobs, clips=True).clip_prims
    expected = _clip_prims(stage, 1)
    assert len(expected) == 35 and [p.GetPath() for p in found] == [p.GetPath() for p in expected]
    assert read_stage(stage).clip_prims is None
