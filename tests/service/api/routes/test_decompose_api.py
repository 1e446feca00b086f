"""POST /v1/decompose: per-prim records, checked against usd-core."""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdGeom
from usd_assets import upload, write_clean, write_sheared


def test_records_match_usd_core(client, tmp_path):
    source = write_sheared(tmp_path / "sheared.usda")
    response = client.post("/v1/decompose", files=upload(source))
    assert response.status_code == 200, response.text
    records = response.json()["report"]
    stage = Usd.Stage.Open(str(source))
    cache = UsdGeom.XformCache()
    assert [r["prim"] for r in records] == ["/World", "/World/Sheared"]
    for record in records:
        prim = stage.GetPrimAtPath(record["prim"])
        local = np.array(UsdGeom.Xformable(prim).GetLocalTransformation())
        assert np.allclose(record["local"], local, atol=1e-12)
        assert np.allclose(record["world"], np.array(cache.GetLocalToWorldTransform(prim)), atol=1e-12)


def test_prims_time_and_order_options(client):
    response = client.post("/v1/decompose", json={"path": "assets/clean.usda", "prims": ["/A"], "order": "ZYX"})
    assert response.status_code == 200, response.text
    (record,) = response.json()["report"]
    assert record["prim"] == "/A" and record["rotation_order"] == "ZYX"
    missing = client.post("/v1/decompose", json={"path": "assets/clean.usda", "prims": ["/Nope"]})
    assert missing.status_code == 422 and missing.json()["detail"] == "/Nope: no such prim"
    bad_order = client.post("/v1/decompose", json={"path": "assets/clean.usda", "order": "XXY"})
    assert bad_order.status_code == 422 and "order" in bad_order.json()["detail"]


def test_an_uploaded_clean_file(client, tmp_path):
    response = client.post("/v1/decompose", files=upload(write_clean(tmp_path / "c.usda")), data={"options": '{"time": 1}'})
    assert response.status_code == 200 and response.json()["report"][0]["time"] == 1
