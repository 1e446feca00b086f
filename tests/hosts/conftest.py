"""Fixtures of the host tests: defective stages written as files, the findings
``usd-xform check`` reports on files (a real subprocess), and the environment that puts
the UsdValidation plugin on ``PXR_PLUGINPATH_NAME``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from tests.check.cases import CASES, HEADER, SKELETON
from tests.mirror.rigs import Layout, write_skeleton_rig
from usd_xform.check import all_rules
from usd_xform.check.hosted import describe
from usd_xform.report.models import Finding

#: A stage whose orient values come from the stronger of two sublayers (so the finding's
#: layer is neither the root nor where the prim is defined), beside a prim of the root
#: layer that misses an op (a safe fix on xformOpOrder).
LAYERED = {
    "layered.usda": HEADER.replace('upAxis = "Y"', 'upAxis = "Y"\n    subLayers = [@./strong.usda@, @./base.usda@]')
    + 'def Xform "Dangling"\n{\n    double3 xformOp:translate = (1, 2, 3)\n'
      '    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateX"]\n}\n',
    "strong.usda": HEADER + 'over "Spin"\n{\n    quatf xformOp:orient = (0, 0, 3, 0)\n'
                            '    quatf xformOp:orient.timeSamples = {1: (2, 0, 0, 0), 2: (1, 0, 0, 0)}\n}\n',
    "base.usda": HEADER + 'def Xform "Spin"\n{\n    quatf xformOp:orient = (1, 0, 0, 0)\n'
                          '    uniform token[] xformOpOrder = ["xformOp:orient"]\n}\n',
    # XF021 and XF022: a metre, Z-up asset referenced into a Y-up shot of USD's fallback units
    "units.usda": HEADER + 'def Xform "Chair" (\n    references = @./units_asset.usda@\n)\n{\n}\n',
    "units_asset.usda": '#usda 1.0\n(\n    defaultPrim = "Asset"\n    metersPerUnit = 1\n    upAxis = "Z"\n)\n\n'
                        'def Xform "Asset"\n{\n}\n',
    # XF023
    "units_invalid.usda": '#usda 1.0\n(\n    upAxis = "X"\n)\n\ndef Xform "Root"\n{\n}\n',
}

#: The layers ``layered.usda`` sublayers and ``units.usda`` references (not checked on their own).
SUBLAYERS = ("strong.usda", "base.usda", "units_asset.usda")


def write_asymmetric_rig(path: Path) -> None:
    """A left/right skeleton rig with one right joint turned and one moved (XF020)."""
    layout = Layout("Left/Right")
    bind = layout.symmetric(np.random.default_rng(2), "yz", "behavior", 0.0)
    bind[layout.right[1], :3, :3] = bind[layout.right[1], :3, :3] @ np.array([[0.0, 1, 0], [-1, 0, 0], [0, 0, 1]])
    bind[layout.right[4], 3, 2] += 0.5
    write_skeleton_rig(path, layout, bind, bind)


@pytest.fixture
def defective(tmp_path: Path) -> list[Path]:
    """Every rule's bad and clean stage (tests/check/cases.py), the skeleton stage, an
    asymmetric rig and the layered stage, as files under tmp_path/stages (the root
    files, sorted)."""
    root = tmp_path / "stages"
    root.mkdir()
    texts = {f"{c.slug}.usda": HEADER + c.bad for c in CASES}
    texts |= {f"{c.slug}.clean.usda": HEADER + c.clean for c in CASES}
    texts["skeleton.usda"] = SKELETON
    texts |= LAYERED
    for name, text in texts.items():
        (root / name).write_text(text)
    write_asymmetric_rig(root / "asymmetric.usda")
    return sorted([root / "asymmetric.usda", *(root / name for name in texts if name not in SUBLAYERS)])


@pytest.fixture(scope="session")
def plugin_env() -> dict:
    """The environment with usd-xform's UsdValidation plugin on PXR_PLUGINPATH_NAME (as
    ``usd-xform plugin-path`` prints it)."""
    out = subprocess.run([sys.executable, "-m", "usd_xform", "plugin-path"], capture_output=True, text=True, check=True)
    return {**os.environ, "PXR_PLUGINPATH_NAME": out.stdout.strip()}


def check_json(files, *extra: str, select: str | None = None) -> list[dict]:
    """The findings (JSON) of ``usd-xform check --format json``, every rule selected by default."""
    select = select or ",".join(r.code for r in all_rules())
    out = subprocess.run([sys.executable, "-m", "usd_xform", "check", "--format", "json", "--fail-on", "never",
                          "--select", select, *extra, *map(str, files)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report["summary"]["errors"] == []
    return report["findings"]


def check_keys(findings: list[dict], *, file=True, layer=True) -> Counter:
    """``(file, slug, prim, severity, layer, message as hosts show it)`` of each finding, counted."""
    keys = Counter()
    for data in findings:
        f = Finding(**data)
        keys[(f.file if file else None, f.rule, f.prim, f.severity.value, f.layer if layer else None, describe(f))] += 1
    return keys


@pytest.fixture(scope="module")
def context():
    """A UsdValidation context of usd-xform's validators, in this process (registered once)."""
    from pxr import UsdValidation

    from usd_xform import usdvalidation

    usdvalidation.register()
    return UsdValidation.ValidationContext(keywords=["usdXform"])
