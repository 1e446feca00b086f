"""/v1/jobs on a real server with a real SQLite state dir: jobs that outlast the synchronous
timeout, restarts in the middle of a job, cancelling, tokens kept apart, limits, expiry.

The module's own server has a synchronous timeout of 1 s and one job at a time, so that a
check of 5,000 animated prims (a few seconds) times out synchronously and keeps a job
running while others wait in the queue.
"""

from __future__ import annotations

import base64
import hashlib
import json
import shutil
import subprocess
import threading
import time
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path

import httpx
import pytest
from pxr import Gf, Usd, UsdGeom
from service_harness import TOKENS, start_server, stop_server
from usd_assets import upload, worker_pids, write_clean, write_many, write_quaternion, write_referencing, write_sheared

from usd_xform.check import check_file, collect_files

RIG = Path(__file__).resolve().parents[4] / "usd_xform" / "examples" / "rig.usda"
REQUEST_TIMEOUT = 1.0
MAX_JOBS = 3
MAX_RESULT_BYTES = 200_000
TERMINAL = ("succeeded", "failed", "cancelled")


@dataclass
class JobServer:
    """A server of these tests; :meth:`restart` stops it (SIGTERM) and starts it again
    on the same state dir."""

    base: Path
    env: dict[str, str]
    url: str = ""
    process: subprocess.Popen | None = None
    starts: int = 0

    @property
    def roots(self) -> Path:
        return Path(self.env["USD_XFORM_ASSET_ROOTS"])

    @property
    def state(self) -> Path:
        return Path(self.env["USD_XFORM_STATE_DIR"])

    def start(self) -> None:
        self.starts += 1
        self.url, self.process = start_server(self.env, self.base, self.base / f"server-{self.starts}.log")

    def stop(self) -> None:
        stop_server(self.process)

    def restart(self) -> None:
        self.stop()
        self.start()

    def client(self, token: str | None = TOKENS[0]) -> httpx.Client:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        return httpx.Client(base_url=self.url, headers=headers, timeout=60.0)


def write_slow(path: Path) -> Path:
    """5,000 prims animated over 30 frames (a check takes seconds), one of them sheared (XF001)."""
    write_many(path, 5000, samples=30)
    stage = Usd.Stage.Open(str(path))
    UsdGeom.Xform.Define(stage, "/Root/Sheared").AddTransformOp().Set(
        Gf.Matrix4d(1, 0, 0, 0, 0.5, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1)
    )
    stage.GetRootLayer().Save()
    return path


@pytest.fixture(scope="module")
def jobs_server(tmp_path_factory) -> JobServer:
    base = tmp_path_factory.mktemp("jobs")
    roots, outside = base / "roots", base / "outside"
    for folder in (roots / "assets", roots / "library" / "nested", roots / "big", roots / "out", outside, base / "staging"):
        folder.mkdir(parents=True)
    slow = write_slow(roots / "assets" / "slow.usdc")
    for i in range(3):
        shutil.copy(slow, roots / "big" / f"slow{i}.usdc")
    write_sheared(roots / "assets" / "sheared.usda")
    write_clean(roots / "assets" / "clean.usda")
    write_many(roots / "assets" / "medium.usda", 2000)
    write_sheared(roots / "library" / "sheared.usda")
    write_quaternion(roots / "library" / "nested" / "spin.usda")
    write_clean(roots / "library" / "clean.usda")
    (roots / "library" / "broken.usda").write_text("#usda 1.0\n(\n  this is not usd\n")
    (outside / "secret.usda").write_text('#usda 1.0\n\ndef Xform "Secret"\n{\n}\n')
    write_referencing(roots / "library" / "escape.usda", "../../outside/secret.usda")
    env = {
        "USD_XFORM_ASSET_ROOTS": str(roots),
        "USD_XFORM_TOKENS": ",".join(TOKENS),
        "USD_XFORM_WORKERS": "2",
        "USD_XFORM_WORKER_MEMORY_MB": "3072",
        "USD_XFORM_REQUEST_TIMEOUT": str(REQUEST_TIMEOUT),
        "USD_XFORM_JOB_TIMEOUT": "90",
        "USD_XFORM_JOB_WORKERS": "1",
        "USD_XFORM_MAX_JOBS_PER_TOKEN": str(MAX_JOBS),
        "USD_XFORM_MAX_RESULT_BYTES": str(MAX_RESULT_BYTES),
        "USD_XFORM_STATE_DIR": str(base / "state"),
        "USD_XFORM_TMP_DIR": str(base / "staging"),
    }
    server = JobServer(base, env)
    server.start()
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture
def jobs(jobs_server):
    """A client of the first token; every job still unfinished afterwards is cancelled."""
    with jobs_server.client() as http:
        yield http
    for token in TOKENS:
        with jobs_server.client(token) as http:
            for job in http.get("/v1/jobs").json()["jobs"]:
                if job["state"] not in TERMINAL:
                    http.delete(f"/v1/jobs/{job['id']}")


