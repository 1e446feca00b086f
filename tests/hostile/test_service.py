"""The HTTP service on hostile files: one real server (``usd-xform serve`` in a
subprocess, see conftest) whose asset root is the generated hostile tree.

Every malformed file answers 422 with one line, as an upload and as a path; the server
and its next request survive workers that crash, run out of memory or time out;
nothing outside the roots is opened (the sentinel's token never appears, its atime
does not move, the refused dependencies are listed as not opened); the inputs stay
byte-identical.
"""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from . import files as F
from .conftest import Tree, input_digests

CLIENT_ERROR = range(400, 500)


def _upload(path, name: str | None = None) -> dict:
    return {"file": (name or path.name, path.read_bytes(), "application/octet-stream")}


def _still_serving(client, tree: Tree) -> None:
    """/healthz answers and a valid request still gets its findings."""
    assert client.get("/healthz").status_code == 200
    response = client.post("/v1/check", json={"path": "assets/sheared.usda"})
    assert response.status_code == 200, response.text
    errors = [f for f in response.json()["report"]["findings"] if f["severity"] == "error"]
    assert [f["rule"] for f in errors] == ["sheared-local"]


def _one_line_detail(response, status: int) -> str:
    assert response.status_code == status, (response.status_code, response.text[:500])
    detail = response.json()["detail"]
    assert "\n" not in detail and "Traceback" not in detail
    return detail


def test_malformed_uploads_are_422_with_one_line(client, tree: Tree):
    for item in F.MALFORMED:
        response = client.post("/v1/check", files=_upload(tree.assets / item.name))
        detail = _one_line_detail(response, 422)
        assert detail.startswith(f"{item.name}: "), detail
        assert str(tree.base) not in detail  # no server path leaks
    _still_serving(client, tree)


def test_malformed_paths_are_422_with_one_line(client, tree: Tree):
    for item in F.MALFORMED:
        response = client.post("/v1/check", json={"path": f"assets/{item.name}"})
        detail = _one_line_detail(response, 422)
        assert detail.startswith(f"assets/{item.name}: "), detail


@pytest.mark.parametrize("route", ["/v1/decompose", "/v1/mirror"])
def test_other_operations_refuse_malformed_files_too(client, tree: Tree, route):
    for item in F.MALFORMED[:6]:
        response = client.post(route, files=_upload(tree.assets / item.name))
        assert response.status_code in CLIENT_ERROR, (route, item.name, response.status_code, response.text[:300])


def test_escaping_dependencies_are_refused_and_never_opened(client, tree: Tree):
    sentinel = tree.sentinel
    # control: the files really depend on the sentinel, and plain usd-core reads it
    for name, path in tree.escapes.items():
        if path.suffix == ".usda" and name != "nested-sublayer":
            text = path.read_text()
            assert "secret.usda" in text, name
    sentinel.arm()
    subprocess.run([sys.executable, "-c", "import sys; from pxr import Usd; Usd.Stage.Open(sys.argv[1])",
                    str(tree.escapes["reference-dotdot"])], check=True)
    if sentinel.atime_works:
        assert sentinel.was_read(), "control: a bare usd-core open reads the sentinel"

    for name, path in tree.escapes.items():
        relative = str(path.relative_to(tree.roots))
        ways = [("path", {"json": {"path": relative}})]
        if name != "nested-sublayer":  # uploaded alone, its inner layer is just missing
            ways.append(("upload", {"files": _upload(path)}))
        for how, request in ways:
            sentinel.arm()
            response = client.post("/v1/check", **request)
            assert response.status_code == 403, (name, how, response.status_code, response.text[:300])
            body = response.json()
            assert "outside the allowed roots" in body["detail"], (name, how, body)
            assert body["not_opened"], (name, how, body)
            assert F.SENTINEL_TOKEN not in response.text, (name, how)
            assert not sentinel.was_read(), f"{name} ({how}): the sentinel was read"
    _still_serving(client, tree)


