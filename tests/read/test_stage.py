"""read_stage / evaluate_stack against usd-core: corpus files and generated stacks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pxr import Gf, Sdf, Usd, UsdGeom

from tests.conftest import corpus_params
from usd_xform.read import evaluate_stack, open_stage, read_op_stack, read_stage
from usd_xform.xmath import worlds_from_locals

from .stages import (
    OP_KINDS,
    ROTATE3,
    add_op,
    assert_close,
    gf_local,
    gf_locals,
    gf_worlds,
    precisions_of,
    random_hierarchy,
    random_stack,
)


def check_against_usd(xforms, times) -> None:
    """Locals, worlds and numpy-evaluated stacks equal usd-core's at each time."""
    for time in times:
        expected_local = gf_locals(xforms.prims, time)
        assert_close(xforms.local(time), expected_local, what=f"local at {time}")
        assert_close(xforms.world(time), gf_worlds(xforms.prims, time), what=f"world at {time}")
        evaluated = np.array([evaluate_stack(xforms.stacks[i], time) for i in range(len(xforms))]).reshape(-1, 4, 4)
        assert_close(evaluated, expected_local, what=f"evaluate_stack at {time}")


@pytest.mark.corpus
@pytest.mark.parametrize("path", corpus_params())
def test_corpus_file_agrees_with_usd_core(path):
    stage = open_stage(path)
    xforms = read_stage(stage)
    expected = [p for p in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies())
                if p.IsA(UsdGeom.Xformable)]
    assert xforms.paths == [p.GetPath().pathString for p in expected]
    assert len(xforms.prims) > 0
    for i, prim in enumerate(expected):
        assert xforms.resets[i] == UsdGeom.Xformable(prim).GetResetXformStack()
        expected_times = UsdGeom.Xformable(prim).GetTimeSamples()
        assert xforms.sample_times[i].tolist() == list(expected_times)
    check_against_usd(xforms, [None, *xforms.times.tolist()])


def test_every_op_kind_precision_and_inverse():
    stage = Usd.Stage.CreateInMemory()
    rng = np.random.default_rng(7)
    count = 0
    for op_type in OP_KINDS:
        for precision in precisions_of(op_type):
            for inverse in (False, True):
                xform = UsdGeom.Xform.Define(stage, f"/{op_type}_{precision}_{int(inverse)}")
                add_op(xform, rng, "translate")
                add_op(xform, rng, op_type, precision, "x", inverse=inverse, samples=(1.0, 3.0))
                count += 1
    xforms = read_stage(stage)
    assert len(xforms) == count
    for i, stack in enumerate(xforms.stacks):
        op_type, precision, inverse = xforms.paths[i][1:].rsplit("_", 2)
        op = stack.ops[1]
        assert (op.op_type, op.precision, op.inverse, op.suffix) == (op_type, precision, inverse == "1", "x")
        assert op.attr_name == f"xformOp:{op_type}:x"
        assert op.token == ("!invert!" if inverse == "1" else "") + op.attr_name
    check_against_usd(xforms, [None, 1.0, 2.0, 3.0])


@pytest.mark.parametrize("order", ROTATE3)
def test_rotate_orders_as_usd_core(order):
    stage = Usd.Stage.CreateInMemory()
    xform = UsdGeom.Xform.Define(stage, "/A")
    xform.AddXformOp(OP_KINDS[order]).Set(Gf.Vec3f(30.0, -70.0, 115.0))
    xforms = read_stage(stage)
    assert_close(xforms.local(), gf_locals(xforms.prims, None))


@pytest.mark.parametrize("seed", range(6))
def test_random_hierarchies(seed):
    stage = Usd.Stage.CreateInMemory()
    rng = np.random.default_rng(seed)
    made = random_hierarchy(stage, rng, 40)
    xforms = read_stage(stage)
    assert sorted(xforms.paths) == sorted(["/World", *made])
    for i, parent in enumerate(xforms.parent_index):  # nearest Xformable ancestor, listed first
        ancestors = [a for a in Sdf.Path(xforms.paths[i]).GetAncestorsRange() if a.pathString in made or a == "/World"]
        expected = ancestors[1].pathString if len(ancestors) > 1 else None
        assert (xforms.paths[parent] if parent >= 0 else None) == expected
        assert parent < i
    check_against_usd(xforms, [None, *xforms.times.tolist(), 1.7, 100.0])
    for time in xforms.times.tolist():  # only animated subtrees are recomputed: same numbers
        full = worlds_from_locals(xforms.local(time), xforms.parent_index, xforms.resets)
        np.testing.assert_array_equal(xforms.world(time), full)
    prims = [stage.GetPrimAtPath(path) for path in xforms.paths]
    for time in [None, *xforms.times.tolist(), 1.7]:  # some rows, unsorted and repeated: as usd-core computes them
        rows = rng.integers(0, len(xforms), size=25)
        assert_close(xforms.local_of(rows, time), gf_locals([prims[i] for i in rows], time), what=f"local_of at {time}")
        assert_close(xforms.world_of(rows, time), gf_worlds([prims[i] for i in rows], time), what=f"world_of at {time}")
        np.testing.assert_array_equal(xforms.local_of(rows, time), xforms.local(time)[rows])
        np.testing.assert_array_equal(xforms.world_of(rows, time), xforms.world(time)[rows])


