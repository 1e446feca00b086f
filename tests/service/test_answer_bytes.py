"""The service's check answers are the library's renderings, byte for byte, on a real server.

Every answer is compared with what the library renders for the same file, its paths
relabelled as the service names them (the upload's name, the path as sent): JSON
(``render_json`` inside the answer, and the answer as the response model dumped it
before reports were rendered in the worker), SARIF, text and HTML, for uploads, path
inputs and jobs.  A second server with a large upload limit shows that an upload is
streamed (the server's peak memory stays far below the upload's size) and that a
broken large upload is a 422 with a one-line message.
"""

from __future__ import annotations

import functools
import json
import os
import time
from pathlib import Path
from typing import Any

import pytest
from service_harness import start_server, stop_server
from usd_assets import upload, write_many, write_quaternion, write_sheared

from service.models import CheckResponse
from usd_xform.check import check_file
from usd_xform.check.matrices import finding_matrices
from usd_xform.check.rules import all_rules
from usd_xform.report import CheckReport, FileReport, render_json, render_sarif, render_text
from usd_xform.report.html import render_html

#: A directory name JSON must escape (a quote, a backslash) and that is not ASCII.
ODD_DIR = 'odd "dir" \\ ü'


def _relabelled(report: FileReport, replacements: dict[str, str]) -> FileReport:
    """``report`` with each key of ``replacements`` replaced in every string (longest first)."""
    order = sorted(replacements, key=len, reverse=True)

    def walk(value: Any) -> Any:
        if isinstance(value, str):
            for old in order:
                value = value.replace(old, replacements[old])
            return value
        if isinstance(value, dict):
            return {walk(k): walk(v) for k, v in value.items()}
        if isinstance(value, list):
            return [walk(v) for v in value]
        return value

    return FileReport.model_validate(walk(report.model_dump(mode="json")))


def _expected(path: Path, label: str, roots: list[Path]) -> CheckReport:
    """The library's report of ``path`` as the service names it: ``label`` for the file,
    other paths relative to their root."""
    replacements = {str(path): label, **{str(root) + os.sep: "" for root in roots}}
    return CheckReport.of([_relabelled(check_file(path), replacements)])


def _envelope(label: str, report: bytes, failed: bool) -> bytes:
    return b'{"file":%s,"report":%s,"output":null,"failed":%s}' % (
        json.dumps(label, ensure_ascii=False).encode(), report, b"true" if failed else b"false")


def _as_before(label: str, report: Any, failed: bool) -> bytes:
    """The answer as the service serialized it before rendering moved to the worker:
    the response model validated from the report's dict, dumped by pydantic."""
    return CheckResponse.model_validate({"file": label, "report": report, "output": None, "failed": failed}).model_dump_json().encode()


@pytest.fixture(scope="module")
def odd_asset(server) -> tuple[Path, str]:
    """A sheared stage under the asset roots in a directory whose name JSON escapes."""
    folder = server.roots / "assets" / ODD_DIR
    folder.mkdir(exist_ok=True)
    path = write_sheared(folder / "sheared.usda")
    return path, f"assets/{ODD_DIR}/sheared.usda"


def test_a_json_upload_answer_is_render_json_of_the_librarys_report(server, client, tmp_path):
    path = write_sheared(tmp_path / "sheared.usda")
    label = "Schräg rig ü.usda"
    response = client.post("/v1/check", files=upload(path, label))
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "application/json"
    expected = _expected(path, label, [tmp_path])
    assert expected.findings and response.json()["report"]["findings"][0]["file"] == label
    rendered = render_json(expected, indent=None).removesuffix("\n").encode()
    assert response.content == _envelope(label, rendered, True)
    assert response.content == _as_before(label, expected.model_dump(mode="json"), True)


