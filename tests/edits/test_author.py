"""author_local: every authored stack is evaluated by usd-core and compared with the request."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pxr import Gf, Sdf, Usd, UsdGeom

from usd_xform.edits import AuthorResult, author_local
from usd_xform.errors import TargetError, UsageError
from usd_xform.xmath import matrix_from_euler, matrix_from_quaternion

P = UsdGeom.XformOp
DOUBLE, FLOAT = P.PrecisionDouble, P.PrecisionFloat
ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]


def _local(prim: Usd.Prim, time=None) -> np.ndarray:
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    return np.array(UsdGeom.Xformable(prim).GetLocalTransformation(code))


def _order(prim: Usd.Prim) -> list[str]:
    return [str(t) for t in UsdGeom.Xformable(prim).GetXformOpOrderAttr().Get()]


def _trs(rng, scale_sign=(1, 1, 1), rotation=None) -> np.ndarray:
    """A random affine local: scale, then rotation, then translation (no shear)."""
    M = np.eye(4)
    q = rng.normal(size=4)
    R = matrix_from_quaternion(q / np.linalg.norm(q)) if rotation is None else rotation
    M[:3, :3] = np.diag(rng.uniform(0.3, 3.0, 3) * np.array(scale_sign)) @ R
    M[3, :3] = rng.uniform(-50, 50, 3)
    return M


@pytest.fixture
def stage(tmp_path):
    return Usd.Stage.CreateNew(str(tmp_path / "author.usda"))


def _prim(stage, name, build):
    xf = UsdGeom.Xform.Define(stage, f"/{name}")
    build(xf)
    return xf.GetPrim()


def _maya_pivots(xf):
    """Maya's full pivot stack, with a rotateAxis between rotate and scale."""
    xf.AddTranslateOp(DOUBLE).Set(Gf.Vec3d(1, 2, 3))
    xf.AddTranslateOp(FLOAT, "rotatePivotTranslate").Set(Gf.Vec3f(0.5, 0, 0))
    rp = xf.AddTranslateOp(FLOAT, "rotatePivot")
    rp.Set(Gf.Vec3f(1, 2, -1))
    xf.AddRotateXYZOp(DOUBLE).Set(Gf.Vec3d(10, 20, 30))
    xf.AddRotateXYZOp(DOUBLE, "rotateAxis").Set(Gf.Vec3d(15, -5, 40))
    xf.AddTranslateOp(FLOAT, "rotatePivot", isInverseOp=True)
    xf.AddTranslateOp(FLOAT, "scalePivotTranslate").Set(Gf.Vec3f(0, 0.25, 0))
    xf.AddTranslateOp(FLOAT, "scalePivot").Set(Gf.Vec3f(-2, 0, 1))
    xf.AddScaleOp(DOUBLE).Set(Gf.Vec3d(1, 2, 3))
    xf.AddTranslateOp(FLOAT, "scalePivot", isInverseOp=True)


STACKS = {
    **{f"trs_{o}": (lambda o: lambda xf: (xf.AddTranslateOp(DOUBLE), getattr(xf, f"AddRotate{o}Op")(DOUBLE),
                                           xf.AddScaleOp(DOUBLE)))(o) for o in ORDERS},
    "common_pivot": lambda xf: (xf.AddTranslateOp(DOUBLE), xf.AddTranslateOp(DOUBLE, "pivot").Set(Gf.Vec3d(3, -1, 2)),
                                xf.AddRotateZXYOp(DOUBLE), xf.AddScaleOp(DOUBLE),
                                xf.AddTranslateOp(DOUBLE, "pivot", isInverseOp=True)),
    "single_axes": lambda xf: (xf.AddTranslateOp(DOUBLE), xf.AddRotateZOp(DOUBLE), xf.AddRotateYOp(DOUBLE),
                               xf.AddRotateXOp(DOUBLE), xf.AddScaleOp(DOUBLE)),
    "orient": lambda xf: (xf.AddTranslateOp(DOUBLE), xf.AddOrientOp(DOUBLE), xf.AddScaleOp(DOUBLE)),
    "scale_outermost": lambda xf: (xf.AddScaleOp(DOUBLE), xf.AddTranslateOp(DOUBLE), xf.AddRotateYXZOp(DOUBLE)),
    "inverted": lambda xf: (xf.AddTranslateOp(DOUBLE, isInverseOp=True), xf.AddScaleOp(DOUBLE, isInverseOp=True),
                            xf.AddRotateXYZOp(DOUBLE, isInverseOp=True)),
    "maya_pivots": _maya_pivots,
    "transform": lambda xf: xf.AddTransformOp().Set(Gf.Matrix4d(2)),
    "pivoted_transform": lambda xf: (xf.AddTranslateOp(DOUBLE, "pivot").Set(Gf.Vec3d(1, 1, 1)),
                                     xf.AddTransformOp(), xf.AddTranslateOp(DOUBLE, "pivot", isInverseOp=True)),
}