def submit(http: httpx.Client, **body) -> dict:
    response = http.post("/v1/jobs", json=body)
    assert response.status_code == 202, response.text
    job = response.json()
    assert response.headers["location"] == f"/v1/jobs/{job['id']}" and job["state"] == "queued"
    return job


def wait(http: httpx.Client, job_id: str, until=TERMINAL, deadline: float = 60.0, **progress) -> dict:
    """Poll the job until its state is in ``until`` (and its progress has ``progress``)."""
    end = time.monotonic() + deadline
    while time.monotonic() < end:
        job = http.get(f"/v1/jobs/{job_id}").json()
        if job["state"] in until and all(job["progress"].get(k) == v for k, v in progress.items()):
            return job
        assert job["state"] not in TERMINAL or job["state"] in until, job
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} still {job['state']} ({job['progress']}) after {deadline} s")


def _codes(report: dict) -> set[tuple[str, str, str]]:
    return {(f["file"], f["prim"], f["code"]) for f in report["findings"]}


def _error(response: httpx.Response, status: int) -> str:
    assert response.status_code == status, response.text
    body = response.json()
    assert set(body) >= {"detail", "error"} and "Traceback" not in body["detail"]
    return body["detail"]


def test_a_job_outlasts_the_synchronous_timeout_and_succeeds(jobs_server, jobs):
    timed_out = jobs.post("/v1/check", json={"path": "assets/slow.usdc"})
    assert "timeout" in _error(timed_out, 504)
    job = submit(jobs, operation="check", path="assets/slow.usdc", options={"fail_on": "never"})
    done = wait(jobs, job["id"])
    assert done["state"] == "succeeded" and done["progress"] == {"done": 1, "total": 1, "unit": "files"}
    created, started, finished = (datetime.fromisoformat(done[k]) for k in ("created", "started", "finished"))
    assert created <= started and (finished - started).total_seconds() > REQUEST_TIMEOUT  # it ran past the timeout
    assert done["result"] == f"/v1/jobs/{job['id']}/result" and done["error"] is None
    result = jobs.get(done["result"])
    assert result.status_code == 200, result.text
    body = result.json()
    expected = check_file(jobs_server.roots / "assets" / "slow.usdc")
    assert body["file"] == "assets/slow.usdc" and body["failed"] is False and body["output"] is None
    assert _codes(body["report"]) == {("assets/slow.usdc", f.prim, f.code) for f in expected.findings}
    assert ("assets/slow.usdc", "/Root/Sheared", "XF001") in _codes(body["report"])
    assert body["report"]["summary"]["files"] == 1 and str(jobs_server.base) not in result.text


def test_a_restart_in_the_middle_loses_nothing(jobs_server, jobs, tmp_path):
    finished = submit(jobs, operation="check", path="assets/sheared.usda")
    assert wait(jobs, finished["id"])["state"] == "succeeded"
    before = jobs.get(f"/v1/jobs/{finished['id']}/result").json()
    running = submit(jobs, operation="check", path="assets/slow.usdc")
    response = jobs.post("/v1/jobs", files=upload(write_quaternion(tmp_path / "spin.usda")),
                         data={"operation": "check", "options": json.dumps({"fix": "safe"})})
    assert response.status_code == 202, response.text
    queued = response.json()
    wait(jobs, running["id"], until=("running",))
    assert jobs.get(f"/v1/jobs/{queued['id']}").json()["state"] == "queued"
    assert (jobs_server.state / "jobs" / queued["id"] / "in" / "spin.usda").is_file()  # kept until it has run

    jobs_server.restart()  # SIGTERM mid-job, then the same state dir again
    with jobs_server.client() as http:
        assert http.get(f"/v1/jobs/{finished['id']}/result").json() == before
        rerun = wait(http, running["id"])
        assert rerun["state"] == "succeeded" and rerun["attempts"] == 2, rerun
        report = http.get(f"/v1/jobs/{running['id']}/result").json()["report"]
        assert ("assets/slow.usdc", "/Root/Sheared", "XF001") in _codes(report)
        ran = wait(http, queued["id"])
        assert ran["state"] == "succeeded" and ran["attempts"] == 1, ran
        fixed = http.get(f"/v1/jobs/{queued['id']}/result").json()
        layer = base64.b64decode(fixed["output"]["content_base64"])
        assert fixed["output"]["filename"] == "spin.fixed.usda" and hashlib.sha256(layer).hexdigest() == fixed["output"]["sha256"]
        assert fixed["report"]["summary"]["fixed"] == 1
        assert not (jobs_server.state / "jobs" / queued["id"] / "in").exists()  # the upload went once the job ended


