"""author_locals: the same edits and results as author_local prim by prim, on generated
mixed stacks (every op kind, precisions, pivots with !invert!, resets, animation, ops
without a value, stacks held by a weaker layer), written in output and overlay mode;
usd-core evaluates every written stack."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom

from tests.edits.test_author import FLOAT, STACKS, _trs
from usd_xform.edits import EditSession, author_local
from usd_xform.edits import batch as batch_module
from usd_xform.edits.batch import author_locals

HALF = UsdGeom.XformOp.PrecisionHalf
ANIMATED_TIMES = (1.0, 5.0, 9.0)

EXTRA_STACKS = {
    "float_trs": lambda xf: (xf.AddTranslateOp(FLOAT), xf.AddRotateXYZOp(FLOAT), xf.AddScaleOp(FLOAT)),
    "half_trs": lambda xf: (xf.AddTranslateOp(HALF), xf.AddRotateZYXOp(HALF), xf.AddScaleOp(HALF)),
    "float_orient": lambda xf: (xf.AddTranslateOp(FLOAT), xf.AddOrientOp(FLOAT), xf.AddScaleOp(FLOAT)),
    "reset_trs": lambda xf: (xf.SetResetXformStack(True), xf.AddTranslateOp(), xf.AddRotateXZYOp(), xf.AddScaleOp()),
    "rotate_x": lambda xf: (xf.AddTranslateOp(), xf.AddRotateXOp(FLOAT)),
    "rotate_zy": lambda xf: (xf.AddTranslateOp(), xf.AddRotateZOp(), xf.AddRotateYOp(), xf.AddScaleOp()),
    "translate_only": lambda xf: xf.AddTranslateOp(),
    "empty": lambda xf: None,
    "inverted_transform": lambda xf: (xf.AddTranslateOp(opSuffix="pivot").Set(Gf.Vec3d(2, 0, 1)),
                                      xf.AddTransformOp(isInverseOp=True),
                                      xf.AddTranslateOp(opSuffix="pivot", isInverseOp=True)),
    "scale_pivot_between": lambda xf: (xf.AddTranslateOp(), xf.AddRotateXYZOp(),
                                       xf.AddTranslateOp(opSuffix="scalePivot").Set(Gf.Vec3d(1, 2, 3)),
                                       xf.AddScaleOp(), xf.AddTranslateOp(opSuffix="scalePivot", isInverseOp=True)),
}
ALL_STACKS = {**STACKS, **EXTRA_STACKS}


_VECTORS = {"double3": Gf.Vec3d, "float3": Gf.Vec3f, "half3": Gf.Vec3h}
_QUATS = {"quatd": (Gf.Quatd, Gf.Vec3d), "quatf": (Gf.Quatf, Gf.Vec3f), "quath": (Gf.Quath, Gf.Vec3h)}


def _randomize(prim, rng) -> None:
    """Random values, in each attribute's precision, on the unsuffixed ops of ``prim``."""
    for xform_op in UsdGeom.Xformable(prim).GetOrderedXformOps():
        if xform_op.GetName().count(":") > 1:
            continue
        kind = UsdGeom.XformOp.GetOpTypeToken(xform_op.GetOpType())
        attr = xform_op.GetAttr()
        type_name = str(attr.GetTypeName())
        if kind == "transform":
            attr.Set(Gf.Matrix4d(*_trs(rng).ravel()))
        elif kind == "orient":
            q = rng.normal(size=4)
            quat, vec = _QUATS[type_name]
            attr.Set(quat(*(q[:1] / np.linalg.norm(q)), vec(*(q[1:] / np.linalg.norm(q)))))
        elif type_name in _VECTORS:
            low, high = {"translate": (-50, 50), "scale": (0.3, 3)}.get(kind, (-180, 180))
            attr.Set(_VECTORS[type_name](*rng.uniform(low, high, 3)))
        else:
            attr.Set(float(rng.uniform(-180, 180)))