def _randomize(prim, rng) -> None:
    """Random values on the unsuffixed ops of ``prim`` (the ones preserve solves)."""
    for xform_op in UsdGeom.Xformable(prim).GetOrderedXformOps():
        if xform_op.GetName().count(":") > 1:
            continue
        kind = UsdGeom.XformOp.GetOpTypeToken(xform_op.GetOpType())
        op = xform_op.GetAttr()
        vec = Gf.Vec3d if xform_op.GetPrecision() == DOUBLE else Gf.Vec3f
        if kind == "translate":
            op.Set(vec(*rng.uniform(-50, 50, 3)))
        elif kind == "scale":
            op.Set(vec(*rng.uniform(0.3, 3, 3)))
        elif kind.startswith("rotate") and len(kind) == len("rotateXYZ"):
            op.Set(vec(*rng.uniform(-180, 180, 3)))
        elif kind.startswith("rotate"):
            op.Set(float(rng.uniform(-180, 180)))
        elif kind == "orient":
            q = rng.normal(size=4)
            q /= np.linalg.norm(q)
            op.Set(Gf.Quatd(q[0], Gf.Vec3d(*q[1:])))
        elif kind == "transform":
            op.Set(Gf.Matrix4d(*_trs(rng).ravel()))


@pytest.mark.parametrize("name", sorted(STACKS))
def test_preserve_keeps_the_shape_and_hits_the_matrix(stage, name):
    """Each shape, fed matrices its own ops produce (so exactly representable)."""
    rng = np.random.default_rng(sum(map(ord, name)))
    prim = _prim(stage, name, STACKS[name])
    source = _prim(stage, f"{name}_source", STACKS[name])
    before = _order(prim)
    for _ in range(5):
        _randomize(source, rng)
        local = _local(source)
        result = author_local(prim, local)
        assert result.fallback is None, result.fallback
        assert result.op_form == "preserve" and _order(prim) == before
        assert np.max(np.abs(_local(prim) - local)) <= 1e-9
        assert result.residual <= 1e-9 and result.float_error is None


def test_preserve_negative_scale_keeps_the_mirrored_axis(stage):
    prim = _prim(stage, "m", STACKS["trs_XYZ"])
    UsdGeom.Xformable(prim).GetOrderedXformOps()[2].Set(Gf.Vec3d(-1, 1, 1))
    rng = np.random.default_rng(3)
    local = _trs(rng, scale_sign=(-1, 1, 1), rotation=matrix_from_euler([5, 10, 15]))
    author_local(prim, local)
    scale = prim.GetAttribute("xformOp:scale").Get()
    assert scale[0] < 0 < scale[1] and scale[2] > 0
    np.testing.assert_allclose(prim.GetAttribute("xformOp:rotateXYZ").Get(), [5, 10, 15], atol=1e-9)
    assert np.max(np.abs(_local(prim) - local)) <= 1e-9


def test_euler_continuity_with_the_current_value(stage):
    prim = _prim(stage, "c", lambda xf: xf.AddRotateXYZOp(DOUBLE).Set(Gf.Vec3d(170, 0, 0)))
    local = np.eye(4)
    local[:3, :3] = matrix_from_euler([190, 0, 0])
    author_local(prim, local)
    np.testing.assert_allclose(prim.GetAttribute("xformOp:rotateXYZ").Get(), [190, 0, 0], atol=1e-9)


