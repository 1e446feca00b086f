"""One finding per cause for the layer rules, on generated layered shots: a missing
layer that hundreds of prims reference is one XF019 with ``data.prims``; MaterialX and
Alembic files present on disk, which this usd-core has no plugin for, are one XF024 per
format; a missing ``.mtlx`` and a present ``.foo`` or ``.vdb`` stay XF019.  The counts
are checked against usd-core's composition errors and ``Usd.ClipsAPI``."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from pxr import Sdf, Usd, Vt

from usd_xform.check import CheckOptions, check_file
from usd_xform.check.rules import get_rule
from usd_xform.read import PLUGIN_FORMATS, layer_causes, missing_plugin, open_stage, unresolved_layers
from usd_xform.report import render_text
from usd_xform.report.models import CheckReport

LAYER_RULES = CheckOptions(select=["XF019", "XF024"])
CHARACTERS = 300  # prims referencing the missing animation cycle
PROPS = 40  # prims referencing the MaterialX looks
MTLX = '<?xml version="1.0"?>\n<materialx version="1.38">\n  <nodegraph name="NG"/>\n</materialx>\n'


def _def(layer: Sdf.Layer, path: str) -> Sdf.PrimSpec:
    spec = Sdf.CreatePrimInLayer(layer, path)
    spec.specifier, spec.typeName = Sdf.SpecifierDef, "Xform"
    return spec


def write_shot(folder: Path, fmt: str = "usda") -> Path:
    """A layered shot: a layout sublayer, CHARACTERS prims referencing a missing
    animation cycle (each with a child), PROPS prims with MaterialX looks (two files
    present, one missing), an Alembic cache as a sublayer of the layout and as a
    payload and a value clip, a ``.foo`` and a ``.vdb`` file present and referenced, and
    an asset whose own sublayer is missing, referenced by three prims."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "looks").mkdir(exist_ok=True)
    for name in ("wood.mtlx", "metal.mtlx"):
        (folder / "looks" / name).write_text(MTLX)
    (folder / "cache.abc").write_bytes(b"\x00\x00Ogawa\xff" + bytes(64))  # an Alembic (Ogawa) file's shape
    (folder / "notes.foo").write_text("not a layer\n")
    (folder / "smoke.vdb").write_bytes(b" BDV" + bytes(64))
    (folder / "cache_manifest.usda").write_text('#usda 1.0\n\nover "Sim"\n{\n}\n')

    asset = Sdf.Layer.CreateNew(str(folder / f"crate.{fmt}"))
    asset.subLayerPaths.append("./crate_lookdev.usda")  # missing
    _def(asset, "/Crate")
    asset.defaultPrim = "Crate"
    asset.Save()

    layout = Sdf.Layer.CreateNew(str(folder / f"layout.{fmt}"))
    layout.subLayerPaths.append("./cache.abc")
    _def(layout, "/Shot")
    layout.Save()

    root = Sdf.Layer.CreateNew(str(folder / f"shot.{fmt}"))
    root.subLayerPaths.append(f"./layout.{fmt}")
    with Sdf.ChangeBlock():
        for group in ("/Shot", "/Shot/Crowd", "/Shot/Props", "/Shot/Fx", "/Shot/Set"):
            _def(root, group)
        for i in range(CHARACTERS):
            _def(root, f"/Shot/Crowd/Char{i}").referenceList.Prepend(Sdf.Reference("./anim/walk_cycle.usda"))
            _def(root, f"/Shot/Crowd/Char{i}/Geo")
        for i in range(PROPS):
            look = ("./looks/wood.mtlx", "./looks/metal.mtlx", "./looks/gone.mtlx")[i % 3]
            _def(root, f"/Shot/Props/Prop{i}").referenceList.Prepend(Sdf.Reference(look, "/MaterialX"))
        _def(root, "/Shot/Fx/Sim").payloadList.Prepend(Sdf.Payload("./cache.abc", "/Sim"))
        _def(root, "/Shot/Fx/Notes").referenceList.Prepend(Sdf.Reference("./notes.foo"))
        _def(root, "/Shot/Fx/Smoke").referenceList.Prepend(Sdf.Reference("./smoke.vdb"))
        # authored in Sdf (Usd.ClipsAPI would open the clip), with a manifest as usdstitchclips writes
        # one: without it usd-core opens every clip to make one, and a clip it cannot read fails the stage
        clipped = _def(root, "/Shot/Fx/Clipped")
        clipped.SetInfo("clips", {"default": {"assetPaths": Sdf.AssetPathArray(["./cache.abc"]), "primPath": "/Sim",
                                              "active": Vt.Vec2dArray([(0.0, 0.0)]),
                                              "manifestAssetPath": Sdf.AssetPath("./cache_manifest.usda")}})
        for i in range(3):
            _def(root, f"/Shot/Set/Crate{i}").referenceList.Prepend(Sdf.Reference(f"./crate.{fmt}"))
    root.Save()
    return folder / f"shot.{fmt}"