def test_symlinks_out_of_the_roots_are_403(client, tree: Tree):
    for path in ("assets/link-to-secret.usda", "linked-outside/secret.usda", str(tree.sentinel.path),
                 "../outside/secret.usda", "assets/../../outside/secret.usda"):
        tree.sentinel.arm()
        response = client.post("/v1/check", json={"path": path})
        assert response.status_code == 403, (path, response.text)
        assert F.SENTINEL_TOKEN not in response.text
        assert not tree.sentinel.was_read(), path


def test_valid_hostile_uploads(client, tree: Tree):
    """The unaligned usdz and the NaN flood are checked (200, their findings)."""
    response = client.post("/v1/check", files=_upload(tree.assets / "unaligned.usdz"))
    assert response.status_code == 200, response.text
    errors = [(f["prim"], f["rule"]) for f in response.json()["report"]["findings"] if f["severity"] == "error"]
    assert errors == [("/World/Sheared", "sheared-local")]
    response = client.post("/v1/check", files=_upload(tree.assets / "nan-flood.usdc"),
                           data={"options": '{"select": ["non-finite"]}'})
    assert response.status_code == 200, response.text
    assert len(response.json()["report"]["findings"]) == 1000 * 6
    assert response.json()["failed"] is True


def test_odd_upload_names(client, tree: Tree):
    """The name as sent labels the report; the staged file gets a safe name.  (httpx
    sends control characters of a form file name percent-encoded, as HTML5 forms do.)"""
    for name, path in tree.odd.items():
        response = client.post("/v1/check", files=_upload(path, name))
        assert response.status_code == 200, (name, response.text)
        body = response.json()
        sent = re.sub(r"[\x00-\x1a\x1c-\x1f]", lambda m: f"%{ord(m.group()):02X}", name)
        assert body["file"] == sent
        assert {f["file"] for f in body["report"]["findings"]} == {sent}
    response = client.post("/v1/check", files=_upload(tree.odd["with space.usda"], "../../etc/passwd.usda"))
    assert response.status_code == 200 and response.json()["file"] == "../../etc/passwd.usda"


def test_deep_nesting_past_the_request_timeout_is_504_and_the_service_stays_up(client, tree: Tree):
    response = client.post("/v1/check", json={"path": "assets/deep.usda", "timeout": 2})
    detail = _one_line_detail(response, 504)
    assert "timeout" in detail
    _still_serving(client, tree)


def test_ten_million_joints_hit_the_worker_memory_limit(client, tree: Tree, giant):
    """The worker's address-space limit stops it (MemoryError, or usd-core crashing on
    a failed mapping: 422 naming it), or on a loaded machine the request timeout does
    (504); either way the worker is replaced and the service stays up."""
    response = client.post("/v1/check", json={"path": "giant/giant.usdc"})
    assert response.status_code in (422, 504), response.text[:500]
    detail = _one_line_detail(response, response.status_code)
    assert "memory" in detail.lower() or "worker died" in detail or "timeout" in detail, detail
    metrics = client.get("/metrics").text
    assert any(f'reason="{why}"' in metrics for why in ("memory", "crash", "timeout")), metrics[-2000:]
    _still_serving(client, tree)


def test_a_crate_file_that_makes_usd_core_open_forever_is_stopped(client, tree: Tree, tmp_path):
    """Found by bench/fuzz_read.py: one changed byte makes Usd.Stage.Open of this 2 KB
    usdc run for minutes and take gigabytes (bare usd-core too).  The request timeout
    (or the memory limit) stops it; the service stays up."""
    from .fuzzing import FOREVER, mutate, seeds

    seed, ops = FOREVER
    data = mutate(seeds(tmp_path)[seed], ops)
    response = client.post("/v1/check", files={"file": ("forever.usdc", data, "application/octet-stream")},
                           data={"options": '{"timeout": 3}'})
    assert response.status_code in (422, 504), response.text[:300]
    _one_line_detail(response, response.status_code)
    _still_serving(client, tree)


def test_inputs_are_byte_identical_afterwards(tree: Tree, digests_before):
    assert input_digests(tree) == digests_before
