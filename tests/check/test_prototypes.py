"""Native instances: a prototype's problem is one finding on its first instance, not one
per instance; world shear from an instance's own ancestors stays per instance.  Checked
against usd-core on a generated scene of 10,000 instances."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom

from usd_xform.check import CheckOptions, FixOptions, check_file
from usd_xform.check.prototypes import SHOWN_INSTANCES
from usd_xform.report import render_text
from usd_xform.report.models import CheckReport
from usd_xform.xmath import matrix_metrics

GROUPS, PER_GROUP = 100, 100  # 10,000 instances
SCALED = "G0"  # this group's own Xform is non-uniformly scaled: world shear outside the prototype

ASSET = """#usda 1.0
(
    defaultPrim = "Model"
)

def Xform "Model"
{
    def Xform "Sheared"
    {
        matrix4d xformOp:transform = ((1, 0.5, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))
        uniform token[] xformOpOrder = ["xformOp:transform"]
    }
    def Xform "Flip"
    {
        float3 xformOp:scale = (-1, 1, 1)
        uniform token[] xformOpOrder = ["xformOp:scale"]
    }
    def Xform "Spin"
    {
        quatf xformOp:orient = (2, 0, 0, 0)
        uniform token[] xformOpOrder = ["xformOp:orient"]
    }
    def Xform "Dangling"
    {
        double3 xformOp:translate = (1, 0, 0)
        uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateZ", "xformOp:scale"]
    }
    def Xform "Stretch"
    {
        float3 xformOp:scale = (1, 3, 1)
        uniform token[] xformOpOrder = ["xformOp:scale"]
        def Xform "Rot"
        {
            float xformOp:rotateZ = 45
            uniform token[] xformOpOrder = ["xformOp:rotateZ"]
        }
    }
    def Xform "Turn"
    {
        float xformOp:rotateZ = 30
        uniform token[] xformOpOrder = ["xformOp:rotateZ"]
    }
    def Xform "Part" (
        references = @./missing_part.usda@
    )
    {
    }
}
"""

#: (prototype-relative prim, code) of every problem of the prototype folded per prototype
#: (the missing reference of /Part is one XF019 over every prim that names it).
PROTOTYPE_PROBLEMS = {("/Sheared", "XF001"), ("/Flip", "XF003"), ("/Spin", "XF006"), ("/Dangling", "XF008"),
                      ("/Stretch/Rot", "XF002")}


def write_scene(folder: Path, fmt: str = "usdc", groups: int = GROUPS) -> Path:
    """``groups`` x :data:`PER_GROUP` instances of :data:`ASSET` (and one plain reference)."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "asset.usda").write_text(ASSET)
    layer = Sdf.Layer.CreateNew(str(folder / f"scene.{fmt}"))
    with Sdf.ChangeBlock():
        world = Sdf.CreatePrimInLayer(layer, "/World")
        world.specifier, world.typeName = Sdf.SpecifierDef, "Xform"
        for g in range(groups):
            group = Sdf.CreatePrimInLayer(layer, f"/World/G{g}")
            group.specifier, group.typeName = Sdf.SpecifierDef, "Xform"
            if group.name == SCALED:
                scale = Sdf.AttributeSpec(group, "xformOp:scale", Sdf.ValueTypeNames.Float3)
                scale.default = Gf.Vec3f(1, 2, 1)
                order = Sdf.AttributeSpec(group, "xformOpOrder", Sdf.ValueTypeNames.TokenArray, Sdf.VariabilityUniform)
                order.default = ["xformOp:scale"]
            for i in range(PER_GROUP):
                inst = Sdf.CreatePrimInLayer(layer, f"/World/G{g}/I{i}")
                inst.specifier, inst.typeName, inst.instanceable = Sdf.SpecifierDef, "Xform", True
                inst.referenceList.Prepend(Sdf.Reference("./asset.usda"))
        plain = Sdf.CreatePrimInLayer(layer, "/World/Plain")  # the same asset, not instanced
        plain.specifier, plain.typeName = Sdf.SpecifierDef, "Xform"
        plain.referenceList.Prepend(Sdf.Reference("./asset.usda"))
    layer.Save()
    return folder / f"scene.{fmt}"


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    return write_scene(tmp_path_factory.mktemp("instances"))


@pytest.fixture(scope="module")
def report(scene):
    report = check_file(scene, CheckOptions())
    assert report.error is None
    return report


def _first_instance() -> str:
    return sorted(f"/World/G{g}/I{i}" for g in range(GROUPS) for i in range(PER_GROUP))[0]


def test_one_finding_per_prototype_problem(scene, report):
    stage = Usd.Stage.Open(str(scene))
    (prototype,) = stage.GetPrototypes()
    instances = sorted(str(p.GetPath()) for p in prototype.GetInstances())
    assert len(instances) == GROUPS * PER_GROUP
    first = instances[0]
    assert first == _first_instance()
    grouped = [f for f in report.findings if "instances" in f.data]
    assert {(f.prim[len(first):], f.code) for f in grouped} == PROTOTYPE_PROBLEMS
    assert sorted(f.data["token"] for f in grouped if f.code == "XF008") == ["xformOp:rotateZ", "xformOp:scale"]
    for f in grouped:
        assert f.prim.startswith(first + "/")
        assert f.data["instances"] == len(instances)
        assert f.data["instance_paths"] == [p + f.prim[len(first):] for p in instances[:SHOWN_INSTANCES]]
    # the non-instanced reference keeps its own findings, and nothing else is repeated
    plain = {(f.prim.removeprefix("/World/Plain"), f.code) for f in report.findings if f.prim.startswith("/World/Plain/")}
    assert plain == PROTOTYPE_PROBLEMS
    per_instance = [f for f in report.findings if "instances" not in f.data and not f.prim.startswith("/World/Plain")
                    and f.code != "XF019"]
    assert {(f.prim.rsplit("/", 1)[1], f.code) for f in per_instance} == {("Turn", "XF002")}


