"""What pipelines may send, on the real server: bad files, bad bodies, escapes, too much,
all at once, and a worker killed mid-request.  The server must answer each with a 4xx
(or 504) and a one-line message, and stay up."""

from __future__ import annotations

import json
import os
import signal
import time
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest
from service_harness import JSON_LIMIT, SENTINEL_PRIM, UPLOAD_LIMIT
from usd_assets import cpu_ticks, export, upload, worker_pids, write_referencing, write_sheared


def _error(response: httpx.Response, status: int) -> str:
    assert response.status_code == status, response.text
    body = response.json()
    assert set(body) <= {"detail", "error", "not_opened"} and "\n" not in body["detail"]
    assert "Traceback" not in response.text
    return body["detail"]


def _still_up(client, tmp_path):
    assert client.post("/v1/check", files=upload(write_sheared(tmp_path / "ok.usda"))).status_code == 200


def test_random_bytes_named_usda(client, tmp_path):
    junk = tmp_path / "junk.usda"
    junk.write_bytes(os.urandom(4096))
    detail = _error(client.post("/v1/check", files=upload(junk)), 422)
    assert detail.startswith("junk.usda: ")
    _still_up(client, tmp_path)


def test_a_truncated_usdc(client, tmp_path):
    crate = export(write_sheared(tmp_path / "s.usda"), tmp_path / "cut.usdc")
    crate.write_bytes(crate.read_bytes()[: crate.stat().st_size // 2])
    for endpoint in ("/v1/check", "/v1/decompose", "/v1/mirror"):
        assert _error(client.post(endpoint, files=upload(crate)), 422).startswith("cut.usdc: ")
    _still_up(client, tmp_path)


@pytest.mark.parametrize("name", ["model.obj", "notes.txt", "archive.zip", "noextension"])
def test_wrong_extensions_are_415(client, name):
    files = {"file": (name, b"#usda 1.0\n", "application/octet-stream")}
    assert "not a USD file" in _error(client.post("/v1/check", files=files), 415)


@pytest.mark.parametrize(
    ("kwargs", "status", "text"),
    [
        ({"files": {"options": (None, "{}")}}, 422, "no 'file' field"),
        ({"files": {"other": ("a.usda", b"x")}}, 422, "unknown form field 'other'"),
        ({"json": {}}, 422, "path"),
        ({"json": {"path": "assets/clean.usda", "nonsense": 1}}, 422, "nonsense"),
        ({"json": {"path": "assets/clean.usda", "shear_tolerance": "wide"}}, 422, "shear_tolerance"),
        ({"json": {"path": "assets/clean.usda", "fail_on": "sometimes"}}, 422, "fail_on"),
        ({"json": {"path": "assets/clean.usda", "select": ["no-such-rule"]}}, 422, "select: unknown rule 'no-such-rule'"),
        ({"json": {"path": "assets/clean.usda", "extend_select": ["XF999"]}}, 422, "extend_select: unknown rule 'XF999'"),
        ({"json": {"path": "assets/clean.usda", "ignore": ["nope"]}}, 422, "ignore: unknown rule 'nope'"),
        ({"content": b"{not json", "headers": {"content-type": "application/json"}}, 422, "JSON"),
        ({"content": b"path=x", "headers": {"content-type": "application/x-www-form-urlencoded"}}, 415, "multipart"),
        ({"content": b"--x\r\n", "headers": {"content-type": "multipart/form-data; boundary=x"}}, 422, "'file'"),
    ],
)
def test_malformed_requests(client, kwargs, status, text):
    detail = _error(client.post("/v1/check", **kwargs), status)
    assert text.lower() in detail.lower()


def test_bad_multipart_options(client, tmp_path):
    files = upload(write_sheared(tmp_path / "s.usda"))
    assert "options" in _error(client.post("/v1/check", files=files, data={"options": "[1, 2"}), 422)
    assert "unknown: extra inputs" in _error(client.post("/v1/check", files=files, data={"options": '{"unknown": 1}'}), 422).lower()


def test_an_oversized_upload_is_413_and_leaves_nothing(server, client, tmp_path):
    big = tmp_path / "big.usda"
    big.write_bytes(b"#usda 1.0\n" + b" " * (UPLOAD_LIMIT + 10))
    assert "exceeds the limit" in _error(client.post("/v1/check", files=upload(big)), 413)

    def chunks():  # no Content-Length: the limit is enforced while streaming
        yield b"--b\r\nContent-Disposition: form-data; name=\"file\"; filename=\"big.usda\"\r\n\r\n"
        for _ in range(UPLOAD_LIMIT // 65536 + 2):
            yield b" " * 65536
        yield b"\r\n--b--\r\n"

    declared = {"file": ("huge.usda", b" " * (UPLOAD_LIMIT + (2 << 20)))}  # refused on Content-Length
    assert "exceeds the limit" in _error(client.post("/v1/check", files=declared), 413)

    streamed = client.post("/v1/check", content=chunks(), headers={"content-type": "multipart/form-data; boundary=b"})
    assert "exceeds the limit" in _error(streamed, 413)
    assert server.staged() == []
    _still_up(client, tmp_path)


def test_oversized_json_and_options_are_413(client, tmp_path):
    padding = ["x" * 64] * (JSON_LIMIT // 64)
    body = {"path": "assets/clean.usda", "select": padding}
    assert "USD_XFORM_MAX_JSON_BYTES" in _error(client.post("/v1/check", json=body), 413)
    files = upload(write_sheared(tmp_path / "s.usda"))
    assert "'options' field exceeds" in _error(client.post("/v1/check", files=files, data={"options": json.dumps(body)}), 413)


@pytest.mark.parametrize(
    ("path", "status", "text"),
    [
        ("../outside/secret.usda", 403, "'..'"),
        ("assets/../../outside/secret.usda", 403, "'..'"),
        ("assets/link.usda", 403, "symlink"),
        ("/etc/passwd", 403, "outside the asset roots"),
        ("assets/none.usda", 404, "no such file"),
        ("assets", 400, "not a file"),
    ],
)
def test_paths_outside_the_roots_are_refused(server, client, path, status, text):
    detail = _error(client.post("/v1/check", json={"path": path}), status)
    assert text in detail and str(server.outside) not in detail


def test_dependencies_outside_the_upload_are_not_opened(server, client, tmp_path):
    sentinel = server.outside / "secret.usda"
    for asset in (str(sentinel), "../../outside/secret.usda", f"{server.outside}/../outside/secret.usda"):
        scene = write_referencing(tmp_path / "scene.usda", asset)
        response = client.post("/v1/check", files=upload(scene))
        assert "resolve outside the allowed roots" in _error(response, 403)
        assert response.json()["not_opened"] == [{"layer": "scene.usda", "kind": "reference", "asset_path": asset}]
        assert SENTINEL_PRIM not in response.text
    # the same file under the asset roots: its reference leaves the roots too
    response = client.post("/v1/check", json={"path": "assets/escape.usda"})
    assert _error(response, 403).startswith("assets/escape.usda: 1 dependencies")
    assert SENTINEL_PRIM not in response.text


def test_concurrent_requests_all_answer(client, tmp_path):
    files = [upload(write_sheared(tmp_path / f"s{i}.usda")) for i in range(10)]
    with ThreadPoolExecutor(10) as pool:
        responses = list(pool.map(lambda f: client.post("/v1/check", files=f), files))
    assert [r.status_code for r in responses] == [200] * 10
    assert len({json.dumps(r.json()["report"]["summary"]) for r in responses}) == 1
    assert {r.json()["file"] for r in responses} == {f"s{i}.usda" for i in range(10)}


def _metric(client, name: str) -> float:
    for line in client.get("/metrics").text.splitlines():
        if line.startswith(name + " ") or line.startswith(name + "{") and line.split(" ")[0] == name:
            return float(line.rsplit(" ", 1)[1])
    return 0.0


def test_a_worker_killed_mid_request_fails_only_that_request(server, client, tmp_path):
    restarts = 'usd_xform_worker_restarts_total{reason="crash"}'
    before = _metric(client, restarts)
    with ThreadPoolExecutor(1) as pool:
        slow = pool.submit(client.post, "/v1/check", json={"path": "assets/slow.usdc"})
        workers = worker_pids(server.process.pid)
        assert len(workers) == 2
        start = {pid: cpu_ticks(pid) for pid in workers}
        time.sleep(0.4)
        busy = max(workers, key=lambda pid: cpu_ticks(pid) - start[pid])
        os.kill(busy, signal.SIGKILL)
        response = slow.result()
    detail = _error(response, 422)
    assert "worker died" in detail and "SIGKILL" in detail
    _still_up(client, tmp_path)
    assert _metric(client, restarts) == before + 1
    end = time.monotonic() + 10
    while len(worker_pids(server.process.pid)) < 2 and time.monotonic() < end:
        time.sleep(0.05)
    assert busy not in worker_pids(server.process.pid) and len(worker_pids(server.process.pid)) == 2


def test_a_request_past_its_timeout_is_504_and_its_worker_replaced(server, client, tmp_path):
    restarts = 'usd_xform_worker_restarts_total{reason="timeout"}'
    before = _metric(client, restarts)
    response = client.post("/v1/check", json={"path": "assets/slow.usdc", "timeout": 0.2})
    assert "0.2 s timeout" in _error(response, 504)
    _still_up(client, tmp_path)
    assert _metric(client, restarts) == before + 1
