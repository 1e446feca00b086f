"""POST /v1/rewrite: prims land on their world targets (usd-core's XformCache is the judge)."""

from __future__ import annotations

import base64
import json

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom
from usd_assets import upload

TARGET = [[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 1, 0], [4, 5, 6, 1]]  # rotated 90 about Z, moved


@pytest.fixture()
def scene(tmp_path):
    path = tmp_path / "layout.usda"
    stage = Usd.Stage.CreateNew(str(path))
    world = UsdGeom.Xform.Define(stage, "/World")
    world.AddTranslateOp().Set(Gf.Vec3d(1, 0, 0))
    world.AddScaleOp().Set(Gf.Vec3f(2, 2, 2))
    chair = UsdGeom.Xform.Define(stage, "/World/Chair")
    chair.AddTranslateOp().Set(Gf.Vec3d(0, 1, 0))
    chair.AddRotateXYZOp().Set(Gf.Vec3f(0, 0, 10))
    UsdGeom.Xform.Define(stage, "/World/Table").AddTranslateOp().Set(Gf.Vec3d(3, 0, 0))
    stage.GetRootLayer().Save()
    return path


def _world(path, prim):
    stage = Usd.Stage.Open(str(path))
    return np.array(UsdGeom.XformCache().GetLocalToWorldTransform(stage.GetPrimAtPath(prim)))


@pytest.mark.parametrize("fmt", ["usda", "usdc", "usdz"])
def test_targets_are_met_in_every_output_format(client, tmp_path, scene, fmt):
    options = {"targets": [{"prim": "/World/Chair", "world": TARGET}], "output": {"format": fmt}}
    response = client.post("/v1/rewrite?download=true", files=upload(scene), data={"options": json.dumps(options)})
    assert response.status_code == 200, response.text
    result = tmp_path / f"result.{fmt}"
    result.write_bytes(response.content)
    assert np.abs(_world(result, "/World/Chair") - np.array(TARGET)).max() <= 1e-9
    assert np.allclose(_world(result, "/World/Table"), _world(scene, "/World/Table"), atol=1e-12)


def test_report_and_match_target_under_the_roots(server, client, tmp_path):
    source = server.roots / "assets" / "layout.usda"
    stage = Usd.Stage.CreateNew(str(source))
    UsdGeom.Xform.Define(stage, "/World/A").AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    UsdGeom.Xform.Define(stage, "/World/B").AddRotateZOp().Set(45.0)
    stage.GetRootLayer().Save()
    response = client.post(
        "/v1/rewrite",
        json={"path": "assets/layout.usda", "targets": [{"prim": "/World/B", "match": "/World/A"}], "ops": "matrix"},
    )
    assert response.status_code == 200, response.text
    body = response.json()
    (target,) = body["report"]["targets"]
    assert target["prim"] == "/World/B" and target["op_form"] == "matrix" and target["residual_world_error"] <= 1e-9
    assert body["output"]["filename"] == "layout.rewritten.usda"
    result = tmp_path / "layout.rewritten.usda"
    result.write_bytes(base64.b64decode(body["output"]["content_base64"]))
    assert np.allclose(_world(result, "/World/B"), _world(source, "/World/A"), atol=1e-9)


@pytest.mark.parametrize(
    ("targets", "status", "text"),
    [
        ([{"prim": "/World/Nope", "world": TARGET}], 422, "/World/Nope"),
        ([{"prim": "/World/Chair"}], 400, "exactly one of world, match, aim"),
        ([{"prim": "/World/Chair", "world": [[1, 0, 0, 1], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}], 400, "affine"),
        ([], 422, "targets"),
    ],
)
def test_bad_targets_name_the_target(client, scene, targets, status, text):
    options = json.dumps({"targets": targets})
    response = client.post("/v1/rewrite", files=upload(scene), data={"options": options})
    assert response.status_code == status, response.text
    assert text in response.json()["detail"]


def test_an_inline_result_of_a_path_input_keeps_its_relative_paths(server, client, tmp_path):
    folder = server.roots / "assets" / "set"
    folder.mkdir()
    (folder / "base.usda").write_text(
        '#usda 1.0\ndef Xform "World"\n{\n    def Xform "Lamp"\n    {\n        double3 xformOp:translate = (1, 0, 0)\n'
        '        uniform token[] xformOpOrder = ["xformOp:translate"]\n    }\n}\n'
    )
    (folder / "shot.usda").write_text(
        '#usda 1.0\n(\n    subLayers = [@./base.usda@]\n)\n\nover "World"\n{\n    asset tex = @../textures/wood.png@\n}\n'
    )
    options = {"path": "assets/set/shot.usda", "targets": [{"prim": "/World/Lamp", "world": TARGET}]}
    response = client.post("/v1/rewrite?download=true", json=options)
    assert response.status_code == 200, response.text
    text = response.content.decode()
    assert "@./base.usda@" in text and "@../textures/wood.png@" in text  # as if written beside the input
    result = folder / "placed.usda"  # where a client would put it
    result.write_bytes(response.content)
    try:
        assert np.abs(_world(result, "/World/Lamp") - np.array(TARGET)).max() <= 1e-9
    finally:
        result.unlink()
    report = client.post("/v1/rewrite", json=options).json()["report"]
    assert str(server.roots) not in json.dumps(report) and report["input"] == "assets/set/shot.usda"
