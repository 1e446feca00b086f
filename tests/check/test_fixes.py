"""``--fix``: safe fixes keep every evaluated transform, unsafe ones only with
``--unsafe-fixes``; outputs are -o, an overlay or in place, and the input is untouched."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
from pxr import Sdf, Usd, UsdGeom

from usd_xform.check import CheckOptions, FixOptions, check_file
from usd_xform.xmath import matrix_metrics

from .cases import CASES

BAD = {c.slug: c.bad for c in CASES}


def _locals(path, prim, times):
    stage = Usd.Stage.Open(str(path))
    xf = UsdGeom.Xformable(stage.GetPrimAtPath(prim))
    return np.array([np.array(xf.GetLocalTransformation(Usd.TimeCode.Default() if t is None else Usd.TimeCode(t)))
                     for t in times])


def _fix(path, mode="output", output=None, unsafe=False, select=None):
    return check_file(path, CheckOptions(select=select), FixOptions(mode=mode, output=output and str(output), unsafe=unsafe))


def test_normalize_quaternions_is_safe_and_leaves_the_input_alone(write_usda, tmp_path):
    src = write_usda("q.usda", BAD["non-unit-quaternion"])
    before = src.read_bytes()
    out = tmp_path / "fixed.usdc"
    report = _fix(src, output=out, select=["non-unit-quaternion"])
    assert [f.prim for f in report.fixed] == ["/Long", "/Zero"]
    assert report.findings == [] and report.output == str(out)
    assert src.read_bytes() == before
    for prim, times in (("/Long", [None]), ("/Zero", [1.0, 2.0])):
        np.testing.assert_allclose(_locals(out, prim, times), _locals(src, prim, times), atol=1e-7)
    stage = Usd.Stage.Open(str(out))
    assert stage.GetAttributeAtPath("/Zero.xformOp:orient").Get(2) == stage.GetAttributeAtPath("/Zero.xformOp:orient").Get(1)
    assert check_file(out, CheckOptions(select=["non-unit-quaternion"])).findings == []


def test_drop_dangling_entry_in_an_overlay(write_usda, tmp_path):
    src = write_usda("d.usda", BAD["op-order-missing-op"])
    before = src.read_bytes()
    overlay = tmp_path / "overlay.usda"
    report = _fix(src, mode="overlay", output=overlay)
    assert [f.rule for f in report.fixed] == ["op-order-missing-op"]
    assert src.read_bytes() == before
    layer = Sdf.Layer.FindOrOpen(str(overlay))
    assert list(layer.subLayerPaths) == ["./d.usda"]
    assert list(layer.GetAttributeAtPath("/Dangling.xformOpOrder").default) == ["xformOp:translate"]
    np.testing.assert_array_equal(_locals(overlay, "/Dangling", [None]), _locals(src, "/Dangling", [None]))
    assert check_file(overlay).findings == [f for f in check_file(overlay).findings if f.rule != "op-order-missing-op"]


def test_unsafe_fix_needs_unsafe_fixes(write_usda, tmp_path):
    src = write_usda("s.usda", BAD["sheared-local"])
    safe = _fix(src, output=tmp_path / "safe.usda", select=["sheared-local"])
    assert safe.fixed == [] and len(safe.findings) == 2
    out = tmp_path / "unsafe.usda"
    report = _fix(src, output=out, unsafe=True, select=["sheared-local"])
    assert ("/Sheared", None) in [(f.prim, f.time) for f in report.fixed]
    before, after = _locals(src, "/Sheared", [None])[0], _locals(out, "/Sheared", [None])[0]
    assert matrix_metrics(after).shear_angle < 1e-9
    np.testing.assert_allclose(after[3], before[3])  # position kept
    np.testing.assert_allclose(np.linalg.norm(after[:3, :3], axis=1), np.linalg.norm(before[:3, :3], axis=1))
    assert "/Sheared" not in {f.prim for f in check_file(out, CheckOptions(select=["sheared-local"])).findings}


def test_euler_filter_keeps_each_sample_rotation(write_usda, tmp_path):
    src = write_usda("e.usda", BAD["euler-discontinuity"])
    out = tmp_path / "e.fixed.usda"
    report = _fix(src, output=out, unsafe=True, select=["euler-discontinuity"])
    assert len(report.fixed) == 2 and report.findings == []
    for prim, times in (("/Flip", [1.0, 2.0, 3.0]), ("/Wrap", [0.0, 1.0])):
        np.testing.assert_allclose(_locals(out, prim, times), _locals(src, prim, times), atol=1e-5)
    fixed = Usd.Stage.Open(str(out))
    values = fixed.GetAttributeAtPath("/Wrap.xformOp:rotateY")
    assert [values.Get(t) for t in (0, 1)] == [350.0, 365.0]


def test_cli_in_place_is_atomic_and_reports_what_remains(write_usda, tmp_path):
    src = write_usda("i.usda", BAD["non-unit-quaternion"] + BAD["negative-determinant"])
    proc = subprocess.run([sys.executable, "-m", "usd_xform", "check", str(src), "--fix", "--in-place", "--format", "json"],
                          capture_output=True, text=True, timeout=120)
    data = json.loads(proc.stdout)
    assert proc.returncode == 0  # the remaining finding is a warning
    assert {f["rule"] for f in data["findings"]} == {"negative-determinant"}  # XF013 is off by default
    assert data["summary"]["fixed"] == 2
    assert f"fixed 2 finding(s) in {src}" in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["i.usda"]  # no temporary left behind
    assert check_file(src, CheckOptions(select=["non-unit-quaternion"])).findings == []


def test_fix_output_refused_before_any_work(write_usda, tmp_path):
    src = write_usda("r.usda", BAD["non-unit-quaternion"])
    report = _fix(src, output=tmp_path / "missing-dir" / "o.usda")
    assert report.error and "missing-dir" in report.error
    assert not (tmp_path / "missing-dir").exists()


def test_overlay_fix_of_some_samples_keeps_the_others(write_usda, tmp_path):
    src = write_usda("o.usda", 'def Xform "A"\n{\n    quatf xformOp:orient.timeSamples = {1: (0, 0, 1, 0), '
                               '2: (0, 0, 0, 2), 3: (0, 1, 0, 0)}\n'
                               '    uniform token[] xformOpOrder = ["xformOp:orient"]\n}\n')
    overlay = tmp_path / "fix.usda"
    report = _fix(src, mode="overlay", output=overlay, select=["non-unit-quaternion"])
    assert [f.time for f in report.fixed] == [2.0]
    np.testing.assert_allclose(_locals(overlay, "/A", [1.0, 2.0, 3.0]), _locals(src, "/A", [1.0, 2.0, 3.0]), atol=1e-7)


def test_overlay_orthonormalize_at_one_sample_keeps_the_others(write_usda, tmp_path):
    src = write_usda("m.usda", 'def Xform "A"\n{\n    matrix4d xformOp:transform.timeSamples = {'
                               '1: ((1, 0.5, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1)), '
                               '2: ((2, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (5, 0, 0, 1))}\n'
                               '    uniform token[] xformOpOrder = ["xformOp:transform"]\n}\n')
    overlay = tmp_path / "fix.usda"
    report = _fix(src, mode="overlay", output=overlay, unsafe=True, select=["sheared-local"])
    assert [f.time for f in report.fixed] == [1.0]
    np.testing.assert_array_equal(_locals(overlay, "/A", [2.0]), _locals(src, "/A", [2.0]))
    assert matrix_metrics(_locals(overlay, "/A", [1.0])[0]).shear_angle < 1e-9
