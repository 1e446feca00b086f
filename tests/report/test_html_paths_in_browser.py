"""The check's HTML report on real paths, in a real headless Chromium at 1280 px: files
checked by absolute path under long folder names (the matrix problems and a layered
shot with missing and MaterialX layers) give a page that does not scroll sideways,
whose table columns are never narrower than their words, whose paths are shown
relative to the files' common folder with the full path on hover, and whose summary
counts read as a list."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.check.test_layer_causes import CHARACTERS, write_shot
from tests.report.html_stages import write_problems

#: Folders as deep and long as a studio's publish tree.
DEEP = ("studio_projects_mount", "the_long_running_feature_production", "sequence_0100_the_opening_chase",
        "shot_0040_layout_animation_and_fx_publish", "version_0012_approved_for_lighting")


@pytest.fixture(scope="module")
def page(tmp_path_factory) -> tuple[Path, Path, list[Path]]:
    base = tmp_path_factory.mktemp("paths").joinpath(*DEEP)
    files = [write_problems(base / "character_hero_rig_with_every_matrix_problem_v012.usda"),
             write_shot(base / "layered_shot_with_missing_and_materialx_layers")]
    report = base.parent / "report.html"
    result = subprocess.run([sys.executable, "-m", "usd_xform", "check", *map(str, files), "--report", str(report)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 1 and result.stdout == "", result.stderr
    assert all(f.is_absolute() for f in files)
    return report, base, files


#: Per table cell of the page, the words (runs without a space or a slash) that a line
#: break splits, and the page's widths.
_LAYOUT = """() => {
  const split = [];
  for (const cell of document.querySelectorAll('td, th')) {
    const walker = document.createTreeWalker(cell, NodeFilter.SHOW_TEXT);
    for (let node = walker.nextNode(); node; node = walker.nextNode()) {
      for (const m of node.textContent.matchAll(/[^\\s\\/]+\\/?/g)) {
        const range = document.createRange();
        range.setStart(node, m.index);
        range.setEnd(node, m.index + m[0].length);
        const lines = new Set([...range.getClientRects()].map(r => Math.round(r.top)));
        if (lines.size > 1) split.push(m[0]);
      }
    }
  }
  const paths = [...document.querySelectorAll('span.path')].map(s => [s.textContent, s.title]);
  return {split, paths, scroll: document.documentElement.scrollWidth, client: document.documentElement.clientWidth,
          cells: document.querySelectorAll('td').length};
}"""


def _layout(browser, report: Path) -> dict:
    page = browser.context.new_page()
    try:
        page.goto(report.as_uri(), wait_until="load")
        return page.evaluate(_LAYOUT)
    finally:
        page.close()


def test_the_page_fits_1280_px_and_splits_no_word(browser, page):
    report, _, _ = page
    visit = browser.visit(report.as_uri())
    assert visit.console_errors == [] and visit.page_errors == [] and visit.blocked == []
    layout = _layout(browser, report)
    assert layout["client"] == 1280 and layout["scroll"] <= layout["client"], layout["scroll"]
    assert layout["cells"] > 100
    assert layout["split"] == []


def test_paths_are_relative_to_the_common_folder_with_the_full_path_on_hover(browser, page):
    report, base, files = page
    layout = _layout(browser, report)
    shown = dict(layout["paths"])
    assert shown, "no path was shortened"
    for text, title in layout["paths"]:
        assert title == str(base / text), (text, title)  # the hover is the full path of what is shown
    shot = files[1]
    assert shown[str(shot.relative_to(base))] == str(shot)
    assert shown[files[0].name] == str(files[0])
    assert shown["layered_shot_with_missing_and_materialx_layers/looks/wood.mtlx"].endswith("looks/wood.mtlx")
    text = browser.visit(report.as_uri()).text
    assert str(base) in text  # said once, in the summary and the header
    assert text.count(str(base)) <= 3, text.count(str(base))


def test_the_summary_counts_read_as_a_list(browser, page):
    report, _, _ = page
    text = browser.visit(report.as_uri()).text
    html = report.read_text()
    assert "{prims:" not in text and "time_samples" not in text
    assert "<ul class='counts'><li>" in html
    assert "prims</li><li>2 joints</li><li>0 instances</li>" in html


def test_the_layer_findings_read_on_how_many_prims(browser, page):
    report, _, _ = page
    text = browser.visit(report.as_uri()).text
    assert "XF024 unavailable-file-format" in text and "XF019 unresolved-layer" in text
    assert f"prims: {CHARACTERS}" in text and "no file-format plugin for .mtlx" in text