def _build(path, rng) -> list[str]:
    """A layer of prims of every stack shape: static and animated, with values or
    without (an op attribute left unset); ``hidden``: animated, its first op with
    samples only (no default), to be written at the default time."""
    stage = Usd.Stage.CreateNew(str(path))
    paths = []
    for name, build in sorted(ALL_STACKS.items()):
        for variant in ("static", "animated", "unset", "hidden"):
            xf = UsdGeom.Xform.Define(stage, f"/Root/{name}_{variant}")
            build(xf)
            prim = xf.GetPrim()
            _randomize(prim, rng)
            ops = UsdGeom.Xformable(prim).GetOrderedXformOps()
            if variant in ("animated", "hidden") and ops:
                op = ops[0]
                value = op.Get()
                if value is not None:
                    for t in ANIMATED_TIMES[:2]:
                        op.GetAttr().Set(value, Usd.TimeCode(t))
                    if variant == "hidden":
                        op.GetAttr().ClearDefault()
            if variant == "unset" and ops:
                ops[-1].GetAttr().Clear()
            paths.append(prim.GetPath().pathString)
    stage.Save()
    return paths


def _requests(stage, paths, rng):
    """Per prim: the times to write and the local matrices: what its own ops can hold
    (another prim's values), a random TRS (some with a negative scale), or a sheared
    matrix."""
    times, local = [], []
    for k, path in enumerate(paths):
        prim = stage.GetPrimAtPath(path)
        written = list(ANIMATED_TIMES) if path.endswith("_animated") else []
        times.append(written)
        for _ in written or [None]:
            kind = k % 4
            if kind == 3:
                M = _trs(rng)
                M[1, :3] += 0.3 * M[0, :3]  # sheared
            elif kind == 2:
                M = _trs(rng, scale_sign=(-1, 1, 1))
            else:
                M = np.array(UsdGeom.Xformable(prim).GetLocalTransformation(Usd.TimeCode.Default()))
                M[3, :3] += rng.uniform(-5, 5, 3)
                if kind == 1:
                    M = _trs(rng)
            M[:, 3] = (0, 0, 0, 1)  # an inverted matrix op evaluates with rounding there
            local.append(M)
    return times, np.array(local)


def _layer_content(layer: Sdf.Layer) -> dict:
    """Every attribute spec of the layer: type, default, samples."""
    content = {}

    def visit(path):
        if path.IsPropertyPath():
            spec = layer.GetAttributeAtPath(path)
            if spec is not None:
                samples = {t: layer.QueryTimeSample(path, t) for t in layer.ListTimeSamplesForPath(path)}
                content[path.pathString] = (str(spec.typeName), spec.default if spec.HasDefaultValue() else None,
                                            samples)

    layer.Traverse(Sdf.Path.absoluteRootPath, visit)
    return content


def _numbers(value) -> np.ndarray:
    if value is None:
        return np.zeros(0)
    if isinstance(value, (Gf.Quatd, Gf.Quatf, Gf.Quath)):
        return np.array([value.GetReal(), *value.GetImaginary()])
    if isinstance(value, (str, Sdf.Path)) or hasattr(value, "__iter__") and value and isinstance(list(value)[0], str):
        return np.array([hash(str(v)) for v in value], dtype=float)
    try:
        return np.array(value, dtype=float).ravel()
    except (TypeError, ValueError):  # a value block, an asset path, a dictionary ...
        return np.array([hash(repr(value))], dtype=float)


def _same_layers(a: Sdf.Layer, b: Sdf.Layer, keep=None) -> None:
    """The attribute specs of ``a`` and ``b`` agree (those whose path ``keep`` accepts)."""
    ca, cb = _layer_content(a), _layer_content(b)
    if keep is not None:
        ca, cb = ({k: v for k, v in c.items() if keep(k)} for c in (ca, cb))
    assert ca.keys() == cb.keys()
    for path in ca:
        (ta, da, sa), (tb, db, sb) = ca[path], cb[path]
        assert ta == tb, path
        if path.endswith("xformOpOrder"):
            assert list(da) == list(db), path
            continue
        np.testing.assert_allclose(_numbers(da), _numbers(db), rtol=1e-9, atol=1e-9, err_msg=path)
        assert sa.keys() == sb.keys(), path
        for t in sa:
            np.testing.assert_allclose(_numbers(sa[t]), _numbers(sb[t]), rtol=1e-9, atol=1e-9, err_msg=f"{path} @ {t}")


def _same_results(per_prim, batched) -> None:
    for one, other in zip(per_prim, batched, strict=True):
        for x, y in zip(one, other, strict=True):
            assert (x.op_form, x.ops, x.fallback, x.baked_times, x.notes) == (y.op_form, y.ops, y.fallback, y.baked_times, y.notes)
            assert abs(x.residual - y.residual) <= 1e-9
            assert (x.float_error is None) == (y.float_error is None)
            if x.float_error is not None:
                assert abs(x.float_error - y.float_error) <= 1e-9


