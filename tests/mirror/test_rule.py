"""The ``asymmetric-pair`` check rule (XF020) on synthetic rigs and the corpus."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from usd_xform.check import CheckOptions, check_file

from .rigs import Layout, write_skeleton_rig, write_xform_rig

ONLY = CheckOptions(select=["asymmetric-pair"])


def _turn(m: np.ndarray, degrees: float) -> np.ndarray:
    a = np.radians(degrees)
    r = np.eye(4)
    r[:2, :2] = [[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]]
    return r @ m


@pytest.fixture
def skeleton(tmp_path):
    def make(edit=None):
        rng = np.random.default_rng(2)
        layout = Layout("Left/Right")
        bind = layout.symmetric(rng, "yz", "behavior", 0.0)
        if edit:
            edit(layout, bind)
        path = tmp_path / "rig.usda"
        write_skeleton_rig(path, layout, bind, bind)
        return layout, path

    return make


def test_symmetric_skeleton_is_clean(skeleton):
    _, path = skeleton()
    assert check_file(path, ONLY).findings == []


def test_turned_and_moved_joints_are_reported(skeleton):
    def edit(layout, bind):
        bind[layout.right[1]] = _turn(bind[layout.right[1]], 30.0)
        bind[layout.right[4], 3, 2] += 0.5

    layout, path = skeleton(edit)
    findings = check_file(path, ONLY).findings
    assert [(f.code, f.rule, f.severity.value, f.prim, f.attr) for f in findings] == [
        ("XF020", "asymmetric-pair", "warning", "/Rig/Skel", "bindTransforms")
    ] * 2
    turned, moved = sorted(findings, key=lambda f: f.joint.count("/"), reverse=True)
    assert turned.joint == layout.names[layout.right[1]] and turned.data["left"] == layout.names[layout.left[1]]
    assert turned.data["angle"] == pytest.approx(30.0, abs=1e-6) and turned.data["mode"] == "behavior"
    assert "frames 30 deg apart" in turned.message and "behavior convention (4/5 pairs" in turned.message
    assert moved.joint == layout.names[layout.right[4]]
    assert moved.data["position_error"] == pytest.approx(0.5) and "positions 0.5 apart" in moved.message


def test_xform_pairs_by_name_only(tmp_path):
    rng = np.random.default_rng(6)
    layout = Layout("_l")
    spaces = layout.symmetric(rng, "xy", "symmetric", 0.0)
    spaces[layout.right[0]] = _turn(spaces[layout.right[0]], 10.0)
    prims = write_xform_rig(tmp_path / "rig.usda", layout, {None: spaces})
    (finding,) = check_file(tmp_path / "rig.usda", ONLY).findings
    assert finding.prim == prims[layout.right[0]] and finding.joint is None
    assert finding.data["plane"] == "xy" and finding.data["method"] == "name:_l/_r"

    unnamed = Layout("Left/Right")
    unnamed.names = [n.replace("Left", "A").replace("Right", "B") for n in unnamed.names]
    write_xform_rig(tmp_path / "plain.usda", unnamed, {None: spaces})
    assert check_file(tmp_path / "plain.usda", ONLY).findings == []  # no names, no guessing


@pytest.mark.corpus
@pytest.mark.parametrize(
    "rel,count",
    [
        ("openusd/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLSkeleton/skeleton.usda", 0),
        ("newton/newton/tests/assets/humanoid_mjc.usda", 0),
        ("usdwg/full_assets/ElephantWithMonochord/SoC-ElephantWithMonochord.usdc", 0),
        ("mayausd/test/testSamples/UsdSkel/HIK_Export.usda", 9),
        ("usdwg/test_assets/schemaTests/usdGeom/transforms/xforms_nested.usda", 0),
    ],
)
def test_corpus_rigs_under_their_own_convention(corpus, rel, count):
    report = check_file(corpus / rel, ONLY)
    assert report.error is None and len(report.findings) == count
    if count:  # HIK: the pairs it authors outside its behavior convention
        names = {f.data["right"].rsplit("/", 1)[-1] for f in report.findings}
        assert {"Fight_RightHandThumb2", "Fight_RightHandThumb3", "Fight_RightHandAttach"} <= names
        assert all(f.data["mode"] == "behavior" and f.data["mode_fit"] == "22/31" for f in report.findings)


def test_check_cli_selects_the_rule(skeleton):
    _, path = skeleton(lambda layout, bind: bind.__setitem__(layout.right[0], _turn(bind[layout.right[0]], 45.0)))
    proc = subprocess.run(
        [sys.executable, "-m", "usd_xform", "check", str(path), "--select", "asymmetric-pair"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr  # a warning: below the default --fail-on error
    assert "XF020 asymmetric-pair" in proc.stdout and "/Rig/Skel" in proc.stdout
