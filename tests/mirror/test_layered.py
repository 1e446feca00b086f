"""Mirroring an Xform rig time by time, to an output or an overlay: every written time
gets its mirror, frames that a written sample could stand in for keep theirs, and the
input's layer (shared with other stages of the process) is never edited."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Sdf, Usd, UsdGeom

from usd_xform.errors import UsageError
from usd_xform.mirror import MirrorOptions, mirror_file

from .rigs import (STACKS, Layout, _author_ops, frames, locals_from_spaces, reference_mirror, world_matrices,
                   write_xform_rig)

OPTIONS = MirrorOptions(root="/World/Root", plane="yz", mode="behavior")


def _rig(tmp_path):
    """A behavior-symmetric rig with a scrambled static right side and a left arm keyed
    at 0, 5 (the same pose) and 10 (moved)."""
    rng = np.random.default_rng(21)
    layout = Layout("L_")
    static = layout.symmetric(rng, "yz", "behavior", 0.0)
    static[layout.right[:3]] = frames(rng, static[layout.right[:3], 3, :3] + 0.5)
    moved = static.copy()
    moved[layout.left[:3]] = frames(rng, moved[layout.left[:3], 3, :3] + 1.0)
    path = tmp_path / "rig.usda"
    prims = write_xform_rig(path, layout, {None: static})
    stage = Usd.Stage.Open(str(path))
    for time, spaces in ((0.0, static), (5.0, static), (10.0, moved)):
        local = locals_from_spaces(spaces, layout.parents)
        for i in layout.left[:3]:
            _author_ops(stage.GetPrimAtPath(prims[i]), STACKS[i % len(STACKS)], local[i], time)
    stage.GetRootLayer().Save()
    return layout, prims, path


@pytest.mark.parametrize("mode", ["output", "overlay"])
def test_every_written_time_gets_its_mirror(tmp_path, mode):
    layout, prims, path = _rig(tmp_path)
    out = tmp_path / "out.usda"
    mirror_file(path, OPTIONS, output=out, mode=mode)
    ids = [prims[i] for i in range(len(layout.names))]
    for time in (0.0, 5.0, 10.0):
        before, after = world_matrices(path, ids, time), world_matrices(out, ids, time)
        np.testing.assert_allclose(after[layout.right], reference_mirror(before[layout.left], "yz", "behavior"),
                                   atol=1e-9)
        others = [i for i in range(len(ids)) if i not in layout.right]
        np.testing.assert_allclose(after[others], before[others], atol=1e-12)
    stage = Usd.Stage.Open(str(out))
    shoulder = UsdGeom.Xformable(stage.GetPrimAtPath(prims[layout.right[0]]))
    assert shoulder.GetTimeSamples() == [0.0, 5.0, 10.0]


def test_the_input_layer_shared_with_another_stage_is_untouched(tmp_path):
    layout, prims, path = _rig(tmp_path)
    held = Usd.Stage.Open(str(path))  # another stage of the process, sharing the input's layer
    layer = Sdf.Layer.Find(str(path))
    text = layer.ExportToString()
    shoulder = held.GetPrimAtPath(prims[layout.right[0]])
    before = np.array(UsdGeom.Xformable(shoulder).GetLocalTransformation())
    mirror_file(path, OPTIONS, output=tmp_path / "out.usda")
    with pytest.raises(UsageError):  # refused: no convention fits the scrambled pairs
        mirror_file(path, MirrorOptions(root="/World/Root", plane="yz", min_fit_fraction=1.0),
                    output=tmp_path / "refused.usda")
    assert Sdf.Layer.Find(str(path)) == layer
    assert not layer.dirty and layer.ExportToString() == text
    np.testing.assert_array_equal(np.array(UsdGeom.Xformable(shoulder).GetLocalTransformation()), before)
    assert not (tmp_path / "refused.usda").exists()
