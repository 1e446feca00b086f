"""Benchmark: the HTML check report of a stage with ~100k findings, next to the JSON one.

Builds a stage whose root has a non-uniform scale over ``--count`` rotated children
(every child's world is sheared: one ``sheared-world`` finding each, plus their
``xform-common-api-incompatible`` infos), checks it once, then times in this process:

(a) ``json``: ``render_json`` of the report (the baseline)
(b) ``html``: ``render_html`` with the matrices of the drawn findings read back from
              the stage (``finding_matrices``)

and prints the findings, each time, the page sizes, and the ratio (b)/(a).

    python bench/bench_html.py                # 100k children
    python bench/bench_html.py --count 10000
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path


def build(path: Path, count: int) -> None:
    from pxr import Gf, Sdf, Usd, UsdGeom

    stage = Usd.Stage.CreateNew(str(path))
    root = UsdGeom.Xform.Define(stage, "/Root")
    root.AddScaleOp().Set(Gf.Vec3f(1, 2, 3))
    layer = stage.GetRootLayer()
    with Sdf.ChangeBlock():
        for i in range(count):
            spec = Sdf.CreatePrimInLayer(layer, f"/Root/G{i % 100}/C{i}")
            spec.specifier = Sdf.SpecifierDef
            spec.typeName = "Xform"
            attr = Sdf.AttributeSpec(spec, "xformOp:rotateZ", Sdf.ValueTypeNames.Float)
            attr.default = float(i % 89 + 1)
            order = Sdf.AttributeSpec(spec, "xformOpOrder", Sdf.ValueTypeNames.TokenArray, variability=Sdf.VariabilityUniform)
            order.default = ["xformOp:rotateZ"]
        for g in range(100):
            Sdf.CreatePrimInLayer(layer, f"/Root/G{g}").specifier = Sdf.SpecifierDef
            layer.GetPrimAtPath(f"/Root/G{g}").typeName = "Xform"
    layer.Save()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, default=100_000)
    args = parser.parse_args()
    from usd_xform.check import check_file
    from usd_xform.check.matrices import finding_matrices
    from usd_xform.check.rules import all_rules
    from usd_xform.report import CheckReport, render_json
    from usd_xform.report.html import render_html

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "sheared.usdc"
        build(path, args.count)
        report = CheckReport.of([check_file(path)])
        print(f"findings: {report.summary.findings} ({report.summary.by_rule})")
        start = time.perf_counter()
        as_json = render_json(report)
        json_s = time.perf_counter() - start
        start = time.perf_counter()
        page = render_html(report, all_rules(), matrices=finding_matrices)
        html_s = time.perf_counter() - start
    print(f"{'phase':<6} {'seconds':>8} {'MB':>8}")
    print(f"{'json':<6} {json_s:>8.2f} {len(as_json.encode()) / 1e6:>8.2f}")
    print(f"{'html':<6} {html_s:>8.2f} {len(page.encode()) / 1e6:>8.2f}")
    frames, rows = page.count('class="frame"'), page.count('<tr>')
    print(f"drawn frames: {frames}, table rows: {rows}")
    print(f"ratio html/json: time {html_s / json_s:.2f}x, size {len(page) / len(as_json):.2f}x")


if __name__ == "__main__":
    main()
