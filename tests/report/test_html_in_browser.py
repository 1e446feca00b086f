"""Each HTML report kind loaded in a real headless Chromium with the network blocked:
drawn (the screenshot is not blank), quiet (no console error), self-contained (no
request left this machine, none was even attempted)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from browser_harness import ink, png_pixels

from tests.report.html_stages import HOSTILE_FILE, write_problems, write_rig, write_targets

CLI = [sys.executable, "-m", "usd_xform"]


def _run(*args) -> None:
    result = subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True)
    assert result.returncode in (0, 1), result.stderr


@pytest.fixture(scope="module")
def reports(tmp_path_factory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("browser")
    problems = write_problems(base / HOSTILE_FILE)
    rig = write_rig(base / "rig.usda")
    _run("check", problems, "--report", base / "check.html")
    _run("mirror", rig, "-o", base / "rig.mirrored.usda", "--report", base / "mirror.html")
    _run("rewrite", problems, "--targets", write_targets(base / "t.json"), "-o", base / "placed.usda",
         "--report", base / "rewrite.html")
    return {kind: base / f"{kind}.html" for kind in ("check", "mirror", "rewrite")}


#: Text each page must show once rendered.
EXPECTED = {
    "check": ("Summary", "XF001 sheared-local", "inherited from /World", "orthonormalized"),
    "mirror": ("Pairs and plane", "along X", "Hips/LeftLeg"),
    "rewrite": ("Targets", "/Sheared", "new local"),
}


@pytest.mark.parametrize("kind", sorted(EXPECTED))
def test_each_report_renders_offline_without_errors(browser, reports, kind):
    visit = browser.visit(reports[kind].as_uri())
    assert visit.blocked == [] and visit.requested == [reports[kind].as_uri()]
    assert visit.console_errors == [] and visit.page_errors == []
    for text in EXPECTED[kind]:
        assert text in visit.text
    pixels = png_pixels(visit.screenshot)
    assert pixels.shape[:2] == (900, 1280)
    inked, colours = ink(pixels)
    assert inked > 0.05 and colours > 50, (inked, colours)


def test_the_hostile_strings_stay_text_in_the_browser(browser, reports):
    visit = browser.visit(reports["check"].as_uri())
    assert "xformOp:bogus<script>alert('token')</script>&amp;\"q\"" in visit.text
    assert "report <b>&amp; 'x'>.usda" in visit.text
    assert visit.console_errors == [] and visit.page_errors == []


def test_the_blocker_sees_and_stops_an_outside_request(browser, tmp_path):
    """The harness itself: a page that asks the internet for something is caught."""
    page = tmp_path / "leaky.html"
    page.write_text('<!DOCTYPE html><html><body><p>x</p><img src="http://example.invalid/pixel.png"></body></html>')
    visit = browser.visit(page.as_uri())
    assert visit.blocked == ["http://example.invalid/pixel.png"]
    assert visit.console_errors  # the failed load is reported on the console


def test_a_blank_page_is_seen_as_blank(browser, tmp_path):
    page = tmp_path / "blank.html"
    page.write_text("<!DOCTYPE html><html><body></body></html>")
    inked, colours = ink(png_pixels(browser.visit(page.as_uri()).screenshot))
    assert inked < 0.01 and colours <= 2