def test_a_json_path_answer_relabels_escaped_paths(server, client, odd_asset):
    path, label = odd_asset
    response = client.post("/v1/check", json={"path": label})
    assert response.status_code == 200, response.text
    expected = _expected(path, label, [server.roots])
    assert any(f.layer == label for f in expected.findings)  # the layer's absolute path, relabelled
    assert str(server.roots) not in response.content.decode()
    rendered = render_json(expected, indent=None).removesuffix("\n").encode()
    assert response.content == _envelope(label, rendered, True)


def test_sarif_is_the_librarys_log(server, client, odd_asset, tmp_path):
    path, label = odd_asset
    by_path = client.post("/v1/check", json={"path": label, "format": "sarif"})
    assert by_path.status_code == 200, by_path.text
    log = json.loads(render_sarif(_expected(path, label, [server.roots]), all_rules()))
    assert by_path.content == _as_before(label, log, True)
    sent = write_quaternion(tmp_path / "spin.usda")
    uploaded = client.post("/v1/check", files=upload(sent), data={"options": '{"format": "sarif", "fail_on": "never"}'})
    assert uploaded.status_code == 200, uploaded.text
    log = json.loads(render_sarif(_expected(sent, sent.name, [tmp_path]), all_rules()))
    assert uploaded.content == _as_before(sent.name, log, False)


def test_text_is_the_clis_text_report(server, client, odd_asset, tmp_path):
    path, label = odd_asset
    response = client.post("/v1/check?format=text", json={"path": label})
    assert response.status_code == 200, response.text
    assert response.headers["content-type"].startswith("text/plain")
    assert response.headers["x-usd-xform-failed"] == "true"
    assert response.content == render_text(_expected(path, label, [server.roots])).encode()
    sent = write_sheared(tmp_path / "mine.usda")
    uploaded = client.post("/v1/check", params={"format": "text"}, files=upload(sent))
    assert uploaded.content == render_text(_expected(sent, sent.name, [tmp_path])).encode()


def test_html_is_the_clis_page(server, client, odd_asset, tmp_path):
    path, label = odd_asset
    response = client.post("/v1/check?format=html", json={"path": label})
    assert response.status_code == 200, response.text
    matrices = functools.partial(finding_matrices, files={label: str(path)})
    expected = render_html(_expected(path, label, [server.roots]), all_rules(), matrices=matrices)
    assert response.text == expected
    sent = write_sheared(tmp_path / "page.usda")
    uploaded = client.post("/v1/check", params={"format": "html"}, files=upload(sent))
    matrices = functools.partial(finding_matrices, files={sent.name: str(sent)})
    assert uploaded.text == render_html(_expected(sent, sent.name, [tmp_path]), all_rules(), matrices=matrices)


def test_pages_refuse_sarif_and_a_returned_layer(client, odd_asset):
    _, label = odd_asset
    for page in ("text", "html"):
        sarif = client.post(f"/v1/check?format={page}", json={"path": label, "format": "sarif"})
        assert sarif.status_code == 400 and "SARIF" in sarif.json()["detail"] and page in sarif.json()["detail"]
        fixing = client.post(f"/v1/check?format={page}", json={"path": label, "fix": "safe"})
        assert fixing.status_code == 400 and "output.path" in fixing.json()["detail"]
    unknown = client.post("/v1/check?format=yaml", json={"path": label})
    assert unknown.status_code == 422


def test_the_answer_says_where_its_time_went(client, tmp_path):
    response = client.post("/v1/check", files=upload(write_sheared(tmp_path / "t.usda")))
    parts = dict(entry.strip().split(";dur=") for entry in response.headers["server-timing"].split(","))
    assert list(parts) == ["upload", "vet", "check", "render", "worker", "handover", "respond"]
    seconds = {name: float(ms) / 1000 for name, ms in parts.items()}
    assert all(value >= 0 for value in seconds.values())
    assert seconds["worker"] >= seconds["vet"] + seconds["check"] + seconds["render"] - 1e-3


