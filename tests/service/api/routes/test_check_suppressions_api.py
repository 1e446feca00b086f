"""POST /v1/check honours the suppressions an uploaded asset carries (usdXform:ignore)."""

from __future__ import annotations

from pathlib import Path

from pxr import Gf, Usd, UsdGeom, Vt
from usd_assets import upload

from usd_xform.check import check_file


def _write(path: Path) -> Path:
    """/World/Sheared (XF001, suppressed; an unused XF014 entry beside it) and /World/Other (XF003)."""
    stage = Usd.Stage.CreateNew(str(path))
    sheared = UsdGeom.Xform.Define(stage, "/World/Sheared")
    sheared.AddTransformOp().Set(Gf.Matrix4d(1, 0, 0, 0, 0.5, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1))
    sheared.GetPrim().SetCustomDataByKey("usdXform:ignore", Vt.StringArray(["sheared-local", "XF014"]))
    UsdGeom.Xform.Define(stage, "/World/Other").AddScaleOp().Set(Gf.Vec3f(-1, 1, 1))
    stage.Save()
    return path


def test_an_uploaded_asset_keeps_its_suppressions(client, tmp_path):
    sent = _write(tmp_path / "prop.usda")
    response = client.post("/v1/check", files=upload(sent))
    assert response.status_code == 200, response.text
    report = response.json()["report"]
    assert [(f["prim"], f["code"]) for f in report["findings"]] == [("/World/Other", "XF003"), ("/World/Sheared", "XF025")]
    assert report["findings"][1]["data"]["entry"] == "XF014"
    assert report["summary"]["suppressed"] == 1 and report["summary"]["suppressed_by_file"] == {"prop.usda": 1}
    assert response.json()["failed"] is False  # the only error is suppressed
    local = check_file(sent)
    assert [(f.prim, f.code) for f in local.suppressed] == [("/World/Sheared", "XF001")]
