"""``primvars:skel:geomBindTransform`` of skinned prims, checked by the matrix rules."""

from __future__ import annotations

import math

import pytest
from pxr import Gf, Usd

from usd_xform.check import CheckOptions, check_file
from usd_xform.read import GEOM_BIND_TRANSFORM, open_stage, read_geom_binds, read_stage

from .instancer_stages import write_skinned

BINDS = {
    "Good": Gf.Matrix4d(1).SetTranslate(Gf.Vec3d(1, 2, 3)),
    "Sheared": Gf.Matrix4d((1, 0.5, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1)),
    "Flat": Gf.Matrix4d(1).SetScale(Gf.Vec3d(1, 0, 1)),
    "Broken": Gf.Matrix4d((1, 0, 0, 0), (0, math.nan, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1)),
    "Mirrored": Gf.Matrix4d(1).SetScale(Gf.Vec3d(-1, 1, 1)),
    "Projective": Gf.Matrix4d((1, 0, 0, 0.5), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1)),
}
EXPECTED = {
    "sheared-local": "/Char/Sheared",
    "singular": "/Char/Flat",
    "non-finite": "/Char/Broken",
    "negative-determinant": "/Char/Mirrored",
    "projective-matrix": "/Char/Projective",
}


@pytest.mark.parametrize("suffix", [".usda", ".usdc"])
def test_bad_binds_are_found_with_their_attribute(tmp_path, suffix):
    path = write_skinned(tmp_path / f"skin{suffix}", BINDS, outside={"Loose": BINDS["Flat"]})
    report = check_file(path, CheckOptions(select=list(EXPECTED)))
    assert report.error is None
    assert {f.rule: f.prim for f in report.findings} == EXPECTED
    assert len(report.findings) == len(EXPECTED)
    assert all(f.attr == GEOM_BIND_TRANSFORM and f.time is None and f.layer == str(path) for f in report.findings)
    # against usd-core: the attribute's own matrix, measured with Gf
    stage = Usd.Stage.Open(str(path))
    for f in report.findings:
        m = stage.GetPrimAtPath(f.prim).GetAttribute(GEOM_BIND_TRANSFORM).Get()
        if f.rule in ("singular", "negative-determinant"):
            assert f.data["determinant"] == pytest.approx(m.GetDeterminant3())
        if f.rule == "sheared-local":
            rows = [m.GetRow3(k) for k in range(2)]
            cos = Gf.Dot(*rows) / (rows[0].GetLength() * rows[1].GetLength())
            assert f.data["shear_angle"] == pytest.approx(math.degrees(math.asin(cos)))
        if f.rule == "projective-matrix":
            assert f.data["last_column"] == [m[r][3] for r in range(4)]


def test_binds_are_read_below_skel_roots_only(tmp_path):
    path = write_skinned(tmp_path / "skin.usda", {"A": BINDS["Good"]}, outside={"Loose": BINDS["Flat"]})
    stage = open_stage(str(path))
    xforms = read_stage(stage)
    binds = read_geom_binds(stage, xforms.skel_root_prims)
    assert binds.prims == ["/Char/A"] and binds.skinned == 1
    assert binds.matrices[0].tolist() == [list(row) for row in BINDS["Good"]]


def test_animated_bind_is_checked_at_its_samples(tmp_path):
    path = write_skinned(tmp_path / "anim.usda", {"A": BINDS["Good"]})
    stage = Usd.Stage.Open(str(path))
    attr = stage.GetPrimAtPath("/Char/A").GetAttribute(GEOM_BIND_TRANSFORM)
    attr.Set(BINDS["Good"], 1.0)
    attr.Set(BINDS["Flat"], 2.0)
    stage.Save()
    report = check_file(path, CheckOptions(select=["singular"]))
    assert [(f.prim, f.time) for f in report.findings] == [("/Char/A", 2.0)]
    assert report.checked.time_samples == 2
