"""The diff's HTML report (``usd-xform diff --report FILE.html``) loaded in a real headless
Chromium with the network blocked: drawn, quiet, self-contained, hostile names kept text."""

from __future__ import annotations

import subprocess
import sys

from browser_harness import ink, png_pixels
from pxr import Usd, UsdGeom

HOSTILE = "Bad_x3C_script_x3E_"  # prim names cannot hold "<": the hostile string is the file name


def write(path, x: float, hostile_x: float) -> str:
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.Xform.Define(stage, "/World")
    UsdGeom.Xform.Define(stage, "/World/Parent").AddTranslateOp().Set((x, 0.0, 0.0))
    for i in range(3):
        UsdGeom.Xform.Define(stage, f"/World/Parent/C{i}").AddTranslateOp().Set((float(i), 1.0, 0.0))
    hostile = UsdGeom.Xform.Define(stage, f"/World/{HOSTILE}")
    hostile.AddRotateXYZOp().Set((0.0, hostile_x, 0.0))
    hostile.AddScaleOp().Set((1.0, 1.0, 1.0 + hostile_x / 100))
    stage.GetRootLayer().Save()
    return str(path)


def test_the_diff_report_renders_offline_without_errors(browser, tmp_path):
    old, new = write(tmp_path / "old.usda", 0.0, 0.0), write(tmp_path / "new <b>&.usda", 2.0, 30.0)
    page = tmp_path / "diff.html"
    done = subprocess.run([sys.executable, "-m", "usd_xform", "diff", old, new, "--report", str(page)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 1, done.stderr
    visit = browser.visit(page.as_uri())
    assert visit.blocked == [] and visit.requested == [page.as_uri()]
    assert visit.console_errors == [] and visit.page_errors == []
    for text in ("Summary", "Changes", "/World/Parent", "3 moved with it", "old world", "new world",
                 "rotation 30 deg", "new <b>&.usda"):
        assert text in visit.text, text
    inked, colours = ink(png_pixels(visit.screenshot))
    assert inked > 0.05 and colours > 50, (inked, colours)
