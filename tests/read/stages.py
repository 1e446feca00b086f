"""Generated stages for the reader tests, and usd-core as the oracle."""

from __future__ import annotations

import numpy as np
from pxr import Gf, Usd, UsdGeom, Vt

XformOp = UsdGeom.XformOp
#: op type name -> UsdGeom.XformOp.Type, for every type usd-core knows.
OP_KINDS = {XformOp.GetOpTypeToken(t): t for t in XformOp.Type.allValues if t != XformOp.TypeInvalid}
PRECISIONS = {"half": XformOp.PrecisionHalf, "float": XformOp.PrecisionFloat, "double": XformOp.PrecisionDouble}
ROTATE3 = ["rotateXYZ", "rotateXZY", "rotateYXZ", "rotateYZX", "rotateZXY", "rotateZYX"]


def precisions_of(op_type: str) -> list[str]:
    """The precisions an op type can be authored in (transform: double only)."""
    return ["double"] if op_type == "transform" else list(PRECISIONS)


def random_value(rng: np.random.Generator, op_type: str):
    """A random, well-conditioned value of an op type, as a Python/Gf value."""
    if op_type == "transform":
        M = np.eye(4)
        M[:3, :3] = rng.normal(size=(3, 3)) + 2.0 * np.eye(3)
        M[3, :3] = rng.uniform(-10, 10, 3)
        return Gf.Matrix4d(M.tolist())
    if op_type == "orient":
        q = rng.normal(size=4)
        q *= rng.choice([1.0, 1.0, 0.5, 2.0]) / np.linalg.norm(q)  # some non-unit quaternions
        return Gf.Quatd(float(q[0]), Gf.Vec3d(*q[1:].tolist()))
    scalar = op_type[-1] in "XYZ" and not op_type.startswith("rotate") or op_type in ("rotateX", "rotateY", "rotateZ")
    size = () if scalar else (3,)
    if op_type.startswith("scale"):
        value = rng.uniform(0.3, 3.0, size) * rng.choice([-1.0, 1.0], size)
    elif op_type.startswith("rotate"):
        value = rng.uniform(-400.0, 400.0, size)
    else:
        value = rng.uniform(-10.0, 10.0, size)
    return float(value) if scalar else Gf.Vec3d(*value.tolist())


def cast_value(attribute: Usd.Attribute, value):
    """``value`` converted to the attribute's own value type (Vec3h, Quatf, ...)."""
    cls = attribute.GetTypeName().type.pythonClass
    if cls is None or isinstance(value, float):
        return value
    if isinstance(value, Gf.Quatd):
        return cls(value.GetReal(), *value.GetImaginary())
    return cls(value)


def add_op(xform: UsdGeom.Xformable, rng, op_type: str, precision: str = "double", suffix: str = "",
           inverse: bool = False, samples: tuple[float, ...] = (), default: bool = True) -> UsdGeom.XformOp:
    """Append one op (creating its attribute if needed) with a random default and samples."""
    op = xform.AddXformOp(OP_KINDS[op_type], PRECISIONS[precision], suffix, inverse)
    attribute = op.GetAttr()
    if default and not attribute.HasAuthoredValue():
        attribute.Set(cast_value(attribute, random_value(rng, op_type)))
    for t in samples:
        attribute.Set(cast_value(attribute, random_value(rng, op_type)), Usd.TimeCode(t))
    return op


def random_stack(xform: UsdGeom.Xformable, rng, length: int, animated: float = 0.3, prefix: str = "s") -> None:
    """A random op stack on ``xform``: any op kind, precision, suffix, pivots with
    ``!invert!``, some ops time-sampled (with or without a default)."""
    names = list(OP_KINDS)
    for k in range(length):
        op_type = names[rng.integers(len(names))]
        precision = precisions_of(op_type)[rng.integers(len(precisions_of(op_type)))]
        samples = tuple(sorted(rng.choice([-2.0, 0.0, 1.0, 2.5, 7.0, 12.0], rng.integers(1, 4), replace=False))) \
            if rng.random() < animated else ()
        if op_type == "translate" and rng.random() < 0.3:  # a pivot pair around the rest
            add_op(xform, rng, "translate", precision, f"{prefix}pivot{k}")
            random_stack(xform, rng, 1, animated, prefix=f"{prefix}{k}in")
            add_op(xform, rng, "translate", precision, f"{prefix}pivot{k}", inverse=True)
            continue
        add_op(xform, rng, op_type, precision, f"{prefix}{k}", inverse=rng.random() < 0.2,
               samples=samples, default=not samples or rng.random() < 0.5)


def random_hierarchy(stage: Usd.Stage, rng, count: int, root: str = "/World") -> list[str]:
    """Xforms (random stacks, some resets) with Scopes and untyped prims in between."""
    UsdGeom.Xform.Define(stage, root)
    parents = [root]
    made = []
    for i in range(count):
        parent = parents[rng.integers(len(parents))]
        kind = rng.random()
        if kind < 0.15:
            path = f"{parent}/scope{i}"
            UsdGeom.Scope.Define(stage, path)
        elif kind < 0.2:
            path = f"{parent}/untyped{i}"
            stage.DefinePrim(path)
        else:
            path = f"{parent}/x{i}"
            xform = UsdGeom.Xform.Define(stage, path)
            random_stack(xform, rng, int(rng.integers(0, 5)))
            if rng.random() < 0.1:
                xform.SetResetXformStack(True)
            made.append(path)
        parents.append(path)
    return made


def gf_local(prim: Usd.Prim, time: float | None) -> np.ndarray:
    """usd-core's local matrix (GetLocalTransformation), (4, 4)."""
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    return np.array(UsdGeom.Xformable(prim).GetLocalTransformation(code))


def gf_locals(prims, time: float | None) -> np.ndarray:
    """usd-core's local matrices of ``prims`` (through XformCache), (N, 4, 4)."""
    cache = UsdGeom.XformCache(Usd.TimeCode.Default() if time is None else Usd.TimeCode(time))
    return np.asarray(Vt.Matrix4dArray([cache.GetLocalTransformation(p)[0] for p in prims])).reshape(-1, 4, 4)


def gf_worlds(prims, time: float | None) -> np.ndarray:
    """usd-core's world matrices (XformCache.GetLocalToWorldTransform), (N, 4, 4)."""
    cache = UsdGeom.XformCache(Usd.TimeCode.Default() if time is None else Usd.TimeCode(time))
    return np.asarray(Vt.Matrix4dArray([cache.GetLocalToWorldTransform(p) for p in prims])).reshape(-1, 4, 4)


def assert_close(actual: np.ndarray, expected: np.ndarray, rtol: float = 1e-12, what: str = "") -> None:
    """|actual - expected| <= rtol * max(1, |expected|) elementwise-max, per matrix."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert actual.shape == expected.shape, (what, actual.shape, expected.shape)
    if actual.size == 0:
        return
    scale = np.maximum(1.0, np.abs(expected).max(axis=(-1, -2), keepdims=True))
    error = np.abs(actual - expected) / scale
    worst = np.unravel_index(np.argmax(error), error.shape)
    assert error.max() <= rtol, f"{what}: error {error.max():.3g} at {worst[:-2]}"
