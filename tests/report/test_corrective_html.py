"""The HTML report draws the units / up-axis corrective: the asset's axes as composed and as
corrected, with the scale written, from a real check of a generated shot, and in Chromium."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from browser_harness import ink, png_pixels

from tests.check.units_scenes import translate, write_asset, write_shot
from usd_xform.check import CheckOptions, check_file
from usd_xform.report.corrective import corrective_frames
from usd_xform.xmath import up_axis_rotation


@pytest.fixture(scope="module")
def shot(tmp_path_factory):
    base = tmp_path_factory.mktemp("corrective")
    asset = write_asset(base / "robot_m_z.usda", 1.0, "Z")
    return write_shot(base / "shot.usda", 0.01, "Y", [("/Shot/Robot", asset, "reference", translate(100, 0, 0))])


def test_the_frames_are_the_asset_as_composed_and_as_corrected(shot):
    report = check_file(shot, CheckOptions(select=["XF021", "XF022"]))
    assert [f.code for f in report.findings] == ["XF021", "XF022"]
    for finding in report.findings:
        before, after = corrective_frames(finding)
        np.testing.assert_allclose(before, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(after, 100 * up_axis_rotation("Z", "Y"), atol=1e-9)


@pytest.fixture(scope="module")
def page(shot):
    out = shot.with_name("report.html")
    run = subprocess.run([sys.executable, "-m", "usd_xform", "check", str(shot), "--report", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 1, run.stderr
    return out


def test_the_card_has_both_frames_and_their_scales(page):
    html = page.read_text()
    assert html.count("as composed: scale 1, its Z points +Z") >= 2  # the caption under the drawing and its title
    assert "corrected: scale 100, its Z points +Y" in html
    assert "the corrective scales by 100" in html


def test_the_corrective_renders_in_chromium(browser, page):
    visit = browser.visit(page.as_uri())
    assert visit.blocked == [] and visit.console_errors == [] and visit.page_errors == []
    assert "corrected: scale 100, its Z points +Y" in visit.text
    inked, colours = ink(png_pixels(visit.screenshot))
    assert inked > 0.02 and colours > 20, (inked, colours)
