"""The service's jobs on a Dask cluster (``USD_XFORM_SCHEDULER``): a real LocalCluster of
process workers and a real server; the answers are those of the library, the work is done
by the cluster's workers (their task keys), and a cancelled job never finishes."""

from __future__ import annotations

import json
import time

import httpx
import pytest
from pxr import Usd
from service_harness import TOKENS, start_server, stop_server
from usd_assets import write_clean, write_many, write_quaternion, write_sheared

from usd_xform.check import check_file
from usd_xform.decompose import decompose_stage

distributed = pytest.importorskip("distributed")

TERMINAL = ("succeeded", "failed", "cancelled")


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=True, dashboard_address=None,
                                  scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}, silence_logs=50) as local:
        yield local


@pytest.fixture(scope="module")
def server(cluster, tmp_path_factory):
    base = tmp_path_factory.mktemp("cluster-jobs")
    roots = base / "roots"
    (roots / "library" / "nested").mkdir(parents=True)
    write_sheared(roots / "library" / "sheared.usda")
    write_clean(roots / "library" / "clean.usda")
    write_quaternion(roots / "library" / "nested" / "spin.usda")
    write_many(roots / "slow.usdc", 20_000, samples=30)
    env = {
        "USD_XFORM_ASSET_ROOTS": str(roots),
        "USD_XFORM_TOKENS": ",".join(TOKENS),
        "USD_XFORM_SCHEDULER": cluster.scheduler_address,
        "USD_XFORM_STATE_DIR": str(base / "state"),
        "USD_XFORM_TMP_DIR": str(base),
    }
    url, process = start_server(env, base, base / "server.log")
    try:
        with httpx.Client(base_url=url, headers={"Authorization": f"Bearer {TOKENS[0]}"}, timeout=60.0) as http:
            yield http, roots
    finally:
        stop_server(process)


def _wait(http: httpx.Client, job_id: str, deadline: float = 120.0, until=TERMINAL) -> dict:
    end = time.monotonic() + deadline
    while time.monotonic() < end:
        job = http.get(f"/v1/jobs/{job_id}").json()
        if job["state"] in until:
            return job
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} still {job['state']} after {deadline} s")


def _submit(http: httpx.Client, **body) -> str:
    response = http.post("/v1/jobs", json=body)
    assert response.status_code == 202, response.text
    return response.json()["id"]


def _cluster_keys(cluster) -> list[str]:
    """The task keys the scheduler has seen (its task-prefix names)."""
    with distributed.Client(cluster.scheduler_address, set_as_default=False) as client:
        return client.run_on_scheduler(lambda dask_scheduler: sorted(dask_scheduler.task_prefixes))


def test_a_check_job_runs_on_the_cluster_with_the_library_findings(server, cluster):
    http, roots = server
    job = _wait(http, _submit(http, operation="check", path="library/sheared.usda"))
    assert job["state"] == "succeeded", job
    report = http.get(f"/v1/jobs/{job['id']}/result").json()["report"]
    expected = check_file(roots / "library" / "sheared.usda")
    assert [(f["prim"], f["code"]) for f in report["findings"]] == [(f.prim, f.code) for f in expected.findings]
    assert report["findings"] and report["findings"][0]["file"] == "library/sheared.usda"
    assert any(key.startswith("usd-xform-job") for key in _cluster_keys(cluster))


def test_a_directory_job_spreads_its_files_over_the_cluster(server):
    http, roots = server
    job = _wait(http, _submit(http, operation="check", path="library"))
    assert job["state"] == "succeeded", job
    assert job["progress"]["done"] == job["progress"]["total"] == 3
    report = http.get(f"/v1/jobs/{job['id']}/result").json()["report"]
    assert {f["file"] for f in report["findings"]} == {"library/sheared.usda", "library/nested/spin.usda"}


def test_a_decompose_job_answers_as_the_library(server):
    http, roots = server
    job = _wait(http, _submit(http, operation="decompose", path="library/clean.usda"))
    assert job["state"] == "succeeded", job
    records = http.get(f"/v1/jobs/{job['id']}/result").json()["report"]
    expected = decompose_stage(Usd.Stage.Open(str(roots / "library" / "clean.usda")))
    assert json.loads(json.dumps(expected)) == records


def test_a_running_job_on_the_cluster_is_cancelled(server):
    http, roots = server
    job_id = _submit(http, operation="check", path="slow.usdc")
    _wait(http, job_id, until=("running",) + TERMINAL)
    assert http.delete(f"/v1/jobs/{job_id}").status_code == 200
    job = _wait(http, job_id)
    assert job["state"] == "cancelled"
    assert http.get(f"/v1/jobs/{job_id}/result").status_code == 409