def test_cancel_a_running_and_a_queued_job(jobs_server, jobs):
    running = submit(jobs, operation="check", path="big")
    queued = submit(jobs, operation="check", path="assets/clean.usda")
    job = wait(jobs, running["id"], until=("running",), done=1)
    assert job["progress"] == {"done": 1, "total": 3, "unit": "files"}  # progress in files
    assert "1 of 3 files" in _error(jobs.get(f"/v1/jobs/{running['id']}/result"), 409)
    restarts = jobs.get("/readyz").json()["restarts"].get("cancel", 0)
    workers = set(worker_pids(jobs_server.process.pid))

    cancelled = jobs.delete(f"/v1/jobs/{queued['id']}")
    assert cancelled.status_code == 200 and cancelled.json()["state"] == "cancelled" and cancelled.json()["started"] is None
    stopped = jobs.delete(f"/v1/jobs/{running['id']}")
    assert stopped.status_code == 200 and stopped.json()["state"] == "cancelled", stopped.text
    assert jobs.get("/readyz").json()["restarts"]["cancel"] == restarts + 1  # its worker was stopped
    assert len(workers - set(worker_pids(jobs_server.process.pid))) == 1
    for job in (running, queued):
        assert "cancelled" in _error(jobs.get(f"/v1/jobs/{job['id']}/result"), 409)
        assert not (jobs_server.state / "jobs" / job["id"]).exists()
    time.sleep(0.5)
    assert jobs.get(f"/v1/jobs/{queued['id']}").json()["started"] is None  # never ran
    assert jobs.delete(f"/v1/jobs/{running['id']}").status_code == 204  # a finished job: removed
    assert jobs.get(f"/v1/jobs/{running['id']}").status_code == 404


def test_another_token_cannot_see_a_job(jobs_server, jobs):
    job = submit(jobs, operation="check", path="assets/sheared.usda")
    wait(jobs, job["id"])
    with jobs_server.client(TOKENS[1]) as other:
        for response in (other.get(f"/v1/jobs/{job['id']}"), other.get(f"/v1/jobs/{job['id']}/result"),
                         other.delete(f"/v1/jobs/{job['id']}")):
            assert "no such job" in _error(response, 404)
        assert job["id"] not in {j["id"] for j in other.get("/v1/jobs").json()["jobs"]}
    with jobs_server.client(None) as anonymous:
        assert anonymous.get("/v1/jobs").status_code == 401 and anonymous.get(f"/v1/jobs/{job['id']}").status_code == 401
    assert job["id"] in {j["id"] for j in jobs.get("/v1/jobs").json()["jobs"]}
    assert jobs.get(f"/v1/jobs/{job['id']}/result").status_code == 200


def test_too_many_unfinished_jobs_per_token_get_429(jobs_server, jobs):
    for _ in range(MAX_JOBS):
        submit(jobs, operation="check", path="big")
    refused = jobs.post("/v1/jobs", json={"operation": "check", "path": "assets/clean.usda"})
    assert "USD_XFORM_MAX_JOBS_PER_TOKEN" in _error(refused, 429) and refused.headers["retry-after"]
    with jobs_server.client(TOKENS[1]) as other:  # the limit is the token's
        job = submit(other, operation="check", path="assets/clean.usda")
        assert other.delete(f"/v1/jobs/{job['id']}").status_code == 200


