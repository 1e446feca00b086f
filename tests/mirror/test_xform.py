"""Xform-hierarchy mirroring on synthetic rigs, with usd-core's UsdGeom.XformCache as
the oracle: every mode x plane in the space of a transformed --root, world space with
auto plane/mode, time samples, op stacks kept."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from usd_xform.errors import TargetError
from usd_xform.mirror import MirrorOptions, mirror_file

from .rigs import STYLES, Layout, frames, op_orders, reference_mirror, world_matrices, write_xform_rig

MODES = ["behavior", "orientation", "symmetric", "reflection"]
PLANES = ["yz", "xz", "xy"]
CASES = [(m, p, s) for (m, p), s in zip(itertools.product(MODES, PLANES), itertools.cycle(list(STYLES)[3:]))]


def _root_world() -> np.ndarray:
    root = frames(np.random.default_rng(3), np.array([[5.0, -2.0, 1.0]]), scale=2.0)[0]
    return root


def _check(layout, prims, path, out, plane, mode, offset, root_world, time=None):
    ids = [prims[i] for i in range(len(layout.names))]
    before = world_matrices(path, ids, time) @ np.linalg.inv(root_world)
    after = world_matrices(out, ids, time) @ np.linalg.inv(root_world)
    expected = reference_mirror(before[layout.left], plane, mode, offset)
    np.testing.assert_allclose(after[layout.right], expected, atol=1e-9)
    others = [i for i in range(len(ids)) if i not in layout.right]
    np.testing.assert_allclose(after[others], before[others], atol=1e-12)


@pytest.mark.parametrize("mode,plane,style", CASES, ids=[f"{m}-{p}-{s}" for m, p, s in CASES])
def test_every_mode_and_plane_in_root_space(tmp_path, mode, plane, style):
    rng = np.random.default_rng(11)
    layout = Layout(style)
    spaces = layout.symmetric(rng, plane, mode, -0.3, scale=1.5)
    spaces[layout.right] = frames(rng, rng.normal(size=(5, 3)))  # scrambled right side
    root_world = _root_world()
    path, out = tmp_path / "rig.usda", tmp_path / "out.usda"
    prims = write_xform_rig(path, layout, {None: spaces}, root_world)
    orders = op_orders(path, list(prims.values()))

    report = mirror_file(path, MirrorOptions(root="/World/Root", plane=plane, offset=-0.3, mode=mode), output=out)
    rig = report.rigs[0]
    assert (rig.kind, rig.path, rig.space, rig.mode.mode) == ("xform", "/World/Root", "/World/Root", mode)
    assert [(p.left, p.right) for p in rig.pairs] == [(prims[i], prims[j]) for i, j in zip(layout.left, layout.right)]
    assert sorted(rig.written) == sorted(prims[j] for j in layout.right)
    _check(layout, prims, path, out, plane, mode, -0.3, root_world)
    assert rig.residual < 1e-9
    # every op stack keeps its shape (reflected frames go into a negative scale)
    assert op_orders(out, list(prims.values())) == orders and rig.notes == []


def test_world_space_auto_plane_and_mode_on_a_symmetric_rig(tmp_path):
    rng = np.random.default_rng(5)
    layout = Layout("Left/Right")
    spaces = layout.symmetric(rng, "xz", "symmetric", 0.0)
    path, out = tmp_path / "rig.usda", tmp_path / "out.usda"
    prims = write_xform_rig(path, layout, {None: spaces})
    report = mirror_file(path, MirrorOptions(), output=out)
    rig = report.rigs[0]
    assert (rig.space, rig.plane.plane, rig.mode.mode) == ("world", "xz", "symmetric")
    assert rig.plane.residual < 1e-9 and all(p.angle_error < 1e-6 for p in rig.pairs)
    assert all(p.moved < 1e-9 and p.rotated < 1e-6 for p in rig.pairs)
    assert "/World" in rig.center and "/World/Root/Hips" in rig.center
    _check(layout, prims, path, out, "xz", "symmetric", 0.0, np.eye(4))


def test_time_samples_of_a_source_chain_reach_its_mirror(tmp_path):
    rng = np.random.default_rng(9)
    layout = Layout("L_")
    static = layout.symmetric(rng, "yz", "behavior", 0.0)
    moved = static.copy()
    moved[layout.left[:3]] = frames(rng, moved[layout.left[:3], 3, :3] + 1.0)  # the left arm moves at t=10
    root_world = _root_world()
    path, out = tmp_path / "rig.usda", tmp_path / "out.usda"
    prims = write_xform_rig(path, layout, {None: static}, root_world)
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(path))
    shoulder = UsdGeom.Xformable(stage.GetPrimAtPath(prims[layout.left[0]]))
    from .rigs import _author_ops, locals_from_spaces, STACKS

    for time, spaces in ((0.0, static), (10.0, moved)):
        local = locals_from_spaces(spaces, layout.parents)
        for i in layout.left[:3]:
            _author_ops(stage.GetPrimAtPath(prims[i]), STACKS[i % len(STACKS)], local[i], time)
    stage.GetRootLayer().Save()
    del stage, shoulder

    mirror_file(path, MirrorOptions(root="/World/Root", plane="yz", mode="behavior"), output=out)
    for time in (0.0, 10.0):
        _check(layout, prims, path, out, "yz", "behavior", 0.0, root_world, time)
    out_stage = Usd.Stage.Open(str(out))
    right_shoulder = UsdGeom.Xformable(out_stage.GetPrimAtPath(prims[layout.right[0]]))
    assert right_shoulder.GetTimeSamples() == [0.0, 10.0]
    right_leg = UsdGeom.Xformable(out_stage.GetPrimAtPath(prims[layout.right[3]]))
    assert right_leg.GetTimeSamples() == []  # its source is static: default values only


def test_bad_root_is_refused_before_anything_is_written(tmp_path):
    layout = Layout()
    path = tmp_path / "rig.usda"
    write_xform_rig(path, layout, {None: layout.symmetric(np.random.default_rng(1), "yz", "behavior", 0.0)})
    with pytest.raises(TargetError, match="--root /Nope: no such prim"):
        mirror_file(path, MirrorOptions(root="/Nope"), output=tmp_path / "out.usda")
    with pytest.raises(TargetError, match="no Xformable prims below it"):
        mirror_file(path, MirrorOptions(root="/World/Root/Hips/Spine/Head"), output=tmp_path / "out.usda")
    assert not (tmp_path / "out.usda").exists()