def test_parents_skip_scopes_and_untyped_prims():
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.Xform.Define(stage, "/A").AddTranslateOp().Set((1.0, 0.0, 0.0))
    UsdGeom.Scope.Define(stage, "/A/S")
    stage.DefinePrim("/A/S/U")
    UsdGeom.Xform.Define(stage, "/A/S/U/B").AddScaleOp().Set((2.0, 2.0, 2.0))
    UsdGeom.Xform.Define(stage, "/A/S/U/B/C").AddTranslateOp().Set((0.0, 1.0, 0.0))
    UsdGeom.Xform.Define(stage, "/D")
    xforms = read_stage(stage)
    assert xforms.paths == ["/A", "/A/S/U/B", "/A/S/U/B/C", "/D"]
    assert xforms.parent_index.tolist() == [-1, 0, 1, -1]
    assert np.all(xforms.parent_index < np.arange(len(xforms)))
    np.testing.assert_allclose(xforms.world()[2][3], [1.0, 2.0, 0.0, 1.0])
    assert xforms.index("/A/S/U/B/C") == 2


def test_reset_xform_stack_ignores_parent():
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.Xform.Define(stage, "/A").AddTranslateOp().Set((5.0, 0.0, 0.0))
    child = UsdGeom.Xform.Define(stage, "/A/B")
    child.AddRotateZOp().Set(90.0)
    child.SetResetXformStack(True)
    xforms = read_stage(stage)
    assert xforms.resets.tolist() == [False, True]
    assert xforms.stacks[1].reset
    assert_close(xforms.world()[1], xforms.local()[1])
    check_against_usd(xforms, [None])


def test_instance_proxies_are_read():
    stage = Usd.Stage.CreateInMemory()
    rng = np.random.default_rng(3)
    proto = UsdGeom.Xform.Define(stage, "/Proto")
    random_stack(proto, rng, 2, animated=0.0)
    random_stack(UsdGeom.Xform.Define(stage, "/Proto/Part"), rng, 3)
    random_stack(UsdGeom.Xform.Define(stage, "/Proto/Part/Leaf"), rng, 2)
    stage.GetPrimAtPath("/Proto").SetSpecifier(Sdf.SpecifierClass)
    for k in range(3):
        inst = UsdGeom.Xform.Define(stage, f"/World/inst{k}")
        inst.AddTranslateOp().Set((float(k), 0.0, 0.0))
        inst.GetPrim().GetReferences().AddInternalReference("/Proto")
        inst.GetPrim().SetInstanceable(True)
    xforms = read_stage(stage)
    assert "/World/inst2/Part/Leaf" in xforms.paths
    proxies = [p for p in xforms.prims if p.IsInstanceProxy()]
    assert len(proxies) == 6
    check_against_usd(xforms, [None, *xforms.times.tolist()])


