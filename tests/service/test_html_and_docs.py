"""The service's ``?format=html`` reports and its offline ``/docs`` and ``/redoc``, on the
real server, the pages loaded in a real headless Chromium with the network blocked."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest
from browser_harness import ink, png_pixels
from usd_assets import upload

from tests.report.html_stages import HOSTILE_TOKEN, write_problems, write_rig, write_targets


@pytest.fixture(scope="module")
def assets(server) -> dict[str, Path]:
    folder = server.roots / "assets"
    return {"problems": write_problems(folder / "problems.usda"), "rig": write_rig(folder / "rig.usda")}


def _html(response) -> str:
    assert response.status_code == 200, response.text
    assert response.headers["content-type"].startswith("text/html")
    return response.text


def test_check_answers_the_html_report(client, assets, tmp_path):
    page = _html(client.post("/v1/check?format=html", json={"path": "assets/problems.usda"}))
    assert page.startswith("<!DOCTYPE html>") and page.count('class="frame"') >= 20
    assert HOSTILE_TOKEN not in page and "assets/problems.usda" in page
    assert str(assets["problems"]) not in page  # no server path
    # an upload, named by the client; the failed flag rides in a header
    shutil.copy(assets["problems"], tmp_path / "mine.usda")
    response = client.post("/v1/check", params={"format": "html"}, files=upload(tmp_path / "mine.usda"))
    assert "mine.usda" in _html(response) and response.headers["x-usd-xform-failed"] == "true"


def test_check_html_with_fix_needs_the_layer_to_go_somewhere(client, assets, server):
    refused = client.post("/v1/check?format=html", json={"path": "assets/problems.usda", "fix": "safe"})
    assert refused.status_code == 400 and "output.path" in refused.json()["detail"]
    page = _html(client.post("/v1/check?format=html", json={
        "path": "assets/problems.usda", "fix": "safe", "output": {"path": "out/problems.fixed.usda"}}))
    assert "<section id='fixed'>" in page and (server.roots / "out" / "problems.fixed.usda").exists()


def test_sarif_and_html_together_are_refused(client, assets):
    response = client.post("/v1/check?format=html", json={"path": "assets/problems.usda", "format": "sarif"})
    assert response.status_code == 400 and "ask one" in response.json()["detail"]


def test_mirror_and_rewrite_answer_html(client, assets, server, tmp_path):
    page = _html(client.post("/v1/mirror?format=html", json={"path": "assets/rig.usda", "dry_run": True}))
    assert page.count('class="view"') == 3 and "Hips/LeftLeg" in page
    targets = json.loads(write_targets(tmp_path / "t.json").read_text())["targets"]
    page = _html(client.post("/v1/rewrite?format=html", json={
        "path": "assets/problems.usda", "targets": targets, "output": {"path": "out/placed.usda"}}))
    assert page.count("class='card'") == 2 and (server.roots / "out" / "placed.usda").exists()
    refused = client.post("/v1/rewrite?format=html", json={"path": "assets/problems.usda", "targets": targets})
    assert refused.status_code == 400


@pytest.mark.parametrize("operation", ["check", "mirror", "rewrite"])
def test_service_reports_render_offline_in_the_browser(browser, client, assets, tmp_path, operation):
    body = {"check": {"path": "assets/problems.usda"},
            "mirror": {"path": "assets/rig.usda", "dry_run": True},
            "rewrite": {"path": "assets/problems.usda", "output": {"path": f"out/{operation}.usda"},
                        "targets": json.loads(write_targets(tmp_path / "t.json").read_text())["targets"]}}[operation]
    page = tmp_path / f"{operation}.html"
    page.write_text(_html(client.post(f"/v1/{operation}?format=html", json=body)))
    visit = browser.visit(page.as_uri())
    assert visit.blocked == [] and visit.console_errors == [] and visit.page_errors == []
    inked, colours = ink(png_pixels(visit.screenshot))
    assert inked > 0.05 and colours > 50


def test_docs_pages_reference_only_this_server(client):
    page = client.get("/docs")
    assert page.status_code == 200
    urls = re.findall(r"""(?:src|href)\s*=\s*["']([^"']+)""", page.text) + re.findall(r"https?://[^\s\"'<>]+", page.text)
    assert urls and all(not u.startswith(("http://", "https://", "//")) for u in urls), urls
    for asset in ("swagger-ui-bundle.js", "swagger-ui.css", "favicon.png"):
        response = client.get(f"/docs-static/{asset}")
        assert response.status_code == 200 and len(response.content) > 1000, asset


def test_swagger_ui_lists_the_operations_offline(browser, server):
    visit = browser.visit(f"{server.url}/docs", wait_for=".opblock-summary-path")
    assert visit.blocked == [], visit.blocked
    assert visit.console_errors == [] and visit.page_errors == []
    for operation in ("/v1/check", "/v1/mirror", "/v1/rewrite", "/v1/decompose", "/v1/rules"):
        assert operation in visit.text
    assert any(u.endswith("/docs-static/swagger-ui-bundle.js") for u in visit.requested)
    inked, colours = ink(png_pixels(visit.screenshot))
    assert inked > 0.02 and colours > 20


def test_redoc_which_cannot_be_offline_is_not_served(client):
    assert client.get("/redoc").status_code == 404
