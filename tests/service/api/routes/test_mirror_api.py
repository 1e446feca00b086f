"""POST /v1/mirror: the bundled rig mirrored over HTTP equals the library's own result."""

from __future__ import annotations

import base64
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdSkel
from usd_assets import upload

from usd_xform.mirror.api import MirrorOptions, mirror_file

RIG = Path(__file__).resolve().parents[4] / "usd_xform" / "examples" / "rig.usda"


def _bind(path: Path) -> np.ndarray:
    stage = Usd.Stage.Open(str(path))
    skeleton = next(UsdSkel.Skeleton(p) for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton))
    return np.array(skeleton.GetBindTransformsAttr().Get())


@pytest.fixture()
def scrambled(tmp_path) -> Path:
    """The bundled rig with its right side moved: mirroring from the left restores it."""
    stage = Usd.Stage.Open(str(RIG))
    skeleton = next(UsdSkel.Skeleton(p) for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton))
    joints = list(skeleton.GetJointsAttr().Get())
    bind = np.array(skeleton.GetBindTransformsAttr().Get())
    right = [i for i, j in enumerate(joints) if "Right" in j.rsplit("/", 1)[-1]]
    assert right, "the example rig has right-side joints"
    bind[right, 3, :3] += [0.0, 3.0, 1.0]
    from pxr import Gf, Vt

    skeleton.GetBindTransformsAttr().Set(Vt.Matrix4dArray([Gf.Matrix4d(m.tolist()) for m in bind]))
    path = tmp_path / "rig.usda"
    stage.GetRootLayer().Export(str(path))
    return path


def test_mirror_equals_the_library(client, tmp_path, scrambled):
    response = client.post("/v1/mirror", files=upload(scrambled), data={"options": '{"plane": "yz"}'})
    assert response.status_code == 200, response.text
    body = response.json()
    served = tmp_path / "served.usda"
    served.write_bytes(base64.b64decode(body["output"]["content_base64"]))
    local = tmp_path / "local.usda"
    report = mirror_file(scrambled, MirrorOptions(plane="yz"), output=local, mode="output")
    assert np.allclose(_bind(served), _bind(local), atol=1e-12)
    assert not np.allclose(_bind(served), _bind(scrambled), atol=1e-6)  # something was mirrored
    assert len(body["report"]["rigs"][0]["pairs"]) == len(report.rigs[0].pairs) > 0
    assert body["report"]["file"] == "rig.usda"


def test_dry_run_writes_nothing_and_downloads_and_overlays(client, tmp_path, scrambled):
    dry = client.post("/v1/mirror", files=upload(scrambled), data={"options": '{"dry_run": true}'})
    assert dry.status_code == 200 and dry.json()["output"] is None and dry.json()["report"]["rigs"]
    overlay = client.post(
        "/v1/mirror?download=true", files=upload(scrambled), data={"options": '{"output": {"mode": "overlay"}}'}
    )
    assert overlay.status_code == 200, overlay.text
    text = overlay.content.decode()
    assert "@./rig.usda@" in text and "bindTransforms" in text  # only the edits, over the input
    layer = tmp_path / "over.usda"
    layer.write_bytes(overlay.content)
    mirrored = tmp_path / "full.usda"
    mirror_file(scrambled, MirrorOptions(), output=mirrored, mode="output")
    assert np.allclose(_bind(layer), _bind(mirrored), atol=1e-9)


def test_a_file_without_a_rig_is_a_clear_error(client):
    response = client.post("/v1/mirror", json={"path": "assets/clean.usda"})
    assert response.status_code in (400, 422) and "nothing to mirror" in response.json()["detail"]
    assert response.json()["detail"].startswith("assets/clean.usda")
