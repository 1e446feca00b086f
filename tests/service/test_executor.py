"""The local executor with a real worker pool: a one-file job's report is written by the
worker where the runner keeps it, and is the report the synchronous endpoint renders."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

from usd_assets import write_sheared

from service.answers import JSONFile, RawJSON
from service.executor import JobSpec, LocalExecutor
from service.models import CheckOptions
from service.workers import WorkerPool


async def _progress(done: int, total: int | None) -> None:
    return None


def test_a_local_job_writes_its_report_to_the_file_given(tmp_path):
    scene = write_sheared(tmp_path / "scene.usda")
    args = {"input_path": str(scene), "label": "scene.usda", "roots": [str(tmp_path)],
            "options": CheckOptions().model_dump(mode="json")}
    spec = JobSpec("check", args, timeout=60.0)
    report_file = tmp_path / ".report.json.part"

    async def body() -> tuple[dict, dict, dict]:
        pool = WorkerPool(1, timeout=60.0, preload=("service.jobs",))
        await pool.start()
        try:
            executor = LocalExecutor(pool, 1)
            kept = await executor.run(spec, _progress, str(report_file))
            inline = await executor.run(spec, _progress)
            synchronous = await pool.run("service.jobs:check", **args, report_file=str(tmp_path / "sync.json"))
            return kept, inline, synchronous
        finally:
            await pool.close()

    kept, inline, synchronous = asyncio.run(body())
    assert kept["report"] == JSONFile(str(report_file)) and isinstance(inline["report"], RawJSON)
    report = json.loads(report_file.read_bytes())
    assert report == json.loads(inline["report"].data) == json.loads(Path(synchronous["report"].path).read_bytes())
    assert [f["rule"] for f in report["findings"]] == ["sheared-local"]