@pytest.mark.parametrize("eager", [False, True])
def test_sample_times_default_authored_and_rereads(eager):
    stage = Usd.Stage.CreateInMemory()
    rng = np.random.default_rng(1)
    static = UsdGeom.Xform.Define(stage, "/Static")
    add_op(static, rng, "translate")
    both = UsdGeom.Xform.Define(stage, "/Both")
    add_op(both, rng, "rotateX", samples=(0.0, 4.0))  # a default and samples
    only = UsdGeom.Xform.Define(stage, "/OnlySamples")
    add_op(only, rng, "translate")
    add_op(only, rng, "orient", samples=(2.0, 4.0, 6.0), default=False)
    unused = UsdGeom.Xform.Define(stage, "/UnusedSampled")
    unused.GetPrim().CreateAttribute("xformOp:translate:spare", Sdf.ValueTypeNames.Double3).Set((1, 2, 3), 9.0)
    xforms = read_stage(stage, samples=eager)  # found in the locals' pass, or on first use
    assert (xforms._sample_times is not None) == eager
    assert [t.tolist() for t in xforms.sample_times] == [[], [0.0, 4.0], [2.0, 4.0, 6.0], []]
    assert xforms.default_authored.tolist() == [True, True, False, True]
    assert xforms.animated.tolist() == [1, 2]
    assert xforms.times.tolist() == [0.0, 2.0, 4.0, 6.0]
    assert xforms.stacks[3].unused == ["xformOp:translate:spare"]
    # usd-core evaluates the sample-only orient as identity at the default time
    assert_close(xforms.local()[2][:3, :3], np.eye(3))
    assert xforms.local() is xforms.local(None)
    with pytest.raises(ValueError):
        xforms.local()[0, 0, 0] = 2.0  # read-only
    check_against_usd(xforms, [None, 0.0, 3.0, 4.0, 6.0])
    again = xforms.local(3.0)  # built anew from the kept animated rows, equal and read-only
    assert again is not xforms.local(3.0) and np.array_equal(again, xforms.local(3.0))
    assert not again.flags.writeable and not xforms.world(3.0).flags.writeable
    np.testing.assert_array_equal(again[[0, 3]], xforms.local()[[0, 3]])  # static prims: their default


def test_static_stage_skips_sample_discovery():
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.Xform.Define(stage, "/A").AddTranslateOp().Set((1.0, 2.0, 3.0))
    xforms = read_stage(stage, times=[5.0])
    assert xforms.sample_times[0].size == 0
    assert_close(xforms.local(5.0), xforms.local())


def test_unknown_op_type_attribute_falls_back_to_numpy(tmp_path):
    """usd-core raises for an xformOpOrder naming an attribute of an unknown op type;
    the reader evaluates the ops usd-core would use and reports the token."""
    path = tmp_path / "unknown.usda"
    path.write_text("""#usda 1.0
def Xform "A" {
    double3 xformOp:translate = (1, 2, 3)
    float xformOp:rotateZ.timeSamples = {1: 30, 2: 60}
    double3 xformOp:foo:bar = (1, 1, 1)
    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:foo:bar", "xformOp:rotateZ"]
}
def Xform "B" {
    double3 xformOp:translate = (1, 0, 0)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
""")
    stage = open_stage(path)
    xforms = read_stage(stage)
    assert [i.kind for i in xforms.stacks[0].issues] == ["unknown-op-token"]
    assert xforms.sample_times[0].tolist() == [1.0, 2.0]
    expected = np.eye(4)
    expected[3, :3] = [1, 2, 3]
    assert_close(xforms.local()[0], expected)
    rz = np.array(Gf.Matrix4d().SetRotate(Gf.Rotation(Gf.Vec3d(0, 0, 1), 45.0)))
    assert_close(xforms.local(1.5)[0], rz @ expected)
    assert_close(xforms.world(1.5)[1], gf_local(xforms.prims[1], 1.5))


def test_op_values_batched():
    stage = Usd.Stage.CreateInMemory()
    rng = np.random.default_rng(5)
    a = UsdGeom.Xform.Define(stage, "/A")
    add_op(a, rng, "translate")
    add_op(a, rng, "orient", "float", samples=(1.0, 2.0))
    b = UsdGeom.Xform.Define(stage, "/B")
    add_op(b, rng, "orient", "half", samples=(3.0,), default=False)
    add_op(b, rng, "transform")
    add_op(b, rng, "rotateZXY", samples=(0.0, 1.0, 5.0), default=False)
    xforms = read_stage(stage)

    orient = xforms.op_values("orient")
    assert orient.values.shape == (4, 4)
    assert orient.prim_index.tolist() == [0, 0, 0, 1]
    assert orient.op_index.tolist() == [1, 1, 1, 0]
    assert np.isnan(orient.time[0]) and orient.time[1:].tolist() == [1.0, 2.0, 3.0]
    for row in range(len(orient)):
        op = xforms.stacks[orient.prim_index[row]].ops[orient.op_index[row]]
        time = None if np.isnan(orient.time[row]) else orient.time[row]
        value = op.attribute.Get(Usd.TimeCode.Default() if time is None else time)
        assert orient.values[row].tolist() == [value.GetReal(), *value.GetImaginary()]  # as authored
    assert xforms.op_values("transform").values.shape == (1, 4, 4)
    euler = xforms.op_values("rotateZXY")
    assert euler.values.shape == (3, 3) and euler.time.tolist() == [0.0, 1.0, 5.0]
    assert xforms.op_values("translate").values.shape == (1, 3)
    assert len(xforms.op_values("scale")) == 0

    rows = list(xforms.iter_op_values(samples=False))
    assert [(r.prim_index, r.op_index, r.time) for r in rows] == [(0, 0, None), (0, 1, None), (1, 1, None)]