def test_single_axis_rotate_holds_its_axis_and_falls_back_otherwise(stage):
    prim = _prim(stage, "z", lambda xf: (xf.AddTranslateOp(DOUBLE), xf.AddRotateZOp(DOUBLE)))
    local = np.eye(4)
    local[:3, :3] = matrix_from_euler([0, 0, 400])
    local[3, :3] = (1, 2, 3)
    result = author_local(prim, local)
    assert result.op_form == "preserve" and result.fallback is None
    assert np.max(np.abs(_local(prim) - local)) <= 1e-9
    local[:3, :3] = matrix_from_euler([30, 0, 10])
    result = author_local(prim, local)
    assert result.op_form == "matrix" and "rotation about Z only" in result.fallback
    assert _order(prim) == ["xformOp:transform"]
    assert np.max(np.abs(_local(prim) - local)) <= 1e-9
    assert not prim.HasAttribute("xformOp:rotateZ"), "the edit layer's unused op specs are removed"


def _sheared() -> np.ndarray:
    """What a rotated child under a non-uniformly scaled parent needs: shear."""
    local = np.eye(4)
    local[:3, :3] = matrix_from_euler([0, 0, 30]) @ np.diag([1, 3, 1])
    local[3, :3] = (4, 5, 6)
    return local


@pytest.mark.parametrize("form", ["preserve", "common"])
def test_shear_falls_back_to_a_matrix_and_says_so(stage, form):
    prim = _prim(stage, "s", STACKS["trs_XYZ"])
    result = author_local(prim, _sheared(), ops=form)
    assert result.op_form == "matrix" and "shear" in result.fallback
    assert _order(prim) == ["xformOp:transform"]
    assert np.max(np.abs(_local(prim) - _sheared())) <= 1e-9


def test_missing_components_are_added_in_place(stage):
    prim = _prim(stage, "t", lambda xf: (xf.AddTranslateOp(DOUBLE).Set(Gf.Vec3d(1, 1, 1)),
                                         xf.AddTranslateOp(DOUBLE, "pivot").Set(Gf.Vec3d(0, 1, 0)),
                                         xf.AddTranslateOp(DOUBLE, "pivot", isInverseOp=True)))
    local = np.eye(4)
    local[:3, :3] = matrix_from_euler([10, 20, 30]) * 2.0
    result = author_local(prim, local)
    assert result.op_form == "preserve" and result.fallback is None
    assert "added xformOp:rotateXYZ, xformOp:scale" in result.notes[0]
    assert _order(prim) == ["xformOp:translate", "xformOp:rotateXYZ", "xformOp:scale", "xformOp:translate:pivot",
                            "!invert!xformOp:translate:pivot"]
    assert np.max(np.abs(_local(prim) - local)) <= 1e-9


def test_a_missing_translate_is_added_outermost(stage):
    prim = _prim(stage, "nt", lambda xf: xf.AddRotateYOp(FLOAT).Set(30.0))
    local = np.eye(4)
    local[:3, :3] = matrix_from_euler([0, 45, 0])
    local[3, :3] = (1, 2, 3)
    result = author_local(prim, local)
    assert result.op_form == "preserve" and _order(prim) == ["xformOp:translate", "xformOp:rotateY"]
    assert prim.GetAttribute("xformOp:translate").GetTypeName() == Sdf.ValueTypeNames.Float3, "the stack used float"
    assert result.float_error is not None and result.float_error < 1e-5


