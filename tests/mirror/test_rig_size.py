"""The rig size (bounding-box diagonal) that relative pairing tolerances use, on
coordinates near the float limit."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from usd_xform.check import CheckOptions, check_file
from usd_xform.mirror.plane import rig_size


@pytest.mark.parametrize(
    "points,expected",
    [
        ([[0, 0, 0], [3, 4, 0]], 5.0),
        ([[1e300, 1e300, 0], [-1e300, -1e300, 0]], np.sqrt(8.0) * 1e300),
        ([[1e308, 0, 0], [-1e308, 0, 0]], np.inf),  # the extent itself is beyond the float range
        ([[2, 2, 2]], 1.0),
        ([], 1.0),
    ],
)
def test_rig_size_without_overflow_warnings(points, expected):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        size = rig_size(np.array(points, dtype=np.float64).reshape(-1, 3))
    assert size == pytest.approx(expected, rel=1e-15)


def test_asymmetric_pair_among_far_away_prims_without_warnings(tmp_path):
    op = 'double3 xformOp:translate = ({})\n    float3 xformOp:rotateXYZ = ({})\n'
    order = '    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ"]'
    prims = {"Far": ("1e300, 1e300, 0", "0, 0, 0"), "Near": ("-1e300, -1e300, 0", "0, 0, 0"),
             "LeftArm": ("1, 0, 0", "0, 0, 0"), "RightArm": ("-1, 0, 0", "0, 0, 30")}  # turned: asymmetric
    body = "".join(f'def Xform "{name}"\n{{\n    {op.format(*values)}{order}\n}}\n' for name, values in prims.items())
    path = tmp_path / "far.usda"
    path.write_text("#usda 1.0\n" + body)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        report = check_file(path, CheckOptions(select=["asymmetric-pair"]))
    assert report.error is None
    (finding,) = report.findings
    assert finding.prim == "/RightArm"
    assert finding.data["rig_size"] == pytest.approx(np.sqrt(8.0) * 1e300, rel=1e-15)
