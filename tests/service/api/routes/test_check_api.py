"""POST /v1/check: uploads in every encoding, path inputs, SARIF, fixes and their outputs."""

from __future__ import annotations

import base64
import hashlib
import json
from pathlib import Path

import jsonschema
import pytest
from pxr import Gf, Usd
from usd_assets import export, upload, write_clean, write_quaternion, write_sheared

from usd_xform.check import check_file

SARIF_SCHEMA = Path(__file__).resolve().parents[4].parent / "shared" / "schemas" / "sarif-schema-2.1.0.json"


def _codes(report: dict) -> set[tuple[str, str]]:
    return {(f["prim"], f["code"]) for f in report["findings"]}


@pytest.mark.parametrize("suffix", [".usda", ".usdc", ".usdz"])
def test_an_upload_gives_the_libraries_findings(server, client, tmp_path, suffix):
    source = write_sheared(tmp_path / "sheared.usda")
    sent = source if suffix == ".usda" else export(source, tmp_path / f"sheared{suffix}")
    response = client.post("/v1/check", files=upload(sent))
    assert response.status_code == 200, response.text
    body = response.json()
    expected = check_file(sent).findings
    assert _codes(body["report"]) == {(f.prim, f.code) for f in expected} and ("/World/Sheared", "XF001") in _codes(body["report"])
    assert body["file"] == sent.name and body["failed"] is True and body["output"] is None
    assert {f["file"] for f in body["report"]["findings"]} == {sent.name}
    assert str(server.staging) not in response.text and "usd-xform-" not in response.text  # no server paths
    assert server.staged() == []


def test_a_path_input_and_options(server, client):
    response = client.post("/v1/check", json={"path": "assets/sheared.usda", "select": ["XF003"], "fail_on": "warning"})
    assert response.status_code == 200, response.text
    assert response.json()["report"]["findings"] == [] and response.json()["failed"] is False
    everything = client.post("/v1/check", json={"path": "assets/sheared.usda"}).json()
    assert ("/World/Sheared", "XF001") in _codes(everything["report"]) and everything["file"] == "assets/sheared.usda"
    clean = client.post("/v1/check", json={"path": "assets/clean.usda", "fail_on": "info"}).json()
    assert clean["failed"] is False and clean["report"]["summary"]["findings"] == 0


def test_multipart_options_are_json(client, tmp_path):
    files = upload(write_sheared(tmp_path / "sheared.usda"))
    response = client.post("/v1/check", files=files, data={"options": json.dumps({"ignore": ["sheared-local"]})})
    assert response.status_code == 200, response.text
    assert "XF001" not in {f["code"] for f in response.json()["report"]["findings"]}


@pytest.mark.skipif(not SARIF_SCHEMA.is_file(), reason="SARIF schema absent")
def test_sarif_validates(client, tmp_path):
    response = client.post("/v1/check", files=upload(write_sheared(tmp_path / "s.usda")), data={"options": '{"format": "sarif"}'})
    assert response.status_code == 200, response.text
    log = response.json()["report"]
    jsonschema.validate(log, json.loads(SARIF_SCHEMA.read_text()))
    assert any(r["ruleId"] == "XF001" for r in log["runs"][0]["results"])


def _orient(path: Path) -> Gf.Quatf:
    stage = Usd.Stage.Open(str(path))
    return stage.GetPrimAtPath("/World/Spin").GetAttribute("xformOp:orient").Get()


def test_fix_returns_the_fixed_layer_inline_and_as_a_download(server, client, tmp_path):
    source = write_quaternion(tmp_path / "spin.usda")
    before = source.read_bytes()
    inline = client.post("/v1/check", files=upload(source), data={"options": '{"fix": "safe"}'})
    assert inline.status_code == 200, inline.text
    body = inline.json()
    assert [f["code"] for f in body["report"]["findings"] if f["code"] == "XF006"] == []
    output = body["output"]
    content = base64.b64decode(output["content_base64"])
    assert output["filename"] == "spin.fixed.usda" and output["format"] == "usda" and output["size"] == len(content)
    assert hashlib.sha256(content).hexdigest() == output["sha256"]
    fixed = tmp_path / "fixed.usda"
    fixed.write_bytes(content)
    assert abs(_orient(fixed).GetLength() - 1) < 1e-6

    download = client.post("/v1/check?download=true", files=upload(source), data={"options": '{"fix": "safe", "output": {"format": "usdc"}}'})
    assert download.status_code == 200, download.text
    assert download.headers["content-disposition"] == 'attachment; filename="spin.fixed.usdc"'
    assert download.headers["content-type"] == "model/vnd.usdc"
    crate = tmp_path / "fixed.usdc"
    crate.write_bytes(download.content)
    assert download.content.startswith(b"PXR-USDC") and abs(_orient(crate).GetLength() - 1) < 1e-6
    assert source.read_bytes() == before and server.staged() == []