def test_a_missing_layer_inside_the_prototype_is_one_finding_on_every_prim_that_names_it(scene, report):
    """usd-core reports the prototype's failed arc once; the finding counts it on every
    instance and on the plain reference, and is not folded again per prototype."""
    stage = Usd.Stage.Open(str(scene))
    errors = [e for e in stage.GetCompositionErrors() if "missing_part" in str(e)]
    assert len(errors) == 2  # one for the prototype, one for /World/Plain
    (finding,) = [f for f in report.findings if f.code == "XF019"]
    (prototype,) = stage.GetPrototypes()
    named = sorted([str(p.GetPath()) + "/Part" for p in prototype.GetInstances()] + ["/World/Plain/Part"])
    assert finding.prim == named[0] == _first_instance() + "/Part"
    assert finding.data["prims"] == len(named) == GROUPS * PER_GROUP + 1
    assert finding.data["prim_paths"] == named[:5]
    assert "instances" not in finding.data and finding.data["asset_path"] == "./missing_part.usda"
    assert finding.data["introduced_by"] == [str(scene.parent / "asset.usda")] and finding.layer == str(scene.parent / "asset.usda")
    line = next(l for l in render_text(CheckReport.of([report])).splitlines() if "XF019" in l)
    assert line.endswith(f"with their subtrees (0 prims composed below them) (on {len(named):,} prims)")


def test_grouped_values_agree_with_usd_core(scene, report):
    stage = Usd.Stage.Open(str(scene))
    by_code = {f.code: f for f in report.findings if "instances" in f.data}
    sheared = by_code["XF001"]
    local = np.array(UsdGeom.Xformable(stage.GetPrimAtPath(sheared.prim)).GetLocalTransformation(), dtype=np.float64)
    assert sheared.data["shear_angle"] == pytest.approx(float(matrix_metrics(local).shear_angle), abs=1e-9)
    rot = by_code["XF002"]
    world = np.array(UsdGeom.XformCache().GetLocalToWorldTransform(stage.GetPrimAtPath(rot.prim)), dtype=np.float64)
    assert rot.data["shear_angle"] == pytest.approx(float(matrix_metrics(world).shear_angle), abs=1e-9)
    assert rot.data["ancestor"] == rot.prim.rsplit("/", 1)[0]  # Stretch, inside the prototype
    assert stage.GetPrimAtPath(rot.prim).IsInstanceProxy()


def test_world_shear_from_the_instances_own_ancestors_stays_per_instance(scene, report):
    stage = Usd.Stage.Open(str(scene))
    cache = UsdGeom.XformCache()
    turn = sorted((f for f in report.findings if f.prim.endswith("/Turn") and f.code == "XF002"), key=lambda f: f.prim)
    assert [f.prim for f in turn] == sorted(f"/World/{SCALED}/I{i}/Turn" for i in range(PER_GROUP))
    for f in turn:
        assert f.data["ancestor"] == f"/World/{SCALED}" and "instances" not in f.data
        world = np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath(f.prim)), dtype=np.float64)
        assert f.data["shear_angle"] == pytest.approx(float(matrix_metrics(world).shear_angle), abs=1e-9)
    # elsewhere Turn's world is a plain rotation: usd-core agrees there is nothing to report
    other = np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath("/World/G1/I0/Turn")), dtype=np.float64)
    assert float(matrix_metrics(other).shear_angle) < 1e-6


def test_text_report_says_in_how_many_instances(scene, report):
    text = render_text(CheckReport.of([report]))
    line = next(l for l in text.splitlines() if "XF001" in l)
    assert line == (f"{scene}: {_first_instance()}/Sheared: XF001 sheared-local: local matrix (xformOp:transform) is "
                    f"sheared: basis rows 26.57 deg from orthogonal (in {GROUPS * PER_GROUP} instances)")


def test_fixes_leave_the_prototype_findings_and_fix_the_plain_reference(scene, tmp_path):
    """A prototype's opinions live in the referenced asset: fixes edit only the checked
    layer, and an instance proxy cannot be edited, so the grouped findings stay
    (their ``layer`` names the asset to fix); the non-instanced copy is fixed."""
    before = (scene.parent / "asset.usda").read_bytes()
    out = tmp_path / "fixed.usdc"
    fixed = check_file(scene, CheckOptions(), FixOptions(mode="output", output=str(out)))
    assert {(f.prim, f.code) for f in fixed.fixed} == {("/World/Plain/Spin", "XF006"), ("/World/Plain/Dangling", "XF008")}
    remaining = {(f.code, f.data.get("instances")) for f in fixed.findings if "instances" in f.data}
    assert remaining == {(code, GROUPS * PER_GROUP) for _, code in PROTOTYPE_PROBLEMS}
    spin = next(f for f in fixed.findings if f.code == "XF006")
    assert spin.layer == str(scene.parent / "asset.usda")
    assert (scene.parent / "asset.usda").read_bytes() == before
    again = check_file(out, CheckOptions(select=["XF006"]))
    assert [(f.prim, f.data["instances"]) for f in again.findings] == [(spin.prim, GROUPS * PER_GROUP)]


def test_cli_json_counts_one_finding_per_problem(scene):
    proc = subprocess.run([sys.executable, "-m", "usd_xform", "check", str(scene), "--format", "json", "--select", "XF001"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1, proc.stderr
    data = json.loads(proc.stdout)
    assert data["summary"]["by_rule"] == {"sheared-local": 2}  # the instances' one, the plain reference's
