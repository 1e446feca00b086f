"""Rewrite real public USD files (read in place): move a few prims in world space and
check usd-core's worlds afterwards."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from tests.conftest import corpus_params
from tests.rewrite.scenes import worlds
from usd_xform.read import open_stage, read_op_stack
from usd_xform.rewrite import rewrite_file

pytestmark = pytest.mark.corpus

SHIFT = np.array([1.0, -2.0, 3.0])


def _candidates(stage: Usd.Stage, limit: int = 4) -> list[str]:
    """Editable Xformables with affine, non-singular worlds and parents (at most ``limit``)."""
    found = []
    cache = UsdGeom.XformCache()
    for prim in stage.Traverse():
        if not prim.IsA(UsdGeom.Xformable) or prim.IsInstanceProxy():
            continue
        world = np.array(cache.GetLocalToWorldTransform(prim))
        parent = np.array(cache.GetParentToWorldTransform(prim))
        if any(np.any(m[:, 3] != (0, 0, 0, 1)) or abs(np.linalg.det(m[:3, :3])) < 1e-9 for m in (world, parent)):
            continue
        found.append(str(prim.GetPath()))
        if len(found) == limit:
            break
    return found


@pytest.mark.parametrize("path", corpus_params())
def test_world_translation_on_corpus_files(path, tmp_path):
    stage = open_stage(path)
    picks = _candidates(stage)
    if not picks:
        pytest.skip("no editable Xformable with an affine world")
    before = worlds(stage)
    requested = {}
    for p in picks:
        m = before[p].copy()
        m[3, :3] += SHIFT
        requested[p] = m
    spec = {"targets": [{"prim": p, "world": m.tolist()} for p, m in requested.items()]}
    out = tmp_path / "out.usdc"
    report = rewrite_file(path, spec, output=out)
    after = worlds(Usd.Stage.Open(str(out)))
    for entry in report.targets:
        want = requested[entry.prim]
        scale = max(1.0, float(np.max(np.abs(want))))
        tolerance = max(1e-9 * scale, 4 * (entry.float_error or 0.0))
        assert np.max(np.abs(after[entry.prim] - want)) <= tolerance, (entry.prim, entry.fallback)
        stack = read_op_stack(stage.GetPrimAtPath(entry.prim))
        if any(op.op_type == "translate" and not op.suffix and not stack.issues for op in stack.ops):
            assert entry.op_form == "preserve", (entry.prim, entry.fallback)
        if entry.op_form != "preserve":
            assert entry.fallback or entry.op_form == "common"
    # every prim that neither is a target nor moves with one keeps its world
    for prim_path, old in before.items():
        if any(prim_path == m or prim_path.startswith(m + "/") for m in picks):
            continue
        assert np.allclose(after[prim_path], old, rtol=0, atol=1e-9 * max(1.0, float(np.max(np.abs(old))))), prim_path