def test_fix_writes_atomically_under_the_roots(server, client):
    input_path = server.roots / "assets" / "spin.usda"
    before = input_path.read_bytes()
    response = client.post(
        "/v1/check", json={"path": "assets/spin.usda", "fix": "safe", "output": {"path": "out/spin.fixed.usda"}}
    )
    assert response.status_code == 200, response.text
    written = server.roots / "out" / "spin.fixed.usda"
    output = response.json()["output"]
    assert output["path"] == "out/spin.fixed.usda" and output.get("content_base64") is None
    assert hashlib.sha256(written.read_bytes()).hexdigest() == output["sha256"]
    assert abs(_orient(written).GetLength() - 1) < 1e-6 and input_path.read_bytes() == before
    assert not [p for p in written.parent.iterdir() if p.name.startswith(".")]  # no temporary left


@pytest.mark.parametrize(
    ("body", "status", "text"),
    [
        ({"path": "assets/spin.usda", "fix": "safe", "output": {"path": "../outside/x.usda"}}, 403, "'..'"),
        ({"path": "assets/spin.usda", "fix": "safe", "output": {"path": "assets/spin.usda"}}, 400, "is the input"),
        ({"path": "assets/spin.usda", "fix": "safe", "output": {"path": "missing/x.usda"}}, 422, "does not exist"),
        ({"path": "assets/spin.usda", "fix": "safe", "output": {"path": "out/x.usda", "format": "usdc"}}, 400, "contradicts"),
        ({"path": "assets/spin.usda", "fix": "safe", "output": {"mode": "overlay"}}, 400, "overlay"),
    ],
)
def test_bad_outputs_are_refused_before_any_work(client, body, status, text):
    response = client.post("/v1/check", json=body)
    assert response.status_code == status, response.text
    assert text in response.json()["detail"]


def test_downloads_of_no_layer_or_a_written_one_are_refused(server, client, tmp_path):
    response = client.post("/v1/check?download=true", files=upload(write_clean(tmp_path / "c.usda")))
    assert response.status_code == 400 and "produces no layer" in response.json()["detail"]
    written = {"path": "assets/spin.usda", "fix": "safe", "output": {"path": "out/never.usda"}}
    response = client.post("/v1/check?download=true", json=written)
    assert response.status_code == 400 and "omit one of them" in response.json()["detail"]
    assert not (server.roots / "out" / "never.usda").exists()


def _unresolved(report: dict) -> list[tuple[str, str, str]]:
    return sorted((f["prim"], f["data"]["arc"], f["data"]["asset_path"]) for f in report["findings"] if f["code"] == "XF019")


@pytest.mark.parametrize("suffix", [".usda", ".usdc"])
def test_an_upload_without_its_dependencies_fails_with_unresolved_layers(server, client, tmp_path, suffix):
    """The layers an upload references but did not include: HTTP 200 with XF019
    errors (a gate on ``failed`` stops), never a clean report; no server path leaks."""
    text = tmp_path / "shot.usda"
    text.write_text('#usda 1.0\n(\n    subLayers = [@./layout.usda@]\n)\n\ndef Xform "World"\n{\n'
                    '    def Xform "Set" (\n        references = @./assets/set.usda@\n    )\n    {\n    }\n'
                    '    def Xform "Hero" (\n        payload = @hero.usdc@</Hero>\n    )\n    {\n    }\n}\n')
    sent = text if suffix == ".usda" else export(text, tmp_path / f"shot{suffix}")
    response = client.post("/v1/check", files=upload(sent))
    assert response.status_code == 200, response.text
    body = response.json()
    assert body["failed"] is True
    assert _unresolved(body["report"]) == [
        ("/", "sublayer", "./layout.usda"), ("/World/Hero", "payload", "hero.usdc"), ("/World/Set", "reference", "./assets/set.usda")
    ]
    finding = next(f for f in body["report"]["findings"] if f["prim"] == "/World/Set")
    assert finding["layer"] == sent.name and finding["data"]["identifier"] == "assets/set.usda"
    assert finding["message"].startswith("reference @./assets/set.usda@ did not resolve (no such file)")
    assert str(server.staging) not in response.text and "usd-xform-" not in response.text
    quiet = client.post("/v1/check", files=upload(sent), data={"options": '{"ignore": ["unresolved-layer"]}'})
    assert quiet.status_code == 200 and quiet.json()["failed"] is False
    assert server.staged() == []


def test_a_path_input_with_a_missing_dependency_fails_and_one_outside_is_refused(server, client):
    (server.roots / "assets" / "shot_missing.usda").write_text(
        '#usda 1.0\n\ndef Xform "World" (\n    references = @./gone/set.usda@\n)\n{\n}\n')
    response = client.post("/v1/check", json={"path": "assets/shot_missing.usda"})
    assert response.status_code == 200, response.text
    body = response.json()
    assert body["failed"] is True and _unresolved(body["report"]) == [("/World", "reference", "./gone/set.usda")]
    assert body["report"]["findings"][0]["data"]["identifier"] == "assets/gone/set.usda"
    outside = client.post("/v1/check", json={"path": "assets/escape.usda"})
    assert outside.status_code == 403  # resolving outside the roots stays refused, unopened