def test_a_directory_check_reports_every_file_with_progress(jobs_server, jobs):
    job = submit(jobs, operation="check", path="library", options={"fail_on": "warning"})
    done = wait(jobs, job["id"])
    assert done["state"] == "succeeded" and done["progress"] == {"done": 5, "total": 5, "unit": "files"}, done
    body = jobs.get(f"/v1/jobs/{job['id']}/result").json()
    summary = body["report"]["summary"]
    assert body["file"] == "library" and body["failed"] is True and summary["files"] == 5
    errors = {e["file"]: e["message"] for e in summary["errors"]}
    assert set(errors) == {"library/broken.usda", "library/escape.usda"}, errors
    assert "outside the allowed roots" in errors["library/escape.usda"] and "Secret" not in json.dumps(body)
    expected = {
        (f"library/{name}", f.prim, f.code)
        for name in ("clean.usda", "nested/spin.usda", "sheared.usda")
        for f in check_file(jobs_server.roots / "library" / name).findings
    }
    assert _codes(body["report"]) == expected and ("library/nested/spin.usda", "/World/Spin", "XF006") in expected
    order = [f"library/{Path(f).relative_to(jobs_server.roots / 'library')}" for f in collect_files([jobs_server.roots / "library"])]
    assert [f["file"] for f in body["report"]["findings"]] == sorted((f["file"] for f in body["report"]["findings"]), key=order.index)
    assert str(jobs_server.base) not in json.dumps(body)


def test_a_directory_check_answers_sarif_too(jobs):
    job = submit(jobs, operation="check", path="library", options={"format": "sarif", "select": ["XF006"]})
    assert wait(jobs, job["id"])["state"] == "succeeded"
    (sarif_run,) = jobs.get(f"/v1/jobs/{job['id']}/result").json()["report"]["runs"]
    located = {(r["ruleId"], r["locations"][0]["physicalLocation"]["artifactLocation"]["uri"]) for r in sarif_run["results"]}
    assert located == {("XF006", "library/nested/spin.usda")}


def test_uploads_and_paths_give_the_synchronous_answers(jobs_server, jobs):
    form = {"operation": "mirror", "options": json.dumps({"plane": "yz", "mode": "behavior"})}
    response = jobs.post("/v1/jobs", files=upload(RIG), data=form)
    assert response.status_code == 202, response.text
    job = wait(jobs, response.json()["id"])
    assert job["state"] == "succeeded" and job["file"] == "rig.usda", job
    synchronous = jobs.post("/v1/mirror", files=upload(RIG), data={"options": form["options"]}).json()
    answer = jobs.get(f"/v1/jobs/{job['id']}/result").json()
    assert answer == synchronous and answer["output"]["content_base64"]
    download = jobs.get(f"/v1/jobs/{job['id']}/result", params={"download": "true"})
    assert download.status_code == 200 and download.content == base64.b64decode(answer["output"]["content_base64"])
    assert download.headers["content-disposition"] == 'attachment; filename="rig.mirrored.usda"'
    assert jobs.get(f"/v1/jobs/{job['id']}/result").json() == answer  # served again, as often as asked

    target = {"prim": "/World/Sheared", "world": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 3, 0, 1]]}
    written = submit(jobs, operation="rewrite", path="assets/sheared.usda",
                     options={"targets": [target], "output": {"path": "out/placed.usda"}})
    answer = jobs.get(f"/v1/jobs/{wait(jobs, written['id'])['id']}/result").json()
    assert answer["output"]["path"] == "out/placed.usda" and answer["output"]["content_base64"] is None
    placed = Usd.Stage.Open(str(jobs_server.roots / "out" / "placed.usda"))
    world = UsdGeom.Xformable(placed.GetPrimAtPath("/World/Sheared")).ComputeLocalToWorldTransform(Usd.TimeCode.Default())
    assert Gf.IsClose(world.ExtractTranslation(), Gf.Vec3d(0, 3, 0), 1e-9)
    assert "output.path" in _error(jobs.get(f"/v1/jobs/{written['id']}/result", params={"download": "true"}), 400)

    listed = [j["id"] for j in jobs.get("/v1/jobs").json()["jobs"]]
    assert listed.index(written["id"]) < listed.index(job["id"])  # newest first


def test_a_result_over_the_size_limit_fails_the_job_with_413(jobs):
    job = submit(jobs, operation="decompose", path="assets/medium.usda")
    failed = wait(jobs, job["id"])
    assert failed["state"] == "failed" and failed["error"]["status"] == 413 and failed["error"]["error"] == "ResultTooLarge"
    assert "USD_XFORM_MAX_RESULT_BYTES" in _error(jobs.get(f"/v1/jobs/{job['id']}/result"), 413)
    small = submit(jobs, operation="decompose", path="assets/medium.usda", options={"prims": ["/Root/P7"]})
    assert wait(jobs, small["id"])["state"] == "succeeded"
    (record,) = jobs.get(f"/v1/jobs/{small['id']}/result").json()["report"]
    assert record["prim"] == "/Root/P7"