@pytest.fixture(scope="module", params=["usda", "usdc"])
def shot(request, tmp_path_factory) -> Path:
    return write_shot(tmp_path_factory.mktemp(request.param), request.param)


@pytest.fixture(scope="module")
def report(shot):
    report = check_file(shot, LAYER_RULES)
    assert report.error is None
    return report


def _by_asset(report) -> dict[str, object]:
    return {f.data["asset_path"]: f for f in report.findings if f.code == "XF019"}


def _subtree(stage: Usd.Stage, path: str) -> int:
    return len(list(Usd.PrimRange(stage.GetPrimAtPath(path), Usd.TraverseInstanceProxies()))) - 1


def test_the_missing_cycle_is_one_finding_on_every_prim_that_references_it(shot, report):
    stage = Usd.Stage.Open(str(shot))
    failed = sorted(str(e.rootSite.path) for e in stage.GetCompositionErrors() if "walk_cycle" in str(e))
    assert len(failed) == CHARACTERS  # usd-core: one composition error per prim
    walk = _by_asset(report)["./anim/walk_cycle.usda"]
    assert walk.prim == failed[0] == "/Shot/Crowd/Char0"
    assert walk.data["prims"] == CHARACTERS and walk.data["prim_paths"] == failed[:5]
    assert walk.data["prims_below"] == sum(_subtree(stage, p) for p in failed) == CHARACTERS
    assert walk.data["introduced_by"] == [str(shot)] and walk.layer == str(shot)
    assert (walk.data["arc"], walk.data["arcs"], walk.data["resolved"], walk.data["reason"]) == (
        "reference", ["reference"], False, "no such file")
    assert walk.data["identifier"] == str(shot.parent / "anim" / "walk_cycle.usda")
    assert walk.message == (
        "reference @./anim/walk_cycle.usda@ did not resolve (no such file): /Shot/Crowd/Char0 and 299 more prims "
        "that name it were checked without it, with their subtrees (300 prims composed below them)")


def test_a_missing_sublayer_of_an_asset_is_one_finding_on_the_prims_that_reference_it(shot, report):
    crate = _by_asset(report)["./crate_lookdev.usda"]
    fmt = shot.suffix[1:]
    assert (crate.prim, crate.data["arc"], crate.data["prims"]) == ("/Shot/Set/Crate0", "sublayer", 3)
    assert crate.data["prim_paths"] == [f"/Shot/Set/Crate{i}" for i in range(3)]
    assert crate.data["introduced_by"] == [str(shot.parent / f"crate.{fmt}")]
    assert crate.message.startswith(f"sublayer @./crate_lookdev.usda@ of {shot.parent / f'crate.{fmt}'} did not resolve")


def test_formats_no_usd_build_reads_and_missing_plugin_files_stay_unresolved(shot, report):
    by_asset = _by_asset(report)
    gone = by_asset["./looks/gone.mtlx"]  # missing: XF019 with its reason, whatever the format
    named = [f"/Shot/Props/Prop{i}" for i in range(2, PROPS, 3)]
    assert (gone.data["resolved"], gone.data["reason"], gone.data["prims"]) == (False, "no such file", len(named))
    assert gone.data["prim_paths"] == sorted(named)[:5]
    for asset in ("./notes.foo", "./smoke.vdb"):  # present, but no USD build composes them as layers
        f = by_asset[asset]
        assert f.data["resolved"] is True and "Cannot determine file format" in f.data["reason"], f.data
        assert f.severity == "error" and f.data["prims"] == 1
    assert set(by_asset) == {"./anim/walk_cycle.usda", "./crate_lookdev.usda", "./looks/gone.mtlx", "./notes.foo",
                             "./smoke.vdb"}