def test_read_op_stack_of_plain_prims():
    stage = Usd.Stage.CreateInMemory()
    scope = UsdGeom.Scope.Define(stage, "/S").GetPrim()
    stack = read_op_stack(scope)
    assert (stack.ops, stack.order, stack.reset, stack.issues, stack.unused) == ([], [], False, [], [])
    assert_close(evaluate_stack(stack), np.eye(4))


def test_spline_valued_op_beside_sampled_ops():
    from pxr import Ts

    stage = Usd.Stage.CreateInMemory()
    xform = UsdGeom.Xform.Define(stage, "/A")
    xform.AddTranslateOp().Set((1.0, 2.0, 3.0), 4.0)
    spline = Ts.Spline("double")
    for t, v in ((0.0, 10.0), (10.0, 90.0)):
        knot = Ts.Knot()
        knot.SetTime(t)
        knot.SetValue(v)
        knot.SetNextInterpolation(Ts.InterpLinear)
        spline.SetKnot(knot)
    xform.AddRotateXOp(UsdGeom.XformOp.PrecisionDouble).GetAttr().SetSpline(spline)
    xforms = read_stage(stage)
    assert xforms.sample_times[0].tolist() == [0.0, 4.0, 10.0]
    assert not xforms.default_authored[0]
    check_against_usd(xforms, [None, 0.0, 4.0, 5.0, 10.0])


@settings(max_examples=30, deadline=None)
@given(
    ops=st.lists(st.tuples(st.sampled_from(sorted(OP_KINDS)), st.integers(0, 2), st.booleans(), st.booleans()),
                 max_size=6),
    seed=st.integers(0, 2**32 - 1),
    reset=st.booleans(),
)
def test_any_stack_agrees_with_usd_core(ops, seed, reset):
    """Any sequence of (op type, precision, inverse, animated) under an animated parent."""
    rng = np.random.default_rng(seed)
    stage = Usd.Stage.CreateInMemory()
    parent = UsdGeom.Xform.Define(stage, "/P")
    add_op(parent, rng, "scale", samples=(1.0,))
    add_op(parent, rng, "rotateXYZ")
    xform = UsdGeom.Xform.Define(stage, "/P/S/X")
    UsdGeom.Scope.Define(stage, "/P/S")
    for k, (op_type, precision, inverse, animated) in enumerate(ops):
        choices = precisions_of(op_type)
        add_op(xform, rng, op_type, choices[precision % len(choices)], f"op{k}", inverse=inverse,
               samples=(0.0, 3.0) if animated else ())
    xform.SetResetXformStack(reset)
    xforms = read_stage(stage)
    assert xforms.paths == ["/P", "/P/S/X"] and xforms.parent_index.tolist() == [-1, 0]
    assert [op.op_type for op in xforms.stacks[1].ops] == [op_type for op_type, *_ in ops]
    check_against_usd(xforms, [None, 0.0, 1.0, 2.0, 3.0])


def test_cached_times_stay_within_the_byte_budget(monkeypatch):
    """Many times read in turn: only the animated prims' rows are kept per time, at
    most the budget's worth of them, and every re-read still agrees with usd-core."""
    from usd_xform.read import xforms as module

    stage = Usd.Stage.CreateInMemory()
    random_hierarchy(stage, np.random.default_rng(3), 60)
    xforms = read_stage(stage)
    assert 0 < len(xforms.animated) < len(xforms)
    one_time = len(xforms.animated) * 16 * 8
    monkeypatch.setattr(module, "_CACHED_BYTES", 2 * one_time)
    times = [float(t) for t in range(1, 7)]
    for time in times + times[:2]:
        assert_close(xforms.world(time), gf_worlds(xforms.prims, time), what=f"world at {time}")
        assert_close(xforms.local(time), gf_locals(xforms.prims, time), what=f"local at {time}")
        assert sum(v.nbytes for v in xforms._locals.values()) <= 2 * one_time
        assert all(len(v) == len(xforms.animated) for v in xforms._locals.values())
        assert all(len(v) < len(xforms) for v in xforms._worlds.values())
