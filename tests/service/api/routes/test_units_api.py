"""The units rules over HTTP: POST /v1/check on a path under the roots and on a usdz
upload (the shot with its asset), the unsafe fix returning and writing the corrected
layer, and the same check as an asynchronous job."""

from __future__ import annotations

import base64

import numpy as np
from pxr import Usd, UsdGeom, UsdUtils
from usd_assets import upload

from tests.check.units_scenes import translate, write_asset, write_shot
from tests.service.api.routes.test_jobs_api import jobs, jobs_server, submit, wait  # noqa: F401 (fixtures)
from usd_xform.check import CheckOptions, check_file

UNITS = ["XF021", "XF022", "XF023"]


def _shot(folder):
    folder.mkdir(parents=True, exist_ok=True)
    asset = write_asset(folder / "robot_m_z.usda", 1.0, "Z")
    write_shot(folder / "shot.usda", 0.01, "Y", [("/Shot/Robot", "./robot_m_z.usda", "reference", translate(100, 0, 0))])
    return folder / "shot.usda", asset


def _found(report):
    return sorted((f["prim"], f["code"]) for f in report["findings"] if f["code"] in UNITS)


def _upright_metres(path):
    stage = Usd.Stage.Open(str(path))
    box = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_]).ComputeWorldBound(
        stage.GetPrimAtPath("/Shot/Robot")).ComputeAlignedRange()
    return (np.array(box.GetMax()) - np.array(box.GetMin())) * UsdGeom.GetStageMetersPerUnit(stage)


def test_check_and_unsafe_fix_of_a_path_under_the_roots(server, client):
    shot, _ = _shot(server.roots / "assets" / "units")
    expected = sorted((f.prim, f.code) for f in check_file(shot, CheckOptions(select=UNITS)).findings)
    assert expected == [("/Shot/Robot", "XF021"), ("/Shot/Robot", "XF022")]
    body = client.post("/v1/check", json={"path": "assets/units/shot.usda", "select": UNITS}).json()
    assert _found(body["report"]) == expected and body["failed"] is True
    finding = body["report"]["findings"][0]
    assert finding["data"]["corrective"] == {"xformOp:scale:unitsResolve": [100.0, 100.0, 100.0],
                                             "xformOp:rotateX:unitsResolve": -90.0}
    safe = client.post("/v1/check", json={"path": "assets/units/shot.usda", "select": UNITS, "fix": "safe",
                                          "output": {"path": "out/units.safe.usda"}}).json()
    assert _found(safe["report"]) == expected  # the corrective is an unsafe fix
    response = client.post("/v1/check", json={"path": "assets/units/shot.usda", "select": UNITS, "fix": "unsafe",
                                              "output": {"path": "assets/units/shot.fixed.usda"}})
    assert response.status_code == 200, response.text
    fixed = response.json()
    assert _found(fixed["report"]) == [] and fixed["report"]["summary"]["fixed"] == 2
    written = server.roots / "assets" / "units" / "shot.fixed.usda"
    np.testing.assert_allclose(_upright_metres(written), (2.0, 2.0, 2.0), rtol=1e-9)  # the 2 m cube, 2 m
    again = client.post("/v1/check", json={"path": "assets/units/shot.fixed.usda", "select": UNITS}).json()
    assert _found(again["report"]) == []


def test_a_usdz_upload_with_its_asset_and_sarif(client, tmp_path):
    shot, _ = _shot(tmp_path / "units")
    package = tmp_path / "shot.usdz"
    assert UsdUtils.CreateNewUsdzPackage(str(shot), str(package))
    body = client.post("/v1/check", files=upload(package), data={"options": '{"select": ["XF021", "XF022"]}'}).json()
    assert _found(body["report"]) == [("/Shot/Robot", "XF021"), ("/Shot/Robot", "XF022")]
    sarif = client.post("/v1/check", files=upload(package),
                        data={"options": '{"select": ["XF021", "XF022"], "format": "sarif"}'}).json()["report"]
    results = sarif["runs"][0]["results"]
    assert sorted(r["ruleId"] for r in results) == ["XF021", "XF022"]
    rules = {r["id"]: r for r in sarif["runs"][0]["tool"]["driver"]["rules"]}
    assert rules["XF021"]["name"] == "layer-units-mismatch" and rules["XF022"]["name"] == "layer-up-axis-mismatch"


def test_a_units_check_job_with_the_unsafe_fix(jobs_server, jobs):
    _shot(jobs_server.roots / "assets" / "units")
    job = submit(jobs, operation="check", path="assets/units/shot.usda",
                 options={"select": UNITS, "fail_on": "never"})
    done = wait(jobs, job["id"])
    assert done["state"] == "succeeded", done
    report = jobs.get(done["result"]).json()["report"]
    assert _found(report) == [("/Shot/Robot", "XF021"), ("/Shot/Robot", "XF022")]
    fixing = submit(jobs, operation="check", path="assets/units/shot.usda", options={"select": UNITS, "fix": "unsafe"})
    fixed = jobs.get(wait(jobs, fixing["id"])["result"]).json()
    assert _found(fixed["report"]) == [] and fixed["report"]["summary"]["fixed"] == 2
    layer = base64.b64decode(fixed["output"]["content_base64"])
    assert b"xformOp:scale:unitsResolve" in layer and b"xformOp:rotateX:unitsResolve" in layer