def test_mtlx_and_abc_files_present_are_one_warning_per_format(shot, report):
    formats = {f.data["format"]: f for f in report.findings if f.code == "XF024"}
    assert sorted(formats) == ["abc", "mtlx"] and len(formats) == sum(f.code == "XF024" for f in report.findings)
    mtlx = formats["mtlx"]
    named = sorted(f"/Shot/Props/Prop{i}" for i in range(PROPS) if i % 3 != 2)
    assert mtlx.severity == "warning" and mtlx.prim == named[0]
    assert mtlx.data["prims"] == len(named) and mtlx.data["prim_paths"] == named[:5]
    assert mtlx.data["assets"] == [str(shot.parent / "looks" / n) for n in ("wood.mtlx", "metal.mtlx")]
    assert (mtlx.data["format_name"], mtlx.data["plugin"]) == ("MaterialX", "OpenUSD's usdMtlx plugin")
    assert "no file-format plugin for .mtlx" in mtlx.message and "1 more .mtlx asset" in mtlx.message
    assert "materials and shading networks (looks)" in mtlx.message
    abc = formats["abc"]  # a sublayer of the layout (so every prim lacks it), a payload, a value clip
    stage = Usd.Stage.Open(str(shot))
    assert abc.prim == "/" and abc.data["prims_below"] == len(list(stage.Traverse()))
    assert abc.data["prim_paths"] == ["/", "/Shot/Fx/Clipped", "/Shot/Fx/Sim"] and abc.data["prims"] == 3
    assert set(abc.data["arcs"]) == {"sublayer", "payload", "clip"} and abc.data["assets"] == [str(shot.parent / "cache.abc")]
    assert abc.data["introduced_by"] == [str(shot.parent / f"layout{shot.suffix}"), str(shot)]
    assert abc.message.startswith(f"sublayer @./cache.abc@ of {shot.parent / f'layout{shot.suffix}'} and 1 more layer "
                                  "was not composed: this usd-core has no file-format plugin for .abc (Alembic")
    clip = Usd.ClipsAPI(stage.GetPrimAtPath("/Shot/Fx/Clipped")).ComputeClipAssetPaths()
    assert [a.resolvedPath for a in clip] == [str(shot.parent / "cache.abc")]  # resolved: it exists


def test_every_failed_arc_is_in_exactly_one_finding(shot, report):
    """The arcs usd-core could not compose (its composition errors, less the arcs below
    a failed one, plus the clip) are the findings' prims, each under one cause."""
    stage = open_stage(shot)
    arcs = unresolved_layers(stage)
    errors = [e for e in stage.GetCompositionErrors()
              if type(e).__name__ in ("ErrorInvalidAssetPath", "ErrorInvalidSublayerPath")]
    assert len([u for u in arcs if u.kind != "clip" and u.kind != "sublayer"]) == sum(
        type(e).__name__ == "ErrorInvalidAssetPath" for e in errors)
    assert sum(f.data["prims"] for f in report.findings) == len({(u.prim, u.identifier) for u in arcs})
    causes = layer_causes(arcs)
    assert len(causes) == len(report.findings) == 7
    assert sorted((c.first.prim, c.plugin.extension if c.plugin else c.first.asset_path) for c in causes) == sorted(
        (f.prim, f.data.get("format", f.data["asset_path"])) for f in report.findings)


def test_the_text_report_says_on_how_many_prims(shot, report):
    lines = render_text(CheckReport.of([report])).splitlines()
    walk = next(line for line in lines if "walk_cycle" in line)
    assert walk.endswith(f"(300 prims composed below them) (on {CHARACTERS} prims)")
    notes = next(line for line in lines if "notes.foo" in line)
    assert notes.endswith("(0 prims composed below it) (on 1 prim)")