def test_common_form_is_xform_common_api_compatible(stage):
    prim = _prim(stage, "k", lambda xf: xf.AddTransformOp().Set(Gf.Matrix4d(1)))
    rng = np.random.default_rng(11)
    local = _trs(rng)
    result = author_local(prim, local, ops="common", order="ZXY")
    assert result.op_form == "common" and result.fallback is None
    assert _order(prim) == ["xformOp:translate", "xformOp:rotateZXY", "xformOp:scale"]
    api = UsdGeom.XformCommonAPI(prim)
    translate, rotate, scale, pivot, order = api.GetXformVectors(Usd.TimeCode.Default())
    assert order == UsdGeom.XformCommonAPI.RotationOrderZXY
    assert np.allclose(translate, local[3, :3], atol=1e-9)
    assert result.float_error is not None and 0 < result.float_error < 1e-4
    assert np.max(np.abs(_local(prim) - local)) <= 1e-4


def test_common_form_keeps_a_pivot(stage):
    prim = _prim(stage, "p", STACKS["common_pivot"])
    local = _trs(np.random.default_rng(5))
    result = author_local(prim, local, ops="common")
    assert _order(prim) == ["xformOp:translate", "xformOp:translate:pivot", "xformOp:rotateZXY",
                            "xformOp:scale", "!invert!xformOp:translate:pivot"]
    assert tuple(prim.GetAttribute("xformOp:translate:pivot").Get()) == (3, -1, 2)
    assert result.residual <= 1e-4


def test_matrix_form(stage):
    prim = _prim(stage, "x", STACKS["orient"])
    local = _trs(np.random.default_rng(8))
    result = author_local(prim, local, ops="matrix")
    assert result.op_form == "matrix" and result.fallback is None
    assert _order(prim) == ["xformOp:transform"]
    assert np.max(np.abs(_local(prim) - local)) <= 1e-9


def test_float_stack_stays_float_and_reports_the_error(stage):
    prim = _prim(stage, "f", lambda xf: (xf.AddTranslateOp(FLOAT), xf.AddRotateXYZOp(FLOAT), xf.AddScaleOp(FLOAT)))
    local = _trs(np.random.default_rng(2))
    result = author_local(prim, local)
    assert result.op_form == "preserve"
    assert prim.GetAttribute("xformOp:rotateXYZ").GetTypeName() == Sdf.ValueTypeNames.Float3
    assert result.float_error == pytest.approx(np.max(np.abs(_local(prim) - local)))
    assert 0 < result.float_error < 1e-4


def test_reset_xform_stack_is_kept(stage):
    prim = _prim(stage, "r", lambda xf: (xf.SetResetXformStack(True), xf.AddTranslateOp(DOUBLE), xf.AddRotateZOp()))
    author_local(prim, _sheared())
    assert _order(prim) == ["!resetXformStack!", "xformOp:transform"]
    assert UsdGeom.Xformable(prim).GetResetXformStack()


def test_animated_preserve_writes_one_sample_and_keeps_the_others(stage):
    def build(xf):
        t = xf.AddTranslateOp(DOUBLE)
        t.Set(Gf.Vec3d(0, 0, 0), 0)
        t.Set(Gf.Vec3d(10, 0, 0), 10)
        xf.AddRotateXYZOp(DOUBLE).Set(Gf.Vec3d(0, 45, 0))

    prim = _prim(stage, "a", build)
    before = {t: _local(prim, t) for t in (0, 10)}
    local = np.eye(4)
    local[:3, :3] = matrix_from_euler([10, 20, 30])
    local[3, :3] = (7, 8, 9)
    result = author_local(prim, local, time=5)
    assert result.op_form == "preserve"
    for t, m in before.items():
        assert np.max(np.abs(_local(prim, t) - m)) <= 1e-12
    assert np.max(np.abs(_local(prim, 5) - local)) <= 1e-9
    assert prim.GetAttribute("xformOp:rotateXYZ").GetTimeSamples() == [0, 5, 10]


def test_animated_shape_change_bakes_every_sample(stage):
    def build(xf):
        r = xf.AddRotateZOp(DOUBLE)
        for t in (0, 10, 20):
            r.Set(3.0 * t, t)
        xf.AddTranslateOp(DOUBLE).Set(Gf.Vec3d(1, 2, 3))

    prim = _prim(stage, "b", build)
    before = {t: _local(prim, t) for t in (0, 10, 20)}
    result = author_local(prim, _sheared(), time=10)
    assert result.op_form == "matrix" and result.baked_times == (0.0, 20.0)
    assert prim.GetAttribute("xformOp:transform").GetTimeSamples() == [0, 10, 20]
    for t in (0, 20):
        assert np.max(np.abs(_local(prim, t) - before[t])) <= 1e-9
    assert np.max(np.abs(_local(prim, 10) - _sheared())) <= 1e-9


