"""The service reads the project config for path inputs (never above the asset root the
file is in); the request's own options win; uploads keep taking only ``options``."""

from __future__ import annotations

import json

from usd_assets import upload, write_sheared


def _codes(response) -> set[str]:
    assert response.status_code == 200, response.text
    return {f["code"] for f in response.json()["report"]["findings"]}


def test_path_inputs_take_the_config_and_the_request_wins(server, client):
    folder = server.roots / "configured"
    folder.mkdir(exist_ok=True)
    (folder / "props").mkdir(exist_ok=True)
    asset = write_sheared(folder / "props" / "sheared.usda")
    (folder / "usd-xform.toml").write_text('fail-on = "never"\n[per-path-ignores]\n"props/**" = ["sheared-local"]\n')
    configured = client.post("/v1/check", json={"path": "configured/props/sheared.usda"})
    assert "XF001" not in _codes(configured) and configured.json()["failed"] is False
    # the request's options win over the config's
    given = client.post("/v1/check", json={"path": "configured/props/sheared.usda", "fail_on": "error", "select": ["XF002"]})
    assert _codes(given) <= {"XF002"} and given.json()["failed"] is (bool(_codes(given)))
    # an upload of the same file: no config
    assert "XF001" in _codes(client.post("/v1/check", files=upload(asset)))


def test_no_config_above_the_asset_root(server, client):
    above = server.roots.parent / "usd-xform.toml"
    above.write_text('ignore = ["XF001"]\n')
    try:
        assert "XF001" in _codes(client.post("/v1/check", json={"path": "assets/sheared.usda"}))
    finally:
        above.unlink()


def test_a_bad_config_is_a_4xx_naming_the_key(server, client):
    folder = server.roots / "badly-configured"
    folder.mkdir(exist_ok=True)
    write_sheared(folder / "sheared.usda")
    (folder / ".usd-xform.toml").write_text('shear-tolerance = "wide"\n')
    response = client.post("/v1/check", json={"path": "badly-configured/sheared.usda"})
    assert response.status_code == 400  # a usage error (the config is refused), one line
    text = json.dumps(response.json())
    assert "key 'shear-tolerance'" in text and str(server.roots) not in text  # no server path leaks