def test_the_cli_agrees_with_one_job_and_several(shot):
    """--jobs 1 and --jobs 2 (the clip probe split over processes), JSON and exit code."""
    outs = []
    for jobs in ("1", "2"):
        proc = subprocess.run([sys.executable, "-m", "usd_xform", "check", str(shot), "--format", "json", "--jobs", jobs,
                               "--select", "XF019,XF024"], capture_output=True, text=True, timeout=300)
        assert proc.returncode == 1 and proc.stderr == "", proc.stderr
        outs.append(json.loads(proc.stdout))
    assert outs[0]["findings"] == outs[1]["findings"]
    assert outs[0]["summary"]["by_rule"] == {"unavailable-file-format": 2, "unresolved-layer": 5}
    proc = subprocess.run([sys.executable, "-m", "usd_xform", "check", str(shot), "--select", "XF024"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and proc.stdout.count("XF024 unavailable-file-format") == 2  # warnings: not failed
    assert "XF019" not in proc.stdout and "2 warning(s)" in proc.stdout
    strict = subprocess.run([sys.executable, "-m", "usd_xform", "check", str(shot), "--select", "XF024",
                             "--fail-on", "warning"], capture_output=True, text=True, timeout=300)
    assert strict.returncode == 1


def test_only_a_format_this_build_lacks_is_reported_missing():
    """``missing_plugin`` follows usd-core: a listed format is missing exactly when
    ``Sdf.FileFormat.FindByExtension`` finds no plugin; usd layers and unlisted formats
    never are."""
    for extension, plugin in PLUGIN_FORMATS.items():
        expected = plugin if Sdf.FileFormat.FindByExtension(extension) is None else None
        assert missing_plugin(f"/a/b/look.{extension}") == expected
        assert missing_plugin(f"/a/b/LOOK.{extension.upper()}") == expected
    assert PLUGIN_FORMATS["mtlx"].name == "MaterialX" and PLUGIN_FORMATS["abc"].name == "Alembic"
    for asset in ("x.usda", "x.usdc", "x.usd", "x.usdz", "x.vdb", "x.foo", "x.exr", "noextension"):
        assert missing_plugin(asset) is None
    assert "vdb" not in PLUGIN_FORMATS
    doc = get_rule("XF024").doc  # the formats the rule's doc lists (docs/rules.md) are the ones it reports
    listed = set(re.findall(r"`\.(\w+)`", doc.split("The usd-core wheel")[0]))
    assert listed == set(PLUGIN_FORMATS)


def test_an_instanced_asset_with_an_mtlx_look_is_one_warning_counting_every_instance(tmp_path):
    (tmp_path / "look.mtlx").write_text(MTLX)
    (tmp_path / "chair.usda").write_text('#usda 1.0\n(\n    defaultPrim = "Chair"\n)\n\ndef Xform "Chair"\n{\n'
                                         '    def Xform "Look" (\n        references = @./look.mtlx@\n    )\n    {\n    }\n}\n')
    body = "".join(f'    def Xform "Chair{i}" (\n        instanceable = true\n        references = @./chair.usda@\n'
                   "    )\n    {\n    }\n" for i in range(12))
    (tmp_path / "room.usda").write_text(f'#usda 1.0\n\ndef Xform "Room"\n{{\n{body}}}\n')
    report = check_file(tmp_path / "room.usda", LAYER_RULES)
    (finding,) = report.findings
    stage = Usd.Stage.Open(str(tmp_path / "room.usda"))
    assert sum("look.mtlx" in str(e) for e in stage.GetCompositionErrors()) == 1  # usd-core: once, for the prototype
    named = sorted(f"/Room/Chair{i}/Look" for i in range(12))
    assert (finding.code, finding.prim, finding.data["prims"], finding.data["prim_paths"]) == (
        "XF024", named[0], 12, named[:5])
    assert "instances" not in finding.data


def test_nested_instances_count_every_copy_of_the_arc(tmp_path):
    """A bolt asset (its reference missing) instanced twice in a wheel, the wheel
    instanced three times: six prims name the missing file, as usd-core's traversal of
    the instance proxies finds them."""
    (tmp_path / "bolt.usda").write_text('#usda 1.0\n(\n    defaultPrim = "Bolt"\n)\n\ndef Xform "Bolt"\n{\n'
                                        '    def Xform "Thread" (\n        references = @./thread_missing.usda@\n'
                                        '    )\n    {\n    }\n}\n')
    bolts = "".join(f'    def Xform "Bolt{i}" (\n        instanceable = true\n        references = @./bolt.usda@\n'
                    "    )\n    {\n    }\n" for i in range(2))
    (tmp_path / "wheel.usda").write_text(f'#usda 1.0\n(\n    defaultPrim = "Wheel"\n)\n\ndef Xform "Wheel"\n{{\n{bolts}}}\n')
    wheels = "".join(f'    def Xform "Wheel{i}" (\n        instanceable = true\n        references = @./wheel.usda@\n'
                     "    )\n    {\n    }\n" for i in range(3))
    (tmp_path / "car.usda").write_text(f'#usda 1.0\n\ndef Xform "Car"\n{{\n{wheels}}}\n')
    stage = Usd.Stage.Open(str(tmp_path / "car.usda"))
    named = sorted(str(p.GetPath()) for p in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies())
                   if p.GetName() == "Thread" and any(
                       "thread_missing" in str(r.assetPath) for spec in p.GetPrimStack()
                       for r in spec.referenceList.GetAddedOrExplicitItems()))
    assert len(named) == 6
    (finding,) = check_file(tmp_path / "car.usda", LAYER_RULES).findings
    assert (finding.prim, finding.data["prims"], finding.data["prim_paths"]) == (named[0], 6, named[:5])