@pytest.mark.parametrize(
    ("request_args", "status", "message"),
    [
        ({"json": {"operation": "validate", "path": "assets/clean.usda"}}, 422, "operation"),
        ({"json": {"path": "assets/clean.usda"}}, 422, "operation: Field required"),
        ({"json": {"operation": "check", "path": "assets/clean.usda", "options": {"bogus": 1}}}, 422, "options: bogus: Extra inputs"),
        ({"json": {"operation": "rewrite", "path": "assets/clean.usda"}}, 422, "options: targets: Field required"),
        ({"json": {"operation": "check", "path": "../outside/secret.usda"}}, 403, "leaves the asset root"),
        ({"json": {"operation": "check", "path": "assets/missing.usda"}}, 404, "no such file or directory"),
        ({"json": {"operation": "mirror", "path": "library"}}, 400, "only a check job takes a directory"),
        ({"json": {"operation": "check", "path": "library", "options": {"fix": "safe"}}}, 400, "does not fix"),
        ({"files": {"options": (None, "{}")}, "data": {"operation": "check"}}, 422, "no 'file' field"),
        ({"files": {"file": ("a.usda", b"#usda 1.0\n")}}, 422, "no 'operation' field"),
        ({"files": {"file": ("a.usda", b"#usda 1.0\n")}, "data": {"operation": "fix"}}, 422, "unknown operation 'fix'"),
        ({"files": {"file": ("a.txt", b"x")}, "data": {"operation": "check"}}, 415, "not a USD file"),
        ({"content": b"path=x", "headers": {"content-type": "text/plain"}}, 415, "multipart/form-data"),
    ],
)
def test_bad_requests_get_a_clear_4xx(jobs_server, jobs, request_args, status, message):
    before = {p.name for p in (jobs_server.state / "jobs").iterdir()}
    assert message in _error(jobs.post("/v1/jobs", **request_args), status)
    assert {p.name for p in (jobs_server.state / "jobs").iterdir()} <= before  # nothing queued, nothing left behind


def test_an_unknown_rule_fails_the_job_with_its_reason(jobs):
    job = submit(jobs, operation="check", path="library", options={"select": ["no-such-rule"]})
    failed = wait(jobs, job["id"])
    assert failed["state"] == "failed" and failed["error"]["status"] == 422 and "no-such-rule" in failed["error"]["detail"]
    assert "no-such-rule" in _error(jobs.get(f"/v1/jobs/{job['id']}/result"), 422)


def test_concurrent_requests_share_the_database(jobs_server, jobs):
    job = submit(jobs, operation="check", path="assets/clean.usda")
    statuses: list[int] = []

    def hammer(token: str) -> None:
        with jobs_server.client(token) as http:
            for _ in range(15):
                statuses.append(http.get(f"/v1/jobs/{job['id']}").status_code)
                statuses.append(http.get("/v1/jobs").status_code)

    threads = [threading.Thread(target=hammer, args=(TOKENS[i % 2],)) for i in range(6)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert sorted(set(statuses)) == [200, 404] and statuses.count(404) == 45  # the other token's GETs
    assert wait(jobs, job["id"])["state"] == "succeeded"


def test_finished_jobs_expire_after_the_ttl(jobs_server, tmp_path):
    """A server of its own (one worker) whose jobs are kept 1 s."""
    env = {**jobs_server.env, "USD_XFORM_JOB_TTL": "1", "USD_XFORM_WORKERS": "1", "USD_XFORM_STATE_DIR": str(tmp_path / "state")}
    server = JobServer(tmp_path, env)
    server.start()
    try:
        with server.client() as http:
            job = submit(http, operation="check", path="assets/clean.usda")
            done = wait(http, job["id"])
            assert done["state"] == "succeeded" and (server.state / "jobs" / job["id"] / "result.json").is_file()
            assert datetime.fromisoformat(done["expires"]) == datetime.fromisoformat(done["finished"]) + timedelta(seconds=1)
            time.sleep(1.2)
            assert "no such job" in _error(http.get(f"/v1/jobs/{job['id']}/result"), 404)
            assert http.get("/v1/jobs").json() == {"jobs": []}
            end = time.monotonic() + 10
            while (server.state / "jobs" / job["id"]).exists() and time.monotonic() < end:
                time.sleep(0.1)
            assert not (server.state / "jobs" / job["id"]).exists()  # the sweeper removed its files
    finally:
        server.stop()
