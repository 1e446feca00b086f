"""POST /v1/diff and the ``diff`` job on the real server: uploads of two versions and
paths under the asset roots; every world it reports is usd-core's (XformCache)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from pxr import Usd, UsdGeom


def write_version(path: Path, parent_x: float = 1.0, as_matrix: bool = False) -> Path:
    """/World/Parent (10 children) at ``parent_x``; /World/Stack as ops or as one matrix op."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.Xform.Define(stage, "/World")
    UsdGeom.Xform.Define(stage, "/World/Parent").AddTranslateOp().Set((parent_x, 2.0, 3.0))
    for i in range(10):
        UsdGeom.Xform.Define(stage, f"/World/Parent/C{i}").AddTranslateOp().Set((float(i), 0.5, 0.0))
    stack = UsdGeom.Xform.Define(stage, "/World/Stack")
    if as_matrix:
        from pxr import Gf

        stack.AddTransformOp().Set(Gf.Matrix4d(1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 4, 5, 6, 1))
    else:
        stack.AddTranslateOp().Set((4.0, 5.0, 6.0))
    stage.GetRootLayer().Save()
    return path


def files(old: Path, new: Path) -> dict:
    return {"old": (old.name, old.read_bytes(), "application/octet-stream"),
            "new": (new.name, new.read_bytes(), "application/octet-stream")}


def assert_usd_core_worlds(report: dict, old: Path, new: Path) -> None:
    for side, path in (("old", old), ("new", new)):
        stage, cache = Usd.Stage.Open(str(path)), UsdGeom.XformCache()
        for change in report["changes"]:
            if change[side] is not None:
                expected = cache.GetLocalToWorldTransform(stage.GetPrimAtPath(change["prim"]))
                assert np.allclose(change[side], np.array(expected), atol=1e-12)


def test_two_uploads_same_name_report_the_moved_parent(client, tmp_path):
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    old = write_version(tmp_path / "a" / "asset.usda")
    new = write_version(tmp_path / "b" / "asset.usda", parent_x=1.5, as_matrix=True)
    response = client.post("/v1/diff", files=files(old, new))
    assert response.status_code == 200, response.text
    body = response.json()
    report = body["report"]
    assert body["file"] == "asset.usda" and report["old"] == "asset.usda" and report["new"] == "asset.usda"
    assert report["changed"] is True
    [change] = report["changes"]
    assert (change["prim"], change["kinds"], change["descendants"]) == ("/World/Parent", ["translated"], 10)
    assert [r["prim"] for r in report["restacked"]] == ["/World/Stack"] and not report["restacked"][0]["moved"]
    assert_usd_core_worlds(report, old, new)
    assert "/tmp" not in response.text  # no server path leaks


def test_json_paths_under_the_roots_options_and_html(client, server):
    folder = server.roots / "assets" / "diff"
    folder.mkdir(exist_ok=True)
    write_version(folder / "v1.usda")
    write_version(folder / "v2.usdc", parent_x=1.0 + 1e-9)
    same = client.post("/v1/diff", json={"old": "assets/diff/v1.usda", "new": "assets/diff/v2.usdc"})
    assert same.status_code == 200, same.text
    assert same.json()["report"]["changed"] is False and same.json()["report"]["changes"] == []
    tight = client.post("/v1/diff", json={"old": "assets/diff/v1.usda", "new": "assets/diff/v2.usdc",
                                          "position_tolerance": 1e-12})
    assert tight.json()["report"]["changed"] is True
    assert tight.json()["report"]["tolerances"]["position"] == 1e-12
    page = client.post("/v1/diff?format=html", json={"old": "assets/diff/v1.usda", "new": "assets/diff/v2.usdc",
                                                     "position_tolerance": 1e-12})
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert page.headers["x-usd-xform-failed"] == "true"
    assert "assets/diff/v1.usda" in page.text and page.text.count("<svg") == 2 and str(server.roots) not in page.text


def test_bad_requests_are_one_line_4xx(client, server, tmp_path):
    old = write_version(tmp_path / "old.usda")
    cases = [
        (client.post("/v1/diff", files={"old": ("old.usda", old.read_bytes())}), 422, "'new'"),
        (client.post("/v1/diff", json={"old": "assets/clean.usda"}), 422, "new"),
        (client.post("/v1/diff", json={"old": "assets/clean.usda", "new": "../outside/secret.usda"}), 403, ""),
        (client.post("/v1/diff", json={"old": "assets/clean.usda", "new": "assets/nope.usda"}), 404, "nope"),
        (client.post("/v1/diff", json={"old": "assets/clean.usda", "new": "assets/escape.usda"}), 403, "escape.usda"),
        (client.post("/v1/diff", json={"old": "assets/clean.usda", "new": "assets/clean.usda", "angle_tolerance": -1}),
         422, "angle_tolerance"),
    ]
    for response, status, needle in cases:
        assert response.status_code == status, response.text
        detail = response.json()["detail"]
        assert needle in detail and "\n" not in detail and str(server.roots) not in detail


def wait(client, job_id: str, deadline: float = 120.0) -> dict:
    end = time.monotonic() + deadline
    while time.monotonic() < end:
        job = client.get(f"/v1/jobs/{job_id}").json()
        if job["state"] in ("succeeded", "failed", "cancelled"):
            return job
        time.sleep(0.1)
    raise AssertionError(f"job {job_id} still {job['state']}")


def test_diff_as_a_job_by_paths_and_by_upload(client, server, tmp_path):
    folder = server.roots / "assets" / "diffjob"
    folder.mkdir(exist_ok=True)
    write_version(folder / "v1.usda")
    write_version(folder / "v2.usda", parent_x=3.0)
    sync = client.post("/v1/diff", json={"old": "assets/diffjob/v1.usda", "new": "assets/diffjob/v2.usda"}).json()
    queued = client.post("/v1/jobs", json={"operation": "diff", "old": "assets/diffjob/v1.usda",
                                           "new": "assets/diffjob/v2.usda", "options": {}})
    assert queued.status_code == 202, queued.text
    job = wait(client, queued.json()["id"])
    assert job["state"] == "succeeded" and job["operation"] == "diff", job
    result = client.get(job["result"])
    assert result.status_code == 200 and result.json() == sync
    old, new = write_version(tmp_path / "o.usda"), write_version(tmp_path / "n.usda", parent_x=3.0)
    form = client.post("/v1/jobs", files=files(old, new), data={"operation": "diff", "options": json.dumps({"time": 1})})
    assert form.status_code == 202, form.text
    done = wait(client, form.json()["id"])
    report = client.get(done["result"]).json()["report"]
    assert report["compared"]["times"] == [1.0] and [c["prim"] for c in report["changes"]] == ["/World/Parent"]
    for body, needle in (({"operation": "diff", "path": "assets/diffjob/v1.usda"}, "'old' and 'new'"),
                         ({"operation": "check", "old": "assets/diffjob/v1.usda", "new": "assets/diffjob/v2.usda"}, "'path'")):
        refused = client.post("/v1/jobs", json=body)
        assert refused.status_code == 422 and needle in refused.json()["detail"], refused.text
    mixed = client.post("/v1/jobs", files={"file": ("o.usda", old.read_bytes())}, data={"operation": "diff"})
    assert mixed.status_code == 422 and "'old' and 'new'" in mixed.json()["detail"], mixed.text
