"""/healthz, /readyz, /metrics and the bearer tokens, on the real server."""

from __future__ import annotations

import httpx
from service_harness import TOKENS
from usd_assets import upload, write_clean


def test_healthz_and_readyz_need_no_token(server):
    with server.client(token=None) as anonymous:
        health = anonymous.get("/healthz")
        ready = anonymous.get("/readyz")
    assert health.status_code == 200 and health.json()["status"] == "ok"
    assert ready.status_code == 200
    body = ready.json()
    assert body["ready"] is True and body["workers"] == 2 and body["alive"] >= 1


def test_metrics_are_prometheus_text(server, client, tmp_path):
    client.post("/v1/check", files=upload(write_clean(tmp_path / "clean.usda")))
    with server.client(token=None) as anonymous:
        response = anonymous.get("/metrics")
    assert response.status_code == 200 and response.headers["content-type"].startswith("text/plain")
    text = response.text
    assert 'usd_xform_requests_total{method="POST",route="/v1/check",status="200"}' in text
    assert 'usd_xform_request_duration_seconds_bucket{le="0.5",method="POST",route="/v1/check"}' in text
    for reason in ("crash", "timeout", "memory", "exit"):
        assert f'usd_xform_worker_restarts_total{{reason="{reason}"}}' in text
    assert 'usd_xform_workers{state="configured"} 2.0' in text


def test_unknown_paths_are_one_metric_label(server, client):
    for i in range(3):
        assert client.get(f"/probe/{i}").status_code == 404
    assert 'route="unmatched",status="404"' in client.get("/metrics").text
    assert "/probe/" not in client.get("/metrics").text


def test_v1_needs_one_of_the_tokens(server, tmp_path):
    files = upload(write_clean(tmp_path / "clean.usda"))
    for token, status in ((None, 401), ("wrong", 401), (TOKENS[0], 200), (TOKENS[1], 200)):
        with server.client(token=token) as http:
            response = http.post("/v1/check", files=files)
            rules = http.get("/v1/rules")
        assert response.status_code == status and rules.status_code == status
        if status == 401:
            assert response.headers["www-authenticate"] == "Bearer"
            assert response.json()["error"] == "Unauthorized"
    other_scheme = httpx.post(f"{server.url}/v1/check", files=files, headers={"Authorization": f"Basic {TOKENS[0]}"})
    assert other_scheme.status_code == 401
