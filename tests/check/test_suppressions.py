"""Suppressions in the asset (``usdXform:ignore``): inheritance (prim and below, joints,
instancer instances, through a reference, native instances), the summary counts,
``--show-suppressed``, ``unused-suppression`` and its fix, and the UsdValidation and
NVIDIA hosts (the service: tests/service/api/routes/test_check_suppressions_api.py)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdValidation, Vt

from usd_xform import usdvalidation
from usd_xform.check import CheckOptions, check_file, check_paths
from usd_xform.check.suppressions import KEY, Suppressions
from usd_xform.report import render_json, render_text

from .cases import SKELETON, instancer

SARIF_SCHEMA = Path(__file__).resolve().parents[3] / "shared" / "schemas" / "sarif-schema-2.1.0.json"


def _ignore(prim: Usd.Prim, *names: str) -> None:
    prim.SetCustomDataByKey(KEY, Vt.StringArray(list(names)))


def _mirrored(stage: Usd.Stage, path: str, scale=(-1, 1, 1)) -> Usd.Prim:
    xform = UsdGeom.Xform.Define(stage, path)
    xform.AddScaleOp().Set(Gf.Vec3f(*scale))
    return xform.GetPrim()


def _sites(findings) -> list[tuple[str, str]]:
    return [(f.prim, f.code) for f in findings]


def _cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "usd_xform", "check", "--jobs", "1", *map(str, args)],
                          capture_output=True, text=True, timeout=300, cwd=cwd)


@pytest.fixture
def props(tmp_path: Path) -> Path:
    """/World/Prop (entry XF003 by slug) mirrored with a mirrored child and a sheared
    child; /World/PropB (a name Prop is a prefix of) and /World/Other mirrored, no entry."""
    path = tmp_path / "props.usda"
    stage = Usd.Stage.CreateNew(str(path))
    prop = _mirrored(stage, "/World/Prop")
    _ignore(prop, "negative-determinant")
    _mirrored(stage, "/World/Prop/Part")
    sheared = UsdGeom.Xform.Define(stage, "/World/Prop/Sheared")
    sheared.AddTransformOp().Set(Gf.Matrix4d(1, 0, 0, 0, 0.5, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1))
    _mirrored(stage, "/World/PropB")
    _mirrored(stage, "/World/Other")
    stage.Save()
    return path


def test_an_entry_suppresses_its_rule_on_the_prim_and_below(props):
    report = check_file(props)
    assert _sites(report.findings) == [("/World/Other", "XF003"), ("/World/Prop/Sheared", "XF001"),
                                       ("/World/PropB", "XF003")]
    assert _sites(report.suppressed) == [("/World/Prop", "XF003"), ("/World/Prop/Part", "XF003")]
    assert {(f.data["suppressed_by"], f.data["suppression"]) for f in report.suppressed} == {
        ("/World/Prop", "negative-determinant")}
    assert report.suppressed[0].layer == str(props)  # sorted and given layers as the others


def test_the_nearest_entry_naming_the_rule_is_credited(tmp_path):
    path = tmp_path / "nested.usda"
    stage = Usd.Stage.CreateNew(str(path))
    _ignore(stage.DefinePrim("/World", "Xform"), "XF003", "ALL")
    _ignore(_mirrored(stage, "/World/A"), "ALL", "XF003")
    _mirrored(stage, "/World/A/B")
    _mirrored(stage, "/World/C")
    stage.Save()
    report = check_file(path)
    assert report.findings == []
    by = {f.prim: (f.data["suppressed_by"], f.data["suppression"]) for f in report.suppressed}
    assert by == {"/World/A": ("/World/A", "XF003"), "/World/A/B": ("/World/A", "XF003"),
                  "/World/C": ("/World", "XF003")}


def test_vectorized_match_agrees_with_an_ancestor_walk():
    rng = np.random.default_rng(7)
    names = ["A", "A_b", "Ab", "B", "a", "A0", "\u00e9t\u00e9"]  # prefixes of each other, and not ASCII

    def path(depth: int) -> str:
        return "".join("/" + names[i] for i in rng.integers(len(names), size=depth))

    entries = sorted({path(int(d)) for d in rng.integers(1, 4, size=40)})
    codes = [str(c) for c in rng.choice(["XF003", "ALL", "XF001"], size=len(entries))]
    table = Suppressions(prim=entries, name=codes, code=codes)
    findings = [path(int(d)) for d in rng.integers(1, 6, size=2000)] + entries

    def walk(p: str) -> int:
        while p:
            own = [i for i, e in enumerate(entries) if e == p and codes[i] in ("XF003", "ALL")]
            if own:
                return next((i for i in own if codes[i] == "XF003"), own[0])
            p = p.rpartition("/")[0]
        return -1

    assert table.match("XF003", findings).tolist() == [walk(p) for p in findings]
    assert (table.match("XF003", findings) >= 0).sum() > 100


def test_skeleton_joints_below_a_suppressed_prim(tmp_path):
    path = tmp_path / "skel.usda"
    path.write_text(SKELETON)
    alone = check_file(path)
    joints = [(f.joint, f.code) for f in alone.findings if f.code == "XF003"]
    assert joints and all(j for j, _ in joints)
    stage = Usd.Stage.Open(str(path))
    _ignore(stage.GetPrimAtPath("/Root"), "XF003")  # an ancestor of the Skeleton
    stage.Save()
    report = check_file(path)
    assert [(f.joint, f.code) for f in report.suppressed] == joints
    assert [f for f in report.findings if f.code != "XF025"] == [f for f in alone.findings if f.code != "XF003"]
    assert "XF025" not in {f.code for f in report.findings}


def test_instancer_instances(write_usda):
    path = write_usda("trees.usda", instancer(
        "Trees", "int[] protoIndices = [0, 0, 0]\npoint3f[] positions = [(0, 0, 0), (1, 0, 0), (2, 0, 0)]\n"
                 "float3[] scales = [(-1, 1, 1), (1, 1, 1), (1, -1, 1)]"))
    alone = check_file(path)
    assert [(f.prim, f.instance) for f in alone.findings if f.code == "XF003"] == [("/Trees", 0), ("/Trees", 2)]
    stage = Usd.Stage.Open(str(path))
    _ignore(stage.GetPrimAtPath("/Trees"), "XF003")
    stage.Save()
    report = check_file(path)
    assert [(f.prim, f.instance, f.attr) for f in report.suppressed] == [("/Trees", 0, "scales"), ("/Trees", 2, "scales")]
    assert "XF003" not in {f.code for f in report.findings}


def _asset(path: Path, ignore: tuple[str, ...] = ("XF003",)) -> Path:
    """/Asset (default prim) with a mirrored child Part; ``ignore`` on /Asset."""
    stage = Usd.Stage.CreateNew(str(path))
    asset = UsdGeom.Xform.Define(stage, "/Asset").GetPrim()
    stage.SetDefaultPrim(asset)
    if ignore:
        _ignore(asset, *ignore)
    _mirrored(stage, "/Asset/Part")
    stage.Save()
    return path


def _scene(path: Path, asset: Path, prims: dict[str, dict]) -> Path:
    """Prims referencing ``asset``, each with its options (``instanceable``, ``ignore``)."""
    stage = Usd.Stage.CreateNew(str(path))
    for prim_path, opts in prims.items():
        prim = UsdGeom.Xform.Define(stage, prim_path).GetPrim()
        prim.GetReferences().AddReference(f"./{asset.name}")
        if opts.get("instanceable"):
            prim.SetInstanceable(True)
        if "ignore" in opts:
            _ignore(prim, *opts["ignore"])
    stage.Save()
    return path


@pytest.mark.parametrize("suffix", [".usda", ".usdc"])
def test_an_asset_checked_through_a_reference_is_suppressed_the_same_way(tmp_path, suffix):
    asset = _asset(tmp_path / f"asset{suffix}")
    alone = check_file(asset)
    assert alone.findings == [] and _sites(alone.suppressed) == [("/Asset/Part", "XF003")]
    scene = _scene(tmp_path / "scene.usda", asset, {"/World/Prop": {}, "/World/Open": {"ignore": ()}})
    report = check_file(scene)
    assert _sites(report.suppressed) == [("/World/Prop/Part", "XF003")]
    assert report.suppressed[0].data["suppressed_by"] == "/World/Prop"
    assert report.suppressed[0].layer == str(asset)
    # the referencing prim's own (empty) value is the stronger opinion: nothing suppressed below it
    assert _sites(report.findings) == [("/World/Open/Part", "XF003")]


def test_native_instances(tmp_path):
    bare = _asset(tmp_path / "bare.usda", ignore=())
    instanced = {"/World/A": {"instanceable": True}, "/World/B": {"instanceable": True}}
    grouped = check_file(_scene(tmp_path / "plain.usda", bare, instanced)).findings
    assert [(f.prim, f.code, f.data["instances"]) for f in grouped] == [("/World/A/Part", "XF003", 2)]
    # an entry inside the prototype (the asset) is every instance's
    inside = check_file(_scene(tmp_path / "inside.usda", _asset(tmp_path / "asset.usda"), instanced))
    assert inside.findings == [] and _sites(inside.suppressed) == [("/World/A/Part", "XF003")]
    # an entry on one instance prim: the other instance still shows the problem
    one = {**instanced, "/World/A": {"instanceable": True, "ignore": ("XF003",)}}
    report = check_file(_scene(tmp_path / "one.usda", bare, one))
    assert [(f.prim, f.code) for f in report.findings] == [("/World/A/Part", "XF003")] and report.suppressed == []
    both = {path: {**opts, "ignore": ("XF003",)} for path, opts in instanced.items()}
    report = check_file(_scene(tmp_path / "both.usda", bare, both))
    assert report.findings == [] and _sites(report.suppressed) == [("/World/A/Part", "XF003")]


def test_summary_counts_per_file_and_overall(props, tmp_path):
    clean = tmp_path / "clean.usda"
    stage = Usd.Stage.CreateNew(str(clean))
    _mirrored(stage, "/Lone")
    stage.Save()
    report = check_paths([props, clean])
    assert report.summary.suppressed == 2 and report.summary.suppressed_by_file == {str(props): 2}
    assert report.summary.findings == 4 and report.summary.by_rule == {"negative-determinant": 3, "sheared-local": 1}
    summary = json.loads(render_json(report))["summary"]
    assert summary["suppressed"] == 2 and summary["suppressed_by_file"] == {str(props): 2}
    text = render_text(report)
    assert "; 2 suppressed in the asset" in text and f"  suppressed: 2 in {props}\n" in text
    assert "(suppressed by" not in text
    # without suppressions in the assets, nothing of them in the reports
    plain = check_paths([clean])
    assert "suppress" not in render_json(plain) and "suppress" not in render_text(plain)
    assert "suppress" not in render_json(plain, show_suppressed=False)
    assert json.loads(render_json(plain, show_suppressed=True))["suppressed"] == []


def test_show_suppressed_in_text_json_and_sarif(props):
    text = _cli(props, "--show-suppressed", "--fail-on", "never")
    assert text.returncode == 0, text.stderr
    assert (f"{props}: /World/Prop/Part: XF003 negative-determinant: local matrix (xformOp:scale) is a reflection "
            "(determinant -1) (suppressed by negative-determinant on /World/Prop)") in text.stdout.splitlines()
    assert _cli(props, "--fail-on", "never").stdout.count("(suppressed by") == 0
    report = json.loads(_cli(props, "--show-suppressed", "--format", "json", "--fail-on", "never").stdout)
    assert [(f["prim"], f["data"]["suppressed_by"]) for f in report["suppressed"]] == [
        ("/World/Prop", "/World/Prop"), ("/World/Prop/Part", "/World/Prop")]
    assert list(report) == ["findings", "suppressed", "summary"]
    sarif = json.loads(_cli(props, "--show-suppressed", "--format", "sarif", "--fail-on", "never").stdout)
    results = sarif["runs"][0]["results"]
    hidden = [r for r in results if "suppressions" in r]
    assert len(results) == 5 and len(hidden) == 2
    for result in hidden:
        (suppression,) = result["suppressions"]
        assert suppression["kind"] == "inSource" and suppression["status"] == "accepted"
        assert suppression["location"]["logicalLocations"][0]["fullyQualifiedName"] == "/World/Prop"
        assert suppression["properties"] == {"key": KEY, "entry": "negative-determinant"}
    if SARIF_SCHEMA.is_file():
        jsonschema.validate(sarif, json.loads(SARIF_SCHEMA.read_text()))
    plain = json.loads(_cli(props, "--format", "sarif", "--fail-on", "never").stdout)
    assert all("suppressions" not in r for r in plain["runs"][0]["results"])


def test_suppressed_findings_do_not_fail_the_check(tmp_path):
    path = tmp_path / "sheared.usda"
    stage = Usd.Stage.CreateNew(str(path))
    sheared = UsdGeom.Xform.Define(stage, "/Sheared")
    sheared.AddTransformOp().Set(Gf.Matrix4d(1, 0, 0, 0, 0.5, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1))
    stage.Save()
    assert _cli(path).returncode == 1
    _ignore(sheared.GetPrim(), "XF001")
    stage.Save()
    result = _cli(path)
    assert result.returncode == 0 and "1 suppressed in the asset" in result.stdout, result.stdout


def _unused(report) -> list[tuple[str, str | None, str]]:
    return [(f.prim, f.data["entry"], f.data["reason"]) for f in report.findings if f.code == "XF025"]


@pytest.fixture
def entries(tmp_path: Path) -> Path:
    """Entries used, unused, unknown, duplicated, for rules not run, and malformed."""
    path = tmp_path / "entries.usda"
    stage = Usd.Stage.CreateNew(str(path))
    _ignore(_mirrored(stage, "/Used"), "XF003", "sheared-local", "XF3", "negative-determinant", "XF013")
    _ignore(stage.DefinePrim("/OnlyUnused", "Xform"), "XF001")
    _ignore(stage.DefinePrim("/Everything", "Xform"), "ALL")
    stage.DefinePrim("/Wrong", "Xform").SetCustomDataByKey(KEY, "XF003")
    stage.Save()
    return path


def test_unused_suppression_reports_the_entries_that_suppress_nothing(entries):
    report = check_file(entries)
    assert _unused(report) == [("/OnlyUnused", "XF001", "unused"), ("/Used", "sheared-local", "unused"),
                               ("/Used", "XF3", "unknown"), ("/Used", "negative-determinant", "duplicate"),
                               ("/Wrong", None, "malformed")]
    assert all(f.layer == str(entries) and f.data["key"] == KEY and f.severity.value == "warning"
               for f in report.findings if f.code == "XF025")
    # XF013 is off by default and ALL covers rules that did not run: neither is judged;
    # with every rule, both are
    everything = check_file(entries, CheckOptions(select=["ALL"]))
    assert set(_unused(everything)) - set(_unused(report)) == {("/Used", "XF013", "unused"), ("/Everything", "ALL", "unused")}
    # a rule not selected cannot show its entries used or unused; --time sees some times only
    ignoring = check_file(entries, CheckOptions(ignore=["XF001"]))
    assert ("/OnlyUnused", "XF001", "unused") not in _unused(ignoring)
    assert {reason for _, _, reason in _unused(check_file(entries, CheckOptions(time=1)))} == {"unknown", "malformed"}


def test_only_an_entry_naming_unused_suppression_silences_it(entries):
    stage = Usd.Stage.Open(str(entries))
    _ignore(stage.GetPrimAtPath("/OnlyUnused"), "XF001", "ALL")
    _ignore(stage.GetPrimAtPath("/Wrong"), "unused-suppression")
    stage.Save()
    report = check_file(entries)
    assert ("/OnlyUnused", "XF001", "unused") in _unused(report)  # ALL does not cover XF025
    assert [f.prim for f in report.suppressed if f.code == "XF025"] == []
    stage = Usd.Stage.Open(str(entries))
    stage.GetPrimAtPath("/OnlyUnused").SetCustomDataByKey(KEY, Vt.StringArray(["XF001", "XF025"]))
    stage.Save()
    report = check_file(entries)
    assert "/OnlyUnused" not in {f.prim for f in report.findings}
    assert [(f.prim, f.data["entry"]) for f in report.suppressed if f.code == "XF025"] == [("/OnlyUnused", "XF001")]


def test_fix_removes_the_unused_entries_and_a_recheck_is_clean(entries, tmp_path):
    before = entries.read_text()
    out = tmp_path / "fixed.usda"
    result = _cli(entries, "--fix", "-o", out, "--fail-on", "never")
    assert result.returncode == 0, result.stderr
    assert "fixed 5 finding(s)" in result.stderr and entries.read_text() == before
    stage = Usd.Stage.Open(str(out))
    assert list(stage.GetPrimAtPath("/Used").GetCustomDataByKey(KEY)) == ["XF003", "XF013"]
    for gone in ("/OnlyUnused", "/Wrong"):  # the last entry gone: the key (and its dictionary) too
        assert not stage.GetPrimAtPath(gone).HasCustomDataKey("usdXform")
        assert "usdXform" not in Sdf.Layer.FindOrOpen(str(out)).GetPrimAtPath(gone).customData
    recheck = check_file(out)
    assert _unused(recheck) == [] and _sites(recheck.suppressed) == [("/Used", "XF003")]


def test_fix_in_an_overlay_writes_over_a_referenced_entry(tmp_path):
    asset = _asset(tmp_path / "asset.usda", ignore=("XF001",))  # the asset has no shear: unused
    scene = _scene(tmp_path / "scene.usda", asset, {"/World/Prop": {}})
    overlay = tmp_path / "overlay.usda"
    result = _cli(scene, "--fix", "--overlay", overlay, "--fail-on", "never")
    assert result.returncode == 0, result.stderr
    layer = Sdf.Layer.FindOrOpen(str(overlay))
    assert list(layer.GetPrimAtPath("/World/Prop").customData["usdXform"]["ignore"]) == []
    assert Usd.Stage.Open(str(asset)).GetPrimAtPath("/Asset").GetCustomDataByKey(KEY) == ["XF001"]
    assert _unused(check_file(overlay)) == []


def test_usdvalidation_gets_the_suppressions_and_the_fixer(props, tmp_path):
    usdvalidation.register()
    stage = Usd.Stage.Open(str(props))
    _ignore(stage.GetPrimAtPath("/World/Other"), "XF003", "singular")
    errors = UsdValidation.ValidationContext(keywords=["usdXform"]).Validate(stage)
    found = sorted((e.GetName(), str(e.GetSites()[0].GetPrim().GetPath())) for e in errors)
    assert found == [("negative-determinant", "/World/PropB"), ("sheared-local", "/World/Prop/Sheared"),
                     ("unused-suppression", "/World/Other"), ("xform-common-api-incompatible", "/World/Prop/Sheared")]
    (error,) = [e for e in errors if e.GetName() == "unused-suppression"]
    (fixer,) = error.GetFixers()
    assert fixer.ApplyFix(error, Usd.EditTarget(stage.GetRootLayer()))
    assert list(stage.GetPrimAtPath("/World/Other").GetCustomDataByKey(KEY)) == ["XF003"]
    again = UsdValidation.ValidationContext(keywords=["usdXform"]).Validate(stage)
    assert "unused-suppression" not in {e.GetName() for e in again}


def test_prims_that_are_no_xformables_and_the_pseudo_root(write_usda):
    """An entry on a Scope covers the arcs below it; a finding on ``/`` (a missing
    sublayer of the stage) is never suppressed in the asset, not even by the default prim."""
    path = write_usda("set.usda", 'def Scope "Set" (\n    customData = {\n        dictionary usdXform = {\n'
                                  '            string[] ignore = ["unresolved-layer"]\n        }\n    }\n)\n{\n'
                                  '    def Scope "Dressing" (\n        prepend references = @./missing.usda@\n    )\n    {\n    }\n}\n')
    report = check_file(path)
    assert report.findings == [] and _sites(report.suppressed) == [("/Set/Dressing", "XF019")]
    rooted = path.with_name("rooted.usda")  # (another file: usd-core keeps the first layer it read)
    rooted.write_text(path.read_text().replace('upAxis = "Y"', 'upAxis = "Y"\n    defaultPrim = "Set"\n    subLayers = [@./gone.usda@]'))
    report = check_file(rooted)
    assert _sites(report.findings) == [("/", "XF019")] and _sites(report.suppressed) == [("/Set/Dressing", "XF019")]


def test_nvidia_validator_gets_the_suppressions(props, tmp_path):
    from tests.hosts.conftest import check_json
    from tests.hosts.test_nvidia import expected_keys, issue_keys, validate

    issues = issue_keys(validate(props, tmp_path))
    assert issues == expected_keys(check_json([props]))
    assert {(slug, prim) for slug, prim, _, _ in issues if slug == "negative-determinant"} == {
        ("negative-determinant", "/World/PropB"), ("negative-determinant", "/World/Other")}
