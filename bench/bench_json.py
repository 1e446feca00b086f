"""Benchmark: the JSON report's writer (``report/_jsontext.py``: templates filled from
the findings' columns) next to an orjson dump of the same report.

Checks ``bench_read.py``'s flood stage of ``--count`` Xforms (about one
``sheared-world`` finding per prim) once, then times, in this process and alternated
(CPU seconds, the median of ``--repeat``): ``render_json`` (what ``check --format json``
writes) and ``orjson.dumps(..., OPT_INDENT_2)`` of the report as rows (a dict per
finding made from the columns, the report's other fields from its pydantic dump),
and says whether the two texts are the same bytes.  orjson is not a dependency of
usd-xform (``pip install orjson`` to run the comparison); without it only
``render_json`` is timed.

    python bench/bench_json.py [--count 100000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_read import build  # noqa: E402


def orjson_text(report) -> str:
    """The report as orjson writes it from rows (indent 2, as ``render_json``)."""
    import numpy as np
    import orjson

    from usd_xform.report.columns import Findings

    def rows(batch) -> list[dict]:
        n = len(batch)
        absent = [None] * n
        times = absent if np.isnan(batch.time).all() else [None if t != t else t for t in batch.time.tolist()]
        joint, attr, layer = (absent if c is None else c for c in (batch.joint, batch.attr, batch.layer))
        instance = absent if batch.instance is None else batch.instances()
        data, messages = list(batch.data.items()), batch.messages
        return [{"file": batch.file, "prim": batch.prim[i], "rule": batch.rule, "code": batch.code,
                 "severity": batch.severity.value, "time": times[i], "message": messages[i],
                 "data": {key: values[i] for key, values in data}, "joint": joint[i], "attr": attr[i],
                 "layer": layer[i], "instance": instance[i]} for i in range(n)]

    rest = json.loads(report.model_dump_json(exclude={"findings"}))
    items = Findings.of(report.findings).in_order(rows)
    return orjson.dumps({"findings": items, **rest}, option=orjson.OPT_INDENT_2).decode() + "\n"


def cpu_seconds(render, report) -> tuple[float, str]:
    start = time.process_time()
    text = render(report)
    return time.process_time() - start, text


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=100_000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()

    from usd_xform.check import check_file
    from usd_xform.report import CheckReport, render_json

    try:
        import orjson  # noqa: F401
        writers = {"render_json": render_json, "orjson": orjson_text}
    except ImportError:
        writers = {"render_json": render_json}
    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / "flood.usdc")
        build(path, args.count)
        report = CheckReport.of([check_file(path, jobs=1)])
    seconds: dict[str, list[float]] = {name: [] for name in writers}
    texts = {}
    for _ in range(args.repeat):
        for name, render in writers.items():
            spent, texts[name] = cpu_seconds(render, report)
            seconds[name].append(spent)
    size = len(texts["render_json"].encode()) / 1e6
    print(f"{len(report.findings)} findings, {size:.1f} MB of JSON; CPU seconds, median of {args.repeat}:")
    base = statistics.median(seconds["render_json"])
    for name, runs in seconds.items():
        print(f"  {name:<12} {statistics.median(runs):.3f} s = {statistics.median(runs) / base:.2f}x render_json")
    if "orjson" in texts:
        print(f"  same bytes: {texts['orjson'] == texts['render_json']}")
    else:
        print("  (orjson is not installed: pip install orjson to compare)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