@pytest.mark.parametrize("mode,ops", [("output", "preserve"), ("overlay", "preserve"), ("output", "common"),
                                      ("overlay", "matrix")])
def test_batch_matches_author_local(tmp_path, mode, ops, monkeypatch):
    monkeypatch.setattr(batch_module, "CHUNK", 7)  # several chunks, groups split across them
    rng = np.random.default_rng(7)
    source = tmp_path / "mixed.usda"
    paths = _build(source, rng)
    one = EditSession.open(source, mode, tmp_path / f"one.{mode}.usda")
    other = EditSession.open(source, mode, tmp_path / f"batch.{mode}.usda")
    times, local = _requests(one.stage, paths, rng)

    per_prim, row = [], 0
    for path, written in zip(paths, times):
        prim = one.stage.GetPrimAtPath(path)
        per_prim.append([author_local(prim, local[row + j], time=t, ops=ops, times=written)
                         for j, t in enumerate(written or [None])])
        row += max(1, len(written))
    batched = author_locals([other.stage.GetPrimAtPath(p) for p in paths], times, local, ops=ops)

    _same_results(per_prim, batched)
    _same_layers(one.stage.GetEditTarget().GetLayer(), other.stage.GetEditTarget().GetLayer())
    # usd-core: each written time evaluates to its request within the residual reported
    row = 0
    for path, written, results in zip(paths, times, batched):
        xformable = UsdGeom.Xformable(other.stage.GetPrimAtPath(path))
        residual = max(r.residual for r in results)
        if all(r.float_error is None for r in results):
            assert residual <= 1e-8, path
        for j, t in enumerate(written or [None]):
            evaluated = np.array(xformable.GetLocalTransformation(Usd.TimeCode.Default() if t is None else t))
            assert np.max(np.abs(evaluated - local[row + j])) <= residual + 1e-12, path
        row += max(1, len(written))


@pytest.mark.parametrize("mode", ["output", "overlay"])
def test_batch_writes_most_prims_in_the_batch(tmp_path, monkeypatch, mode):
    """The plain case (a stack that holds the matrix) does not go through author_local,
    nor does a time-sampled stack written at the default time (its values; or, where
    the stack cannot hold the matrix, the transform op with its samples baked in:
    replacing the stack in output mode, after it in an overlay)."""
    rng = np.random.default_rng(3)
    source = tmp_path / "mixed.usda"
    paths = _build(source, rng)
    session = EditSession.open(source, mode, tmp_path / "out.usda")
    times, local = _requests(session.stage, paths, rng)
    calls = []
    monkeypatch.setattr(batch_module, "author_local", lambda prim, *a, **k: calls.append(prim) or author_local(prim, *a, **k))
    author_locals([session.stage.GetPrimAtPath(p) for p in paths], times, local)
    plain = [p for k, p in enumerate(paths) if k % 4 == 0 and not p.endswith("_unset")]
    called = {prim.GetPath().pathString for prim in calls}
    assert len(called) < len(paths)
    assert not called & {p for p in plain if "empty" not in p and "translate_only" not in p and "_animated" not in p}
    # a time-sampled stack written at the default time: solved, or given its transform op, in the batch
    hidden = {p for k, p in enumerate(paths) if p.endswith("_hidden") and k % 4 in (0, 3)
              and not any(name in p for name in ("empty", "translate_only", "rotate_x", "rotate_zy"))}
    assert hidden and not called & hidden


def test_batch_rejects_what_author_local_rejects(tmp_path):
    stage = Usd.Stage.CreateInMemory()
    prim = UsdGeom.Xform.Define(stage, "/A").GetPrim()
    scope = stage.DefinePrim("/S", "Scope")
    bad = np.eye(4)
    bad[0, 3] = 1.0
    with pytest.raises(Exception, match="finite affine"):
        author_locals([prim], [[]], bad[None])
    with pytest.raises(Exception, match="not an Xformable"):
        author_locals([scope], [[]], np.eye(4)[None])
    with pytest.raises(ValueError, match="local matrices"):
        author_locals([prim], [[1.0, 2.0]], np.eye(4)[None])
