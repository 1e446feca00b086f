"""Every rule on its bad and clean fixture, measured values against usd-core, and the
skeleton findings."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom

from usd_xform.check import CheckOptions, check_file
from usd_xform.report import Finding, Severity

from .cases import CASES, SKELETON

CASE_IDS = [c.slug for c in CASES]


def _findings(path, slug, **options):
    report = check_file(path, CheckOptions(select=[slug], **options))
    assert report.error is None, report.error
    return report.findings


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_bad_fixture_reports_exactly_the_expected_sites(case, write_usda):
    path = write_usda("bad.usda", case.bad)
    found = _findings(path, case.slug)
    assert [(f.prim, f.time, f.attr) for f in found] == case.expected
    for f in found:
        assert f.rule == case.slug and f.file == str(path) and f.message
        assert Finding.model_validate_json(f.model_dump_json()) == f  # plain, valid field values
        if f.attr is not None:
            assert f.layer == str(path)  # the only layer, holding the opinion


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_clean_fixture_reports_nothing(case, write_usda):
    assert _findings(write_usda("clean.usda", case.clean), case.slug) == []


def _gf_shear_angle(m: Gf.Matrix4d) -> float:
    rows = [Gf.Vec3d(m.GetRow3(i)).GetNormalized() for i in range(3)]
    cosines = [abs(Gf.Dot(rows[a], rows[b])) for a, b in ((0, 1), (0, 2), (1, 2))]
    return math.degrees(math.asin(min(max(cosines), 1.0)))


def test_measured_values_agree_with_usd_core(write_usda):
    case = next(c for c in CASES if c.slug == "sheared-local")
    path = write_usda("bad.usda", case.bad)
    stage = Usd.Stage.Open(str(path))
    for f in _findings(path, "sheared-local"):
        time = Usd.TimeCode.Default() if f.time is None else Usd.TimeCode(f.time)
        local = UsdGeom.Xformable(stage.GetPrimAtPath(f.prim)).GetLocalTransformation(time)
        assert f.data["shear_angle"] == pytest.approx(_gf_shear_angle(local), abs=1e-9)
    neg = write_usda("neg.usda", next(c for c in CASES if c.slug == "negative-determinant").bad)
    (f,) = _findings(neg, "negative-determinant")
    neg_stage = Usd.Stage.Open(str(neg))
    local = UsdGeom.Xformable(neg_stage.GetPrimAtPath(f.prim)).GetLocalTransformation()
    assert f.data["determinant"] == pytest.approx(local.GetDeterminant3(), abs=1e-12)


def test_sheared_world_names_the_ancestor_and_agrees_with_xform_cache(write_usda):
    case = next(c for c in CASES if c.slug == "sheared-world")
    path = write_usda("bad.usda", case.bad)
    stage = Usd.Stage.Open(str(path))
    cache = UsdGeom.XformCache()
    for f in _findings(path, "sheared-world"):
        assert f.data["ancestor"] == "/Stretched"
        world = cache.GetLocalToWorldTransform(stage.GetPrimAtPath(f.prim))
        assert f.data["shear_angle"] == pytest.approx(_gf_shear_angle(world), abs=1e-9)
        assert f.data["shear_angle"] > 1.0


def test_shear_tolerance_option(write_usda):
    path = write_usda("s.usda", next(c for c in CASES if c.slug == "sheared-local").bad)
    angles = sorted(f.data["shear_angle"] for f in _findings(path, "sheared-local"))
    assert len(_findings(path, "sheared-local", shear_tolerance=angles[0] + 1e-6)) == 1
    assert _findings(path, "sheared-local", shear_tolerance=90) == []


def test_time_option_checks_that_time_only(write_usda):
    path = write_usda("t.usda", next(c for c in CASES if c.slug == "singular").bad)
    assert [f.time for f in _findings(path, "singular", time=2.0)] == [2.0]
    assert _findings(path, "singular", time=1.0) == []
    assert _findings(path, "singular", time=1.5) == []  # interpolated: scale y = 0.5


def test_default_value_nobody_authored_is_not_reported(write_usda):
    # only time samples: at the default time usd-core evaluates the op as identity
    path = write_usda("d.usda", 'def Xform "A"\n{\n    float3 xformOp:scale.timeSamples = {1: (-1, 1, 1), 2: (-2, 1, 1)}\n'
                                '    uniform token[] xformOpOrder = ["xformOp:scale"]\n}\n')
    assert [f.time for f in _findings(path, "negative-determinant")] == [1.0, 2.0]


def test_time_sampled_parent_shears_a_static_child_at_the_parent_times(write_usda):
    body = ('def Xform "P"\n{\n    float3 xformOp:scale.timeSamples = {1: (1, 1, 1), 2: (1, 3, 1)}\n'
            '    uniform token[] xformOpOrder = ["xformOp:scale"]\n'
            '    def Xform "C"\n    {\n        float xformOp:rotateZ = 30\n'
            '        uniform token[] xformOpOrder = ["xformOp:rotateZ"]\n    }\n}\n')
    found = _findings(write_usda("p.usda", body), "sheared-world")
    assert [(f.prim, f.time, f.data["ancestor"]) for f in found] == [("/P/C", 2.0, "/P")]


def test_skeleton_joint_findings_carry_joint_and_attr(write_usda):
    path = write_usda("skel.usda", SKELETON, header=False)
    report = check_file(path, CheckOptions(ignore=["asymmetric-pair"]))
    assert report.error is None
    got = {(f.rule, f.prim, f.joint, f.attr, f.time) for f in report.findings}
    assert all(Finding.model_validate_json(f.model_dump_json()) == f for f in report.findings)
    assert got == {
        ("negative-determinant", "/Root/Skel", "Hips/R", "bindTransforms", None),
        ("singular", "/Root/Skel", "Hips/L", "restTransforms", None),
        ("singular", "/Root/Skel/Anim", "Hips/L", "scales", 2.0),
        ("non-unit-quaternion", "/Root/Skel/Anim", "Hips/L", "rotations", 2.0),
        ("non-finite", "/Root/Skel/Anim", "Hips/R", "translations", 2.0),
    }
    assert all(f.layer == str(path) for f in report.findings)


def test_findings_carry_the_layer_of_the_strongest_opinion(tmp_path):
    base = tmp_path / "base.usda"
    base.write_text('#usda 1.0\ndef Xform "A"\n{\n    float3 xformOp:scale = (1, 1, 1)\n'
                    '    double3 xformOp:translate = (0, 0, 0)\n'
                    '    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:scale"]\n}\n')
    shot = tmp_path / "shot.usda"
    shot.write_text('#usda 1.0\n(\n    subLayers = [@./base.usda@]\n)\n'
                    'over "A"\n{\n    float3 xformOp:scale = (-1, 1, 1)\n}\n')
    (f,) = _findings(shot, "negative-determinant")
    assert (f.attr, f.layer) == ("xformOp:scale", str(shot))
    base_only = _findings(base, "negative-determinant")
    assert base_only == []


def test_usdc_and_usdz_inputs(tmp_path, write_usda):
    from pxr import UsdUtils

    src = write_usda("neg.usda", next(c for c in CASES if c.slug == "negative-determinant").bad)
    crate = tmp_path / "neg.usdc"
    Usd.Stage.Open(str(src)).Export(str(crate))
    package = tmp_path / "neg.usdz"
    assert UsdUtils.CreateNewUsdzPackage(str(crate), str(package))
    for path in (crate, package):
        (f,) = _findings(path, "negative-determinant")
        assert (f.prim, f.severity, f.file) == ("/Mirrored", Severity.WARNING, str(path))


def test_batched_over_many_prims_and_times(write_usda):
    # 200 animated prims, every tenth reflected at one of 5 samples
    blocks = []
    for i in range(200):
        samples = ", ".join(f"{t}: ({-1 if (i % 10 == 0 and t == (i // 10) % 5) else 1}, 1, 1)" for t in range(5))
        blocks.append(f'def Xform "P{i}"\n{{\n    float3 xformOp:scale.timeSamples = {{{samples}}}\n'
                      f'    uniform token[] xformOpOrder = ["xformOp:scale"]\n}}\n')
    found = _findings(write_usda("many.usda", "".join(blocks)), "negative-determinant")
    assert sorted((f.prim, f.time) for f in found) == sorted((f"/P{i}", float((i // 10) % 5)) for i in range(0, 200, 10))
    assert np.all([f.attr == "xformOp:scale" for f in found])


def test_a_failing_rule_becomes_a_file_error_not_a_traceback(write_usda, monkeypatch):
    from usd_xform.check import get_rule

    def boom(ctx):
        raise ZeroDivisionError("boom")

    # Rule is frozen: swap the check in its __dict__; monkeypatch restores it
    monkeypatch.setitem(get_rule("unused-op").__dict__, "check", boom)
    report = check_file(write_usda("a.usda", CASES[0].clean))
    assert report.findings == []
    assert report.error == "internal error while checking (ZeroDivisionError: boom); please report it"
