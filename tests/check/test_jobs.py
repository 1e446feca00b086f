"""check with the prims read by several processes: the same report as one process."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from pxr import Usd

from tests.read.stages import random_hierarchy
from usd_xform.check import check_file
from usd_xform.read import forked


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads are forked on Linux only")
def test_findings_do_not_depend_on_jobs(tmp_path, monkeypatch):
    path = tmp_path / "many.usdc"
    stage = Usd.Stage.CreateNew(str(path))
    random_hierarchy(stage, np.random.default_rng(11), 600)  # every op kind, resets, animation
    stage.Save()
    one = check_file(path)
    monkeypatch.setattr(forked, "MIN_ROWS_PER_JOB", 50)  # so that 600 prims are split
    split = check_file(path, jobs=3)
    assert one.error is None and split.error is None
    assert len({f.rule for f in one.findings}) >= 5
    assert [f.model_dump() for f in split.findings] == [f.model_dump() for f in one.findings]
