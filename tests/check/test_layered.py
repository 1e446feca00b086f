"""``--fix`` into an overlay: a fixed default or sample never hides the input's other
samples; and with ``-o`` the input's layer, shared with other stages of the process,
is never edited."""

from __future__ import annotations

import numpy as np
from pxr import Sdf, Usd, UsdGeom

from usd_xform.check import CheckOptions, FixOptions, check_file


def _locals(path, prim, times):
    stage = Usd.Stage.Open(str(path))
    xf = UsdGeom.Xformable(stage.GetPrimAtPath(prim))
    return np.array([np.array(xf.GetLocalTransformation(Usd.TimeCode.Default() if t is None else Usd.TimeCode(t)))
                     for t in times])


ORIENT = ('def Xform "A"\n{\n    quatf xformOp:orient = (0, 0, 0, 3)\n'
          '    quatf xformOp:orient.timeSamples = {1: (0, 0, 1, 0), 2: (0, 0, 0, 2), 3: (0, 1, 0, 0)}\n'
          '    uniform token[] xformOpOrder = ["xformOp:orient"]\n}\n')


def test_overlay_fix_of_a_default_under_samples_keeps_the_samples(write_usda, tmp_path):
    src = write_usda("o.usda", ORIENT)
    overlay = tmp_path / "fix.usda"
    report = check_file(src, CheckOptions(select=["non-unit-quaternion"]),
                        FixOptions(mode="overlay", output=str(overlay)))
    assert sorted(f.time is None for f in report.fixed) == [False, True] and report.findings == []
    times = [1.0, 2.0, 3.0]
    np.testing.assert_allclose(_locals(overlay, "/A", times), _locals(src, "/A", times), atol=1e-7)
    stage = Usd.Stage.Open(str(overlay))
    orient = stage.GetPrimAtPath("/A").GetAttribute("xformOp:orient")
    assert orient.GetTimeSamples() == times
    assert abs(orient.Get(Usd.TimeCode.Default()).GetLength() - 1.0) < 1e-6


def test_output_fix_leaves_the_shared_input_layer_alone(write_usda, tmp_path):
    src = write_usda("s.usda", ORIENT)
    held = Usd.Stage.Open(str(src))  # another stage of the process, sharing the input's layer
    layer = Sdf.Layer.Find(str(src))
    text = layer.ExportToString()
    refused = check_file(src, CheckOptions(select=["non-unit-quaternion"]),
                         FixOptions(mode="output", output=str(tmp_path / "missing" / "o.usda")))
    assert refused.error
    report = check_file(src, CheckOptions(select=["non-unit-quaternion"]),
                        FixOptions(mode="output", output=str(tmp_path / "o.usda")))
    assert report.fixed and report.findings == []
    assert Sdf.Layer.Find(str(src)) == layer and not layer.dirty and layer.ExportToString() == text
    orient = held.GetPrimAtPath("/A").GetAttribute("xformOp:orient")
    assert orient.Get(2.0).GetLength() == 2.0
