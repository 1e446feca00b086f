"""Orient op values as the check reads them (batched per quaternion type) against
usd-core's own per-attribute values."""

from __future__ import annotations

import numpy as np
from pxr import Usd

from usd_xform.check.rules import CheckContext
from usd_xform.check.stacks import orient_samples
from usd_xform.read import open_stage, read_skeletons, read_stage

from .cases import xform

ORDER = 'uniform token[] xformOpOrder = ["xformOp:orient"]'
BODY = (
    xform("Half", f"quath xformOp:orient = (0.5, 0.5, -0.5, 0.25)\n{ORDER}")
    + xform("Single", f"quatf xformOp:orient = (0.1, 0.2, 0.3, 0.4)\n"
                      f"quatf xformOp:orient.timeSamples = {{1: (1, 0, 0, 0), 4: (0, 0.6, 0, 0.8)}}\n{ORDER}")
    + xform("Double", f"quatd xformOp:orient.timeSamples = {{2: (0.123456789012345, 0, 0, 2), 3: (0, 0, 0, 0)}}\n{ORDER}")
    + xform("Both", 'double3 xformOp:translate = (1, 2, 3)\nquatf xformOp:orient:a = (1, 2, 3, 4)\n'
                    'quatd xformOp:orient:b = (0, 0, 1, 0)\n'
                    'uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:orient:a", "xformOp:orient:b"]')
)


def _usd_rows(stage):
    """(prim, attr, time or NaN, (w, x, y, z)) per authored orient value, from usd-core."""
    rows = []
    for prim in stage.Traverse():
        for attr in prim.GetAttributes():
            if not attr.GetName().startswith("xformOp:orient"):
                continue
            samples = [(np.nan, Usd.TimeCode.Default())] + [(t, Usd.TimeCode(t)) for t in attr.GetTimeSamples()]
            for t, code in samples:
                q = attr.Get(code)
                if q is not None:
                    rows.append((str(prim.GetPath()), attr.GetName(), t, (q.GetReal(), *q.GetImaginary())))
    return rows


def _key(row):
    return row[0], row[1], -np.inf if np.isnan(row[2]) else row[2]


def test_orient_values_of_every_precision_match_usd_core(write_usda):
    stage = open_stage(str(write_usda("orient.usda", BODY)))
    xforms = read_stage(stage)
    ctx = CheckContext(file="orient.usda", stage=stage, xforms=xforms, skeletons=read_skeletons(stage))
    found = orient_samples(ctx)
    got = sorted((
        (xforms.paths[i], a, t, tuple(q))
        for i, a, t, q in zip(found.prim_index, found.attr, found.time.tolist(), found.values.tolist())
    ), key=_key)
    expected = sorted(_usd_rows(stage), key=_key)
    assert len(got) == len(expected) == 8
    for (p, a, t, q), (ep, ea, et, eq) in zip(got, expected):
        assert (p, a) == (ep, ea) and (t == et or (np.isnan(t) and np.isnan(et)))
        assert q == eq  # exact: float16/float32 widen to float64 without rounding
    assert found.values.dtype == np.float64 and found.values.shape == (8, 4)
