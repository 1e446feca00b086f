"""Edits on a layer above the opinions they change (an overlay, or a prim defined in a
sublayer): every time the edit does not target keeps its composed value, as usd-core
evaluates it; and writing time by time never lets one sample stand for another frame."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom

from usd_xform.edits import EditSession, author_local, set_value
from usd_xform.xmath import matrix_from_euler

TIMES = [1.0, 2.0, 3.0]


def _local(prim: Usd.Prim, time=None) -> np.ndarray:
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    return np.array(UsdGeom.Xformable(prim).GetLocalTransformation(code))


def _trs(angle: float, x: float) -> np.ndarray:
    M = np.eye(4)
    M[:3, :3] = 2.0 * matrix_from_euler(np.array([0.0, 0.0, angle]), "XYZ")
    M[3, :3] = (x, 1.0, -2.0)
    return M


def _animated(path) -> None:
    stage = Usd.Stage.CreateNew(str(path))
    xf = UsdGeom.Xform.Define(stage, "/A")
    translate, rotate = xf.AddTranslateOp(), xf.AddRotateXYZOp()
    xf.AddScaleOp().Set(Gf.Vec3d(2, 2, 2))
    for t in TIMES:
        translate.Set(Gf.Vec3d(t, 1, -2), t)
        rotate.Set(Gf.Vec3d(0, 0, 10 * t), t)
    translate.Set(Gf.Vec3d(100, 0, 0))  # a default the samples hide
    stage.GetRootLayer().Save()


def _static(path) -> None:
    stage = Usd.Stage.CreateNew(str(path))
    xf = UsdGeom.Xform.Define(stage, "/A")
    xf.AddTranslateOp().Set(Gf.Vec3d(0, 1, -2))
    xf.AddRotateXYZOp().Set(Gf.Vec3d(0, 0, 5))
    xf.AddScaleOp().Set(Gf.Vec3d(2, 2, 2))
    stage.GetRootLayer().Save()


def _session(tmp_path, build, mode):
    src = tmp_path / "in.usda"
    build(src)
    out = None if mode == "in_place" else tmp_path / f"out.{mode}.usda"
    return src, EditSession.open(src, mode, out)


@pytest.mark.parametrize("mode", ["output", "overlay"])
def test_one_sample_keeps_every_other_time(tmp_path, mode):
    src, session = _session(tmp_path, _animated, mode)
    prim = session.stage.GetPrimAtPath("/A")
    probe = [0.5, 1.0, 1.5, 2.5, 3.0, 4.0]
    before = {t: _local(prim, t) for t in probe}
    result = author_local(prim, _trs(45.0, 7.0), time=2.0)
    assert result.op_form == "preserve" and result.residual < 1e-9
    np.testing.assert_allclose(_local(prim, 2.0), _trs(45.0, 7.0), atol=1e-9)
    for t in (0.5, 1.0, 3.0, 4.0):
        np.testing.assert_allclose(_local(prim, t), before[t], atol=1e-12)
    saved = Usd.Stage.Open(str(session.save()))
    written = saved.GetPrimAtPath("/A")
    for t in (1.0, 3.0):
        np.testing.assert_allclose(_local(written, t), before[t], atol=1e-12)
    np.testing.assert_allclose(_local(written, 2.0), _trs(45.0, 7.0), atol=1e-9)


@pytest.mark.parametrize("mode", ["output", "overlay"])
def test_a_default_under_samples_stays_hidden_in_every_mode(tmp_path, mode):
    src, session = _session(tmp_path, _animated, mode)
    prim = session.stage.GetPrimAtPath("/A")
    before = [_local(prim, t) for t in TIMES]
    result = author_local(prim, _trs(30.0, -4.0), time=None)
    assert any("hidden by the samples" in n for n in result.notes)
    np.testing.assert_allclose([_local(prim, t) for t in TIMES], before, atol=1e-12)


@pytest.mark.parametrize("mode", ["output", "overlay"])
def test_a_static_prim_written_time_by_time(tmp_path, mode):
    """Times 1 and 2 get the same new local, time 3 keeps the old one: without keying
    the times to be written, the skipped write at 2 would leave it interpolating
    between 1 and 3."""
    src, session = _session(tmp_path, _static, mode)
    prim = session.stage.GetPrimAtPath("/A")
    old = _local(prim)
    new = _trs(60.0, 5.0)
    requests = {1.0: new, 2.0: new, 3.0: old}
    author_local(prim, new, time=1.0, times=TIMES)
    np.testing.assert_allclose(_local(prim, 2.0), old, atol=1e-12)  # not yet written: unchanged
    np.testing.assert_allclose(_local(prim, 3.0), old, atol=1e-12)
    for t in (2.0, 3.0):
        author_local(prim, requests[t], time=t, times=TIMES)
    for t, expected in requests.items():
        np.testing.assert_allclose(_local(prim, t), expected, atol=1e-9)
    np.testing.assert_allclose(_local(prim), old, atol=1e-12)  # the default value stays


def test_a_static_shape_change_keys_the_times_to_be_written(tmp_path):
    src, session = _session(tmp_path, _static, "output")
    prim = session.stage.GetPrimAtPath("/A")
    old = _local(prim)
    sheared = np.eye(4)
    sheared[1, 0] = 0.5
    result = author_local(prim, sheared, time=1.0, times=TIMES)
    assert result.op_form == "matrix" and result.fallback
    for t in (2.0, 3.0):
        np.testing.assert_allclose(_local(prim, t), old, atol=1e-12)
    author_local(prim, sheared, time=2.0, times=TIMES)
    np.testing.assert_allclose(_local(prim, 3.0), old, atol=1e-12)
    np.testing.assert_allclose(_local(prim, 2.0), sheared, atol=1e-12)


def test_set_value_on_an_overlay(tmp_path):
    src, session = _session(tmp_path, _animated, "overlay")
    attr = session.stage.GetPrimAtPath("/A").GetAttribute("xformOp:translate")
    layer = session.edit_layer
    set_value(attr, Gf.Vec3d(9, 9, 9), 2.0)
    assert [attr.Get(t) for t in TIMES] == [Gf.Vec3d(1, 1, -2), Gf.Vec3d(9, 9, 9), Gf.Vec3d(3, 1, -2)]
    assert layer.ListTimeSamplesForPath(attr.GetPath()) == TIMES  # the whole track, now in the overlay
    set_value(attr, Gf.Vec3d(5, 5, 5), None)
    assert attr.Get(Usd.TimeCode.Default()) == Gf.Vec3d(5, 5, 5) and attr.Get(1.0) == Gf.Vec3d(1, 1, -2)

    scale = session.stage.GetPrimAtPath("/A").GetAttribute("xformOp:scale")  # static in the input
    set_value(scale, Gf.Vec3d(3, 3, 3), 2.0, times=TIMES)
    assert [scale.Get(t) for t in TIMES] == [Gf.Vec3d(2, 2, 2), Gf.Vec3d(3, 3, 3), Gf.Vec3d(2, 2, 2)]
    assert scale.Get(Usd.TimeCode.Default()) == Gf.Vec3d(2, 2, 2)


def test_set_value_of_an_attribute_without_a_value_keys_its_fallback(tmp_path):
    stage = Usd.Stage.CreateInMemory()
    attr = stage.DefinePrim("/P").CreateAttribute("v", Sdf.ValueTypeNames.Double)
    set_value(attr, 4.0, 2.0, times=TIMES, fallback=1.0)
    assert [attr.Get(t) for t in TIMES] == [1.0, 4.0, 1.0]


@pytest.mark.parametrize("mode", ["output", "overlay"])
def test_the_prim_in_a_sublayer_keeps_its_other_samples(tmp_path, mode):
    """The prim's ops live in a sublayer of the input: the root layer (output) is above
    them just like an overlay."""
    sub = tmp_path / "sub.usda"
    _animated(sub)
    src = tmp_path / "in.usda"
    root = Sdf.Layer.CreateNew(str(src))
    root.subLayerPaths = ["./sub.usda"]
    root.Save()
    session = EditSession.open(src, mode, tmp_path / "out.usda")
    prim = session.stage.GetPrimAtPath("/A")
    before = [_local(prim, t) for t in TIMES]
    author_local(prim, _trs(20.0, 0.0), time=3.0)
    np.testing.assert_allclose([_local(prim, t) for t in TIMES[:2]], before[:2], atol=1e-12)


def _sheared() -> np.ndarray:
    M = _trs(30.0, 4.0)
    M[1, 0] += 0.7
    return M


@pytest.mark.parametrize("animated", [False, True])
def test_a_fallback_over_a_weaker_stack_keeps_its_ops(tmp_path, animated):
    """The overlay cannot remove the input's ops: rather than leave them authored but
    unused, the stack keeps them and an innermost transform op takes the rest."""
    from usd_xform.read import read_op_stack

    src, session = _session(tmp_path, _animated if animated else _static, "overlay")
    prim = session.stage.GetPrimAtPath("/A")
    time = 2.0 if animated else None
    others = {t: _local(prim, t) for t in (1.0, 3.0)}
    result = author_local(prim, _sheared(), time=time)
    assert result.op_form == "matrix" and "shear" in result.fallback and result.residual < 1e-9
    assert any("ops are kept" in n for n in result.notes)
    order = ["xformOp:translate", "xformOp:rotateXYZ", "xformOp:scale", "xformOp:transform"]
    assert list(result.ops) == order
    np.testing.assert_allclose(_local(prim, time), _sheared(), atol=1e-9)
    if animated:
        for t, old in others.items():
            np.testing.assert_allclose(_local(prim, t), old, atol=1e-12)
    saved = Usd.Stage.Open(str(session.save()))
    stack = read_op_stack(saved.GetPrimAtPath("/A"))
    assert stack.unused == [] and [op.token for op in stack.ops] == order
    np.testing.assert_allclose(_local(saved.GetPrimAtPath("/A"), time), _sheared(), atol=1e-9)


def test_an_explicit_form_over_a_weaker_stack_says_what_stays(tmp_path):
    src, session = _session(tmp_path, _static, "overlay")
    prim = session.stage.GetPrimAtPath("/A")
    result = author_local(prim, _trs(10.0, 1.0), ops="matrix")
    assert result.ops == ("xformOp:transform",) and result.residual < 1e-9
    assert any("xformOp:rotateXYZ, xformOp:scale, xformOp:translate stay authored in a weaker layer" in n
               for n in result.notes)


def test_a_fallback_on_the_layer_holding_the_stack_replaces_it(tmp_path):
    src, session = _session(tmp_path, _static, "output")
    prim = session.stage.GetPrimAtPath("/A")
    result = author_local(prim, _sheared())
    assert result.op_form == "matrix" and result.ops == ("xformOp:transform",)
    assert not any("weaker layer" in n for n in result.notes)
    assert [p.GetName() for p in prim.GetAuthoredPropertiesInNamespace("xformOp")] == ["xformOp:transform"]