def _job_result(client, **send) -> Any:
    job = client.post("/v1/jobs", **send)
    assert job.status_code == 202, job.text
    location = job.headers["location"]
    deadline = time.monotonic() + 60
    while client.get(location).json()["state"] in ("queued", "running") and time.monotonic() < deadline:
        time.sleep(0.05)
    return client.get(f"{location}/result")


def test_a_job_answers_the_same_bytes(server, client, odd_asset, tmp_path):
    path = write_sheared(tmp_path / "job.usda")
    direct = client.post("/v1/check", files=upload(path))
    result = _job_result(client, data={"operation": "check"}, files=upload(path))
    assert result.status_code == 200, result.text
    assert result.content == direct.content
    _, label = odd_asset
    sarif = _job_result(client, json={"operation": "check", "path": label, "options": {"format": "sarif"}})
    assert sarif.content == client.post("/v1/check", json={"path": label, "format": "sarif"}).content


def test_a_directory_job_is_the_librarys_report_of_its_files(server, client, odd_asset):
    path, label = odd_asset
    folder = path.parent
    write_quaternion(folder / "spin.usda")
    result = _job_result(client, json={"operation": "check", "path": f"assets/{ODD_DIR}"})
    assert result.status_code == 200, result.text
    files = sorted(p for p in folder.iterdir() if p.suffix == ".usda")
    reports = [_relabelled(check_file(p), {str(p): f"assets/{ODD_DIR}/{p.name}", str(server.roots) + os.sep: ""})
               for p in files]
    rendered = render_json(CheckReport.of(reports), indent=None).removesuffix("\n").encode()
    assert result.content == _envelope(f"assets/{ODD_DIR}", rendered, True)


# -- a large upload ------------------------------------------------------------------------


def _peak_rss(pid: int) -> int:
    """VmHWM of ``pid`` in bytes: the most memory it has held so far."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024
    raise AssertionError("no VmHWM")


@pytest.fixture(scope="module")
def big_server(tmp_path_factory):
    base = tmp_path_factory.mktemp("big-service")
    (base / "staging").mkdir()
    env = {"USD_XFORM_WORKERS": "1", "USD_XFORM_TMP_DIR": str(base / "staging"), "USD_XFORM_STATE_DIR": str(base / "state"),
           "USD_XFORM_MAX_UPLOAD_BYTES": str(1 << 30)}
    env_clear = {name: "" for name in ("USD_XFORM_TOKENS", "USD_XFORM_ASSET_ROOTS")}
    url, process = start_server({**env_clear, **env}, base, base / "server.log")
    try:
        yield url, process, base
    finally:
        stop_server(process)


def test_a_large_upload_streams_to_disk(big_server, tmp_path):
    import httpx

    url, process, base = big_server
    size = 300 << 20
    block = b"not a layer " * ((1 << 20) // 12)  # no usda header: usd-core refuses it
    sent = 0

    def body():
        nonlocal sent
        while sent < size:
            sent += len(block)
            yield block

    with httpx.Client(base_url=url, timeout=120) as http:
        warm = http.post("/v1/check", files=upload(write_many(tmp_path / "warm.usda", 200)))
        assert warm.status_code == 200, warm.text
        before = _peak_rss(process.pid)
        boundary = "streamed-upload-boundary"
        head = (f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="huge.usda"\r\n'
                "Content-Type: application/octet-stream\r\n\r\n").encode()

        def form():
            yield head
            yield from body()
            yield f"\r\n--{boundary}--\r\n".encode()

        response = http.post("/v1/check", content=form(), headers={"Content-Type": f"multipart/form-data; boundary={boundary}"})
    assert sent >= size
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert detail.startswith("huge.usda: ") and "\n" not in detail and "Traceback" not in response.text
    grown = _peak_rss(process.pid) - before
    assert grown < 64 << 20, f"the server's peak memory grew by {grown >> 20} MiB during a {size >> 20} MiB upload"
    assert not any((base / "staging").iterdir())