def test_default_write_on_an_animated_prim_is_noted(stage):
    prim = _prim(stage, "n", lambda xf: xf.AddTranslateOp(DOUBLE).Set(Gf.Vec3d(1, 0, 0), 1))
    local = np.eye(4)
    local[3, :3] = (5, 5, 5)
    result = author_local(prim, local)
    assert any("hidden by the samples" in n for n in result.notes)


def test_empty_stack_gets_only_the_ops_it_needs(stage):
    prim = _prim(stage, "e", lambda xf: None)
    local = np.eye(4)
    local[3, :3] = (4, 5, 6)
    result = author_local(prim, local)
    assert result.op_form == "preserve" and result.fallback is None
    assert _order(prim) == ["xformOp:translate"]
    other = _prim(stage, "e2", lambda xf: None)
    local = _trs(np.random.default_rng(6))
    author_local(other, local)
    assert _order(other) == ["xformOp:translate", "xformOp:rotateXYZ", "xformOp:scale"]
    assert np.max(np.abs(_local(other) - local)) <= 1e-9


def test_malformed_stack_is_replaced(stage):
    prim = _prim(stage, "bad", lambda xf: xf.AddTranslateOp(DOUBLE))
    prim.GetAttribute("xformOpOrder").Set(["xformOp:translate", "xformOp:rotateXYZ"])
    local = _trs(np.random.default_rng(7))
    result = author_local(prim, local)
    assert result.op_form == "matrix" and "malformed" in result.fallback
    assert np.max(np.abs(_local(prim) - local)) <= 1e-9


def test_errors(stage):
    scope = UsdGeom.Scope.Define(stage, "/Scope").GetPrim()
    with pytest.raises(TargetError, match="/Scope: not an Xformable"):
        author_local(scope, np.eye(4))
    prim = _prim(stage, "ok", lambda xf: None)
    projective = np.eye(4)
    projective[0, 3] = 1
    with pytest.raises(TargetError, match="affine"):
        author_local(prim, projective)
    with pytest.raises(UsageError, match="op form"):
        author_local(prim, np.eye(4), ops="quaternion")
    assert isinstance(author_local(prim, np.eye(4), ops="matrix"), AuthorResult)


@settings(max_examples=40, deadline=None)
@given(order=st.sampled_from(ORDERS), seed=st.integers(0, 2**31), negative=st.booleans())
def test_preserve_property(tmp_path_factory, order, seed, negative):
    stage = Usd.Stage.CreateInMemory()
    prim = _prim(stage, "h", STACKS[f"trs_{order}"])
    local = _trs(np.random.default_rng(seed), scale_sign=(1, -1, 1) if negative else (1, 1, 1))
    result = author_local(prim, local)
    assert result.op_form == "preserve"
    assert np.max(np.abs(_local(prim) - local)) <= 1e-9


def test_an_op_without_a_value_keyed_at_one_time_keeps_the_other_frames(stage):
    def build(xf):
        xf.AddTranslateOp(DOUBLE)  # no value: the identity
        r = xf.AddRotateZOp(DOUBLE)
        r.Set(0.0, 0)
        r.Set(90.0, 10)

    prim = _prim(stage, "nv", build)
    before = {t: _local(prim, t) for t in (0, 10)}
    local = np.eye(4)
    local[:3, :3] = matrix_from_euler([0, 0, 45])
    local[3, :3] = (1, 2, 3)
    author_local(prim, local, time=5)
    assert prim.GetAttribute("xformOp:translate").GetTimeSamples() == [0, 5, 10]
    for t, m in before.items():
        assert np.max(np.abs(_local(prim, t) - m)) <= 1e-12
    assert np.max(np.abs(_local(prim, 5) - local)) <= 1e-9
