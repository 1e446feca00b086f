"""Author a local matrix on a prim's op stack: :func:`author_local`.

Three forms (``ops=``):

``preserve``
    Keep the prim's op stack shape and solve the values of its *free* ops so that the
    stack evaluates to the requested local matrix exactly.  Free ops are the
    unsuffixed ``translate``, ``scale``, rotation (one ``rotateABC``, one ``orient``,
    or up to three adjacent single-axis ``rotateX/Y/Z``) and ``transform`` ops whose
    attribute appears once in xformOpOrder (``!invert!`` allowed).  Every other op
    (pivots such as ``translate:pivot`` and their ``!invert!`` partners, suffixed
    offsets such as ``rotateXYZ:rotateAxis``, ``transform:shear``) keeps its value,
    and the solve works around it.  An unsuffixed ``transform`` op, when present, is
    the only free op and takes the matrix that the fixed ops around it require.
``common``
    An XformCommonAPI-compatible stack: ``translate``, ``translate:pivot`` (kept when
    the prim has a pivot), ``rotateABC`` (the prim's own order, else ``order``, else
    XYZ), ``scale``, ``!invert!translate:pivot``, in XformCommonAPI's precisions
    (``double3`` translate, ``float3`` pivot, rotate and scale: XformCommonAPI reads
    no other), so :attr:`AuthorResult.float_error` reports the float rounding.
``matrix``
    A single ``xformOp:transform``.

When the stack lacks a free translate, rotation or scale op that the matrix needs
(an empty stack, a stack of pivots only, a rotate without a scale), ``preserve`` adds
it (translate outermost, ``rotateXYZ`` after the translate, scale after the rotation)
and says so in :attr:`AuthorResult.notes`.  When the requested local is still not
exactly representable (it needs shear, a single-axis rotate cannot hold the
rotation, the stack is malformed or of a shape the solver does not know), the prim
gets a single ``xformOp:transform`` and :attr:`AuthorResult.fallback` says why.
Shear is never dropped.  ``!resetXformStack!`` is always kept.

Layers: a stronger layer (an overlay, or a root layer over the sublayer or reference
that defines the prim) cannot remove an op attribute that a weaker layer holds; a
stack replaced there would leave the old ops authored but unused.  So when a
``preserve`` fallback meets such a stack, the stack keeps its ops (with their values)
and gets an innermost ``xformOp:transform`` (``xformOp:transform:remainder`` if that
name is taken) holding what they cannot; only when that op cannot reach the matrix
either (singular or projective ops) is the stack replaced.  An explicitly requested
``common`` or ``matrix`` form is written as asked; the weaker layers' ops it drops
stay authored, unused (``unused-op`` reports them), and :attr:`AuthorResult.notes`
names them.

Precision: values are solved in double and written in the precision of the
attribute (``float``/``half`` attributes stay so, and the error that introduces is
reported in :attr:`AuthorResult.float_error`); added ops are double unless the
stack already used float; ``transform`` is always double.

Time: ``time=None`` writes default values; a number writes a time sample and leaves
every other time alone.  Values go through :func:`usd_xform.edits.set_value`: on a
layer above the one that holds the ops' samples (an overlay, a root layer over a
sublayer or reference) the samples are first copied into the edit layer, so that
neither the new sample nor a default written there hides them; a static attribute
that must change at one time code is first given samples holding its old value at
the prim's other sample times and at ``times``, so that those frames are unchanged.
A caller writing a prim time by time passes every time it will write as ``times``:
each then keeps its own value until written, and no sample written at one time
stands in for another (a static prim keyed at its first time would otherwise take
that value at every frame).  When the stack changes shape (``common``/``matrix`` on a
differently shaped stack, or a fallback) every existing sample, the authored
default and ``times`` are baked into the new shape (:attr:`AuthorResult.baked_times`
lists the existing ones).

Conventions: row vectors, xformOpOrder ``[A, B, C]`` evaluates to ``C @ B @ A``
(see :mod:`usd_xform.conventions`).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field, replace

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom

from usd_xform.edits.values import set_value, times_array
from usd_xform.errors import TargetError, UsageError
from usd_xform.read import OpStack, read_op_stack
from usd_xform.xmath import (
    cancelled_inverse_pairs,
    compose_ops,
    euler_from_matrix,
    matrix_metrics,
    op_matrix,
    quaternion_from_matrix,
)

__all__ = ["AuthorResult", "OP_FORMS", "author_local"]

#: The forms :func:`author_local` can write.
OP_FORMS = ("preserve", "common", "matrix")
#: Relative tolerance for "exactly representable": the solved stack must evaluate to
#: the requested matrix within ``EXACT_TOLERANCE * max(1, max|local|)``.
EXACT_TOLERANCE = 1e-9

_ROTATE_ABC = {"rotateXYZ", "rotateXZY", "rotateYXZ", "rotateYZX", "rotateZXY", "rotateZYX"}
_ROTATE_AXIS = {"rotateX": 0, "rotateY": 1, "rotateZ": 2}
_FREE_TYPES = {"translate", "scale", "orient", "transform"} | _ROTATE_ABC | set(_ROTATE_AXIS)
#: The value of each free op type that evaluates to the identity.
_IDENTITY_VALUES = {
    "translate": np.zeros(3), "scale": np.ones(3), "orient": np.array([1.0, 0.0, 0.0, 0.0]),
    "transform": np.eye(4), **{t: np.zeros(3) for t in _ROTATE_ABC}, **{t: np.float64(0.0) for t in _ROTATE_AXIS},
}


@dataclass(frozen=True)
class AuthorResult:
    """What :func:`author_local` wrote.

    Attributes
    ----------
    op_form : str
        The form written: ``preserve``, ``common`` or ``matrix`` (a fallback is ``matrix``:
        a single transform op, or one after a stack that weaker layers hold; ``ops``
        tells which).
    ops : tuple of str
        xformOpOrder after authoring (``!resetXformStack!`` included when present).
    fallback : str or None
        Why the requested form could not hold the matrix, when it fell back to a
        transform op (a single one, or one added after a stack that weaker layers
        hold; see the module docstring).
    float_error : float or None
        Largest absolute matrix-element error introduced by float/half attributes
        (None when every written value is double).
    residual : float
        Largest absolute difference between usd-core's evaluation of the authored
        stack (``GetLocalTransformation``) and the requested local, over every time
        written (including baked samples, compared with their previous local).
    baked_times : tuple of (float or None)
        Times re-authored because the stack changed shape (None = default time).
    notes : tuple of str
        Other things worth telling the user (e.g. a default value hidden by samples).
    """

    op_form: str
    ops: tuple[str, ...]
    fallback: str | None = None
    float_error: float | None = None
    residual: float = 0.0
    baked_times: tuple[float | None, ...] = ()
    notes: tuple[str, ...] = field(default_factory=tuple)


class _Unrepresentable(Exception):
    """The form cannot hold the matrix; ``str()`` says why, ``missing`` names the free
    ops (``translate``, ``rotate``, ``scale``) whose absence is the reason."""

    def __init__(self, message: str, missing: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.missing = missing


@dataclass
class _Op:
    """One op of a stack being solved."""

    token: str
    op_type: str
    suffix: str
    inverse: bool
    precision: str
    free: bool = False
    matrix: np.ndarray | None = None  # at the solve time; fixed ops only
    current: np.ndarray | None = None  # op value at the solve time (continuity reference)

    @property
    def attr_name(self) -> str:
        return self.token.removeprefix("!invert!")

    def shape_key(self) -> tuple[str, str, bool]:
        return self.op_type, self.suffix, self.inverse


# ---------------------------------------------------------------------------------------
# public entry point
# ---------------------------------------------------------------------------------------


def author_local(prim: Usd.Prim, local, time: float | None = None, ops: str = "preserve",
                 order: str | None = None, times: Iterable[float] = ()) -> AuthorResult:
    """Author ``local`` as the local transform of ``prim`` at ``time``.

    Parameters
    ----------
    prim : Usd.Prim
        An Xformable prim on a stage whose edit target receives the edits.
    local : array-like, shape (4, 4)
        The local matrix (row vectors: ``world = local @ parent_world``); affine.
    time : float, optional
        Time code of the sample to write; None writes the default value.
    ops : {"preserve", "common", "matrix"}
        The op form (see the module docstring).
    order : str, optional
        Rotation order for the ``common`` form when the prim has no ``rotateABC`` op.
    times : iterable of float
        Every time the caller writes on this prim in the same batch (``time`` may be
        among them): they keep their current local until written (see the module
        docstring).  Unused for ``time=None``.

    Returns
    -------
    AuthorResult

    Raises
    ------
    TargetError
        The prim is not Xformable, is an instance proxy, or ``local`` is not a finite
        affine 4x4 matrix.
    UsageError
        Unknown ``ops`` form.
    """
    if ops not in OP_FORMS:
        raise UsageError(f"unknown op form {ops!r} (expected one of {', '.join(OP_FORMS)})")
    path = prim.GetPath().pathString
    if not prim.IsA(UsdGeom.Xformable):
        raise TargetError(f"{path}: not an Xformable prim ({prim.GetTypeName() or 'untyped'})")
    if prim.IsInstanceProxy():
        raise TargetError(f"{path}: is an instance proxy and cannot be edited")
    local = np.asarray(local, dtype=np.float64)
    if local.shape != (4, 4) or not np.all(np.isfinite(local)) or np.any(local[:, 3] != (0, 0, 0, 1)):
        raise TargetError(f"{path}: the local matrix must be a finite affine 4x4 (last column 0, 0, 0, 1)")

    xformable = UsdGeom.Xformable(prim)
    stack = read_op_stack(prim)
    if time is None:
        times = np.zeros(0)
    else:
        times = np.unique(times_array(times))
        times = times[times != time]
    current = _ops_of(stack, time)
    notes = []
    if time is None and len(stack.sample_times()):
        notes.append("the prim's ops are time-sampled: the default value written is hidden by the samples")

    fallback = None
    if ops == "preserve":
        if stack.issues:
            fallback = f"the op stack is malformed ({stack.issues[0].message.split(': ', 1)[-1]})"
        else:
            try:
                shape, values, added = _solve_augmenting(current, local)
            except _Unrepresentable as why:
                fallback = str(why)
            else:
                if not added:
                    written = _write_values(xformable, stack, current, values, time, times)
                    return _result("preserve", xformable, [(time, local)], written, notes=notes)
                notes.append(f"added {', '.join(added)} for what the stack could not hold")
                return _reshape(xformable, stack, shape, local, time, times, "preserve", None, notes)
        shape = None
    elif ops == "common":
        shape = _common_shape(current, order)
    else:
        shape = [_matrix_op()]
    if shape is not None and not stack.issues and [o.shape_key() for o in shape] == [o.shape_key() for o in current]:
        try:
            values = _solve(_with_fixed(shape, current), local)
        except _Unrepresentable as why:
            fallback, shape = str(why), None
        else:
            written = _write_values(xformable, stack, current, values, time, times)
            return _result(ops, xformable, [(time, local)], written, notes=notes)
    return _reshape(xformable, stack, shape, local, time, times, ops, fallback, notes)


# ---------------------------------------------------------------------------------------
# reading the stack
# ---------------------------------------------------------------------------------------


def _ops_of(stack: OpStack, time: float | None) -> list[_Op]:
    """The stack's ops with their matrices and values at ``time``, free ones marked."""
    counts: dict[str, int] = {}
    for info in stack.ops:
        counts[info.attr_name] = counts.get(info.attr_name, 0) + 1
    result = []
    for info in stack.ops:
        value = info.value(time)
        matrix = np.eye(4) if value is None else op_matrix(info.op_type, value, inverse=info.inverse)
        free = info.op_type in _FREE_TYPES and not info.suffix and counts[info.attr_name] == 1
        result.append(_Op(info.token, info.op_type, info.suffix, info.inverse, info.precision,
                          free, matrix, value))
    return result


def _matrix_op() -> _Op:
    return _Op("xformOp:transform", "transform", "", False, "double", free=True)


def _with_fixed(shape: list[_Op], current: list[_Op]) -> list[_Op]:
    """``shape`` with the values (matrices) of its fixed ops taken from ``current``."""
    by_token = {op.token: op for op in current}
    result = []
    for op in shape:
        known = by_token.get(op.token)
        result.append(_Op(op.token, op.op_type, op.suffix, op.inverse, op.precision, op.free,
                          known.matrix if known is not None else np.eye(4),
                          known.current if known is not None else None))
    return result


def _common_shape(current: list[_Op], order: str | None) -> list[_Op]:
    """The XformCommonAPI stack for a prim whose ops are ``current``."""
    rotate = next((op.op_type for op in current if op.op_type in _ROTATE_ABC and not op.suffix), None)
    rotate = rotate or f"rotate{(order or 'XYZ').upper()}"
    if rotate not in _ROTATE_ABC:
        raise UsageError(f"unknown rotation order {order!r} (expected XYZ, XZY, YXZ, YZX, ZXY or ZYX)")

    def op(name: str, op_type: str, suffix: str = "", inverse: bool = False, free: bool = True) -> _Op:
        token = ("!invert!" if inverse else "") + name
        return _Op(token, op_type, suffix, inverse, "double" if name == "xformOp:translate" else "float", free)

    pivot = any(o.token == "xformOp:translate:pivot" for o in current) and any(
        o.token == "!invert!xformOp:translate:pivot" for o in current)
    shape = [op("xformOp:translate", "translate")]
    if pivot:
        shape.append(op("xformOp:translate:pivot", "translate", "pivot", free=False))
    shape += [op(f"xformOp:{rotate}", rotate), op("xformOp:scale", "scale")]
    if pivot:
        shape.append(op("xformOp:translate:pivot", "translate", "pivot", inverse=True, free=False))
    return shape


# ---------------------------------------------------------------------------------------
# solving
# ---------------------------------------------------------------------------------------


def _solve(stack: list[_Op], local: np.ndarray) -> dict[int, np.ndarray]:
    """Values of the free ops of ``stack`` (index -> op value) that make it evaluate to
    ``local``; raises :class:`_Unrepresentable` when no values do."""
    tokens = [op.token for op in stack]
    skipped = cancelled_inverse_pairs(tokens)
    live = [i for i in range(len(stack)) if not skipped[i]]
    for i in live:
        if not stack[i].free and np.any(stack[i].matrix[:, 3] != (0, 0, 0, 1)):
            raise _Unrepresentable(f"the op {stack[i].token} is projective")
    free = [i for i in live if stack[i].free]
    transforms = [i for i in free if stack[i].op_type == "transform"]
    if transforms:
        return _solve_sandwich(stack, live, transforms[0], local)
    translate = [i for i in free if stack[i].op_type == "translate"]
    scale = [i for i in free if stack[i].op_type == "scale"]
    rotate = [i for i in free if stack[i].op_type not in ("translate", "scale")]
    if len(rotate) > 1 and (any(stack[i].op_type not in _ROTATE_AXIS for i in rotate)
                            or rotate != list(range(rotate[0], rotate[-1] + 1))
                            or any(skipped[rotate[0]:rotate[-1] + 1])):
        raise _Unrepresentable("the stack's rotate ops are not one rotation the solver knows "
                               f"({', '.join(stack[i].token for i in rotate)})")

    values: dict[int, np.ndarray] = {}
    matrices = {i: stack[i].matrix for i in live}
    linear = {i: stack[i].matrix[:3, :3] for i in live if i not in free}  # free ops: solved below
    R, S = _solve_linear(local[:3, :3], linear, live, rotate, scale[0] if scale else None, stack)
    if rotate:
        for i, value in _rotation_values(stack, rotate, R).items():
            values[i] = value
            matrices[i] = op_matrix(stack[i].op_type, value, inverse=stack[i].inverse)
    if scale:
        i = scale[0]
        s = np.diag(S)
        values[i] = 1.0 / s if stack[i].inverse else s
        matrices[i] = op_matrix("scale", values[i], inverse=stack[i].inverse)
    if translate:
        i = translate[0]
        before = [matrices[j] for j in live if j < i]
        after = [matrices[j] for j in live if j > i]
        needed = local if not after else np.linalg.inv(compose_ops(after)) @ local
        if before:
            needed = needed @ np.linalg.inv(compose_ops(before))
        values[i] = -needed[3, :3] if stack[i].inverse else needed[3, :3]
        matrices[i] = op_matrix("translate", values[i], inverse=stack[i].inverse)
    result = compose_ops([matrices[i] for i in live])
    error = float(np.max(np.abs(result - local)))
    if error > _tolerance(local):
        if not translate and np.max(np.abs(result[3, :3] - local[3, :3])) > _tolerance(local):
            raise _Unrepresentable("the stack has no translate op for the translation", ("translate",))
        raise _Unrepresentable(f"the stack cannot reach the matrix (residual {error:.3g})")
    return values


def _tolerance(local: np.ndarray) -> float:
    return EXACT_TOLERANCE * max(1.0, float(np.max(np.abs(local))))


def _solve_sandwich(stack: list[_Op], live: list[int], i: int, local: np.ndarray) -> dict[int, np.ndarray]:
    """A free transform op between fixed ops: it takes ``inv(after) @ local @ inv(before)``."""
    before = compose_ops([stack[j].matrix for j in live if j < i])
    after = compose_ops([stack[j].matrix for j in live if j > i])
    if _singular(before[:3, :3]) or _singular(after[:3, :3]):
        raise _Unrepresentable("the fixed ops around the transform op are singular")
    needed = np.linalg.inv(after) @ local @ np.linalg.inv(before)
    if stack[i].inverse:
        if _singular(needed[:3, :3]):
            raise _Unrepresentable("an inverted transform op cannot hold a singular matrix")
        needed = np.linalg.inv(needed)
    return {i: needed}


def _singular(A: np.ndarray) -> bool:
    return abs(np.linalg.det(A)) <= 1e-12 * max(1.0, float(np.max(np.abs(A)))) ** 3


def _product(linear: dict[int, np.ndarray], indices) -> np.ndarray:
    """Linear parts of ops ``indices`` (outermost first) composed: last @ ... @ first."""
    result = np.eye(3)
    for i in indices:
        result = linear[i] @ result
    return result


def _fixed_product(linear: dict[int, np.ndarray], indices) -> np.ndarray | None:
    """:func:`_product` of the fixed ops among ``indices`` (those in ``linear``; a free
    op's linear part is the identity); None when there is none."""
    fixed = [i for i in indices if i in linear]
    return _product(linear, fixed) if fixed else None


def _solve_linear(L, linear, live, rotate, scale, stack) -> tuple[np.ndarray, np.ndarray]:
    """Rotation ``R`` and diagonal scale ``S`` such that the stack's linear part, with
    the free rotation and scale set to them, equals ``L`` (3x3).  ``linear`` holds the
    linear parts of the live fixed ops."""
    if _singular(L):
        raise _Unrepresentable("the matrix is singular")
    pivots = [i for i in ([rotate[0], rotate[-1]] if rotate else []) + ([scale] if scale is not None else [])]
    lo, hi = (min(pivots), max(pivots)) if pivots else (len(stack), len(stack))
    outer = _fixed_product(linear, [i for i in live if i < lo])
    inner = _fixed_product(linear, [i for i in live if i > hi])
    if (outer is not None and _singular(outer)) or (inner is not None and _singular(inner)):
        raise _Unrepresentable("the stack's fixed ops are singular")
    X = L if inner is None else np.linalg.inv(inner) @ L
    if outer is not None:
        X = X @ np.linalg.inv(outer)
    current_R = _current_rotation(stack, rotate)
    if not rotate and scale is None:
        if np.max(np.abs(X - np.eye(3))) > _tolerance(L):
            _raise_missing(X, ("rotate",) if _is_rotation(X) else ("scale",) if _is_diagonal(X, _tolerance(L))
                           else ("rotate", "scale"))
        return np.eye(3), np.eye(3)
    if not rotate:
        if not _is_diagonal(X, _tolerance(L)):
            _raise_missing(X, ("rotate",))
        return np.eye(3), np.diag(np.diag(X))
    if scale is None:
        if not _is_rotation(X):
            _raise_missing(X, ("scale",))
        return X, np.eye(3)
    scale_inner = scale > rotate[-1]
    between = _fixed_product(linear, [i for i in live if min(scale, rotate[0]) < i < max(scale, rotate[-1])
                                      and not (rotate[0] <= i <= rotate[-1])])
    # X = S @ B @ R (scale more local) or X = R @ B @ S; the transpose turns the second
    # into the first.
    if not scale_inner:
        X, current_R = X.T, current_R.T
        between = None if between is None else between.T
    current_s = stack[scale].current
    if current_s is not None and stack[scale].inverse:
        current_s = 1.0 / np.where(current_s == 0, 1.0, current_s)
    R, s = _scale_rotation(X, between, current_R, current_s)
    return (R if scale_inner else R.T), np.diag(s)


def _current_rotation(stack: list[_Op], rotate: list[int]) -> np.ndarray:
    return _product({i: stack[i].matrix[:3, :3] for i in rotate}, rotate) if rotate else np.eye(3)


def _scale_rotation(X, B, current_R, current_s) -> tuple[np.ndarray, np.ndarray]:
    """Solve ``X = diag(s) @ B @ R`` for a proper rotation ``R`` and scale ``s``
    (``B=None``: the identity, no fixed op between the scale and the rotation).

    ``|s|`` follows from ``X X^T = S B B^T S``; of the sign patterns that give
    ``det(R) = +1``, the one whose rotation is closest to ``current_R`` wins (ties: the
    pattern of ``current_s``, then fewer negative components, then earlier axes).
    """
    rows = np.einsum("ij,ij->i", X, X)
    if B is None:
        magnitude = np.sqrt(rows)
        parity = np.sign(np.linalg.det(X))
    else:
        magnitude = np.sqrt(rows / np.einsum("ij,ij->i", B, B))
        parity = np.sign(np.linalg.det(X) * np.linalg.det(B))
    if not (parity > 0 or parity < 0):
        raise _Unrepresentable(_rotation_or_shear(X, "the matrix needs shear"))
    patterns = _SIGN_PATTERNS_OF_PARITY[bool(parity > 0)]  # (4, 3)
    scales = magnitude * patterns
    R = X / scales[:, :, None]  # (4, 3, 3)
    if B is not None:
        R = np.linalg.inv(B) @ R
    error = np.max(np.abs(R @ np.swapaxes(R, -1, -2) - _EYE3), axis=(-2, -1))
    valid = (error <= EXACT_TOLERANCE) & (np.linalg.det(R) > 0)
    if not np.any(valid):
        raise _Unrepresentable(_rotation_or_shear(X, "the matrix needs shear"))
    same_signs = np.all(patterns == np.sign(current_s), axis=1) if current_s is not None else np.zeros(4, bool)
    distance = np.round(np.sum((R - current_R) ** 2, axis=(-2, -1)), 9).tolist()
    same, negative = same_signs.tolist(), np.sum(patterns < 0, axis=1).tolist()
    signs = [tuple(p) for p in patterns.tolist()]
    best = min(np.flatnonzero(valid).tolist(), key=lambda i: (distance[i], not same[i], negative[i], signs[i]))
    return R[best], scales[best]


#: The eight sign patterns of a 3-vector, (8, 3).
_SIGN_PATTERNS = np.array(np.meshgrid([1, -1], [1, -1], [1, -1], indexing="ij")).reshape(3, -1).T.astype(np.float64)
#: The four patterns of each product sign: ``[False]`` negative, ``[True]`` positive, (4, 3) each.
_SIGN_PATTERNS_OF_PARITY = {parity > 0: _SIGN_PATTERNS[np.prod(_SIGN_PATTERNS, axis=1) == parity]
                            for parity in (-1.0, 1.0)}
_EYE3 = np.eye(3)
_EYE3.setflags(write=False)


def _is_rotation(R: np.ndarray, tolerance: float = EXACT_TOLERANCE) -> bool:
    return bool(np.max(np.abs(R @ R.T - np.eye(3))) <= tolerance and np.linalg.det(R) > 0)


def _is_diagonal(X: np.ndarray, tolerance: float) -> bool:
    return bool(np.max(np.abs(X - np.diag(np.diag(X)))) <= tolerance)


def _rotation_or_shear(X: np.ndarray, otherwise: str) -> str:
    M = np.eye(4)
    M[:3, :3] = X
    shear = float(matrix_metrics(M).shear_angle)
    if shear > 1e-7:
        return f"the new local needs shear ({shear:.4g} degrees between basis rows), which the stack cannot hold"
    return otherwise


def _raise_missing(X: np.ndarray, missing: tuple[str, ...]):
    """Raise for a 3x3 part the stack cannot hold: shear, or the ``missing`` free ops."""
    shear = _rotation_or_shear(X, "")
    if shear:
        raise _Unrepresentable(shear)
    raise _Unrepresentable(f"the stack has no {' or '.join(missing)} op for the matrix", missing)


def _solve_augmenting(stack: list[_Op], local: np.ndarray) -> tuple[list[_Op], dict[int, np.ndarray], list[str]]:
    """Solve ``stack``, adding the free ops it lacks (translate, rotateXYZ, scale) when
    their absence is all that stops it; returns the shape, its values and the names added."""
    added: list[str] = []
    while True:
        try:
            return stack, _solve(stack, local), added
        except _Unrepresentable as why:
            if not why.missing:
                raise
            grown = _augment(stack, why.missing)
            if grown is None:
                raise
            added += [f"xformOp:{'rotateXYZ' if kind == 'rotate' else kind}" for kind in why.missing]
            stack = grown


def _augment(stack: list[_Op], missing: tuple[str, ...]) -> list[_Op] | None:
    """``stack`` plus free ops for ``missing``: translate outermost, rotateXYZ after the
    free translate, scale after the rotation (else innermost); None on a name clash."""
    precision = "float" if any(op.precision != "double" for op in stack) else "double"
    names = {op.attr_name for op in stack}
    result = list(stack)
    for kind in ("translate", "rotate", "scale"):
        if kind not in missing:
            continue
        op_type = "rotateXYZ" if kind == "rotate" else kind
        op = _Op(f"xformOp:{op_type}", op_type, "", False, precision, free=True, matrix=np.eye(4))
        if op.attr_name in names:
            return None
        if kind == "translate":
            result.insert(0, op)
        else:
            anchor = [i for i, o in enumerate(result) if o.free and
                      (o.op_type == "translate" if kind == "rotate" else o.op_type not in ("translate", "scale"))]
            result.insert(anchor[-1] + 1 if anchor else (0 if kind == "rotate" else len(result)), op)
    return result


def _rotation_values(stack: list[_Op], rotate: list[int], R: np.ndarray) -> dict[int, np.ndarray]:
    """Op values of the rotate ops ``rotate`` (adjacent, outermost first) whose product is ``R``."""
    first = stack[rotate[0]]
    if first.op_type in _ROTATE_ABC or first.op_type == "orient":
        effective = R.T if first.inverse else R
        if first.op_type == "orient":
            q = quaternion_from_matrix(effective)
            if first.current is not None and float(np.dot(q, first.current)) < 0:
                q = -q
            return {rotate[0]: q}
        order = first.op_type[len("rotate"):]
        reference = first.current
        return {rotate[0]: euler_from_matrix(effective, order, reference=reference)}
    # Single-axis rotates: ops listed g0..gk (outermost first) evaluate to Rk @ ... @ R0.
    axes = [_ROTATE_AXIS[stack[i].op_type] for i in reversed(rotate)]
    angles = _axis_angles(R, axes)  # effective angle per axis, multiplication order
    values = {}
    for i, angle in zip(reversed(rotate), angles):
        op = stack[i]
        value = -angle if op.inverse else angle
        if op.current is not None:
            value += 360.0 * np.round((float(op.current) - value) / 360.0)
        values[i] = np.float64(value)
    check = _product({i: op_matrix(stack[i].op_type, values[i], stack[i].inverse)[:3, :3] for i in rotate},
                     rotate)
    error = float(np.max(np.abs(check - R)))
    if error > EXACT_TOLERANCE:
        names = "".join("XYZ"[a] for a in axes)
        raise _Unrepresentable(f"the rotation is not a rotation about {names} only "
                               f"(rotate ops {', '.join(stack[i].token for i in rotate)})")
    return values


def _axis_angles(R: np.ndarray, axes: list[int]) -> list[float]:
    """Angles (degrees) about ``axes`` (multiplication order) whose product is closest to ``R``."""
    if len(axes) == 1:
        a = axes[0]
        j, k = (a + 1) % 3, (a + 2) % 3
        return [float(np.degrees(np.arctan2(R[j, k], R[j, j])))]
    missing = [a for a in range(3) if a not in axes]
    order = "".join("XYZ"[a] for a in axes + missing)
    euler = euler_from_matrix(R, order)
    if missing:
        other = euler.copy()
        i, j, k = axes + missing
        other[i] += 180.0
        other[j] = 180.0 - euler[j]
        other[k] += 180.0
        euler = min((euler, other), key=lambda e: abs((e[k] + 180.0) % 360.0 - 180.0))
    return [float(euler[a]) for a in axes]


# ---------------------------------------------------------------------------------------
# writing
# ---------------------------------------------------------------------------------------


def _gf_value(op_type: str, precision: str, value: np.ndarray):
    """A Gf/Python value for an op attribute of ``op_type`` and ``precision``."""
    if op_type == "transform":
        return Gf.Matrix4d(*[float(v) for v in np.asarray(value).ravel()])
    if op_type == "orient":
        w, x, y, z = (float(v) for v in value)
        quat = {"double": Gf.Quatd, "float": Gf.Quatf, "half": Gf.Quath}[precision]
        vec = {"double": Gf.Vec3d, "float": Gf.Vec3f, "half": Gf.Vec3h}[precision]
        return quat(w, vec(x, y, z))
    if op_type in _ROTATE_AXIS:
        return float(value)
    vec = {"double": Gf.Vec3d, "float": Gf.Vec3f, "half": Gf.Vec3h}[precision]
    return vec(*(float(v) for v in value))


def _value_type(op_type: str, precision: str) -> Sdf.ValueTypeName:
    names = Sdf.ValueTypeNames
    if op_type == "transform":
        return names.Matrix4d
    if op_type == "orient":
        return {"double": names.Quatd, "float": names.Quatf, "half": names.Quath}[precision]
    if op_type in _ROTATE_AXIS:
        return {"double": names.Double, "float": names.Float, "half": names.Half}[precision]
    return {"double": names.Double3, "float": names.Float3, "half": names.Half3}[precision]


def _time_code(time: float | None) -> Usd.TimeCode:
    return Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)


def _write_values(xformable: UsdGeom.Xformable, stack: OpStack, ops: list[_Op],
                  values: dict[int, np.ndarray], time: float | None, times: np.ndarray) -> bool:
    """Set the solved op values at ``time`` (only those that change), keeping ``times``;
    returns whether a float/half value was written."""
    prim = xformable.GetPrim()
    reduced = False
    for i, value in values.items():
        op = ops[i]
        if op.current is not None and _same_value(op.current, value):
            continue
        attr = prim.GetAttribute(op.attr_name)
        # A static attribute keyed at one time also keeps the frames of the prim's
        # other samples (an op without a value evaluates as the identity).
        keep = times if time is None or attr.GetNumTimeSamples() else np.union1d(times, stack.sample_times())
        set_value(attr, _gf_value(op.op_type, op.precision, value), time, keep,
                  fallback=_gf_value(op.op_type, op.precision, _IDENTITY_VALUES[op.op_type]))
        reduced |= op.precision != "double"
    return reduced


def _same_value(a, b) -> bool:
    """Whether two op values are equal to ~1e-12 (relative): not worth writing."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return bool(np.abs(a - b).max(initial=0.0) <= 1e-12 * max(1.0, float(np.abs(b).max(initial=0.0))))


def _reshape(xformable: UsdGeom.Xformable, stack: OpStack, shape: list[_Op] | None, local: np.ndarray,
             time: float | None, keep: np.ndarray, form: str, fallback: str | None,
             notes: list[str]) -> AuthorResult:
    """Give the prim a new stack ``shape`` (None: a single transform op), baking every
    existing sample, the authored default and the times ``keep`` into it, plus
    ``local`` at ``time``."""
    existing: list[float | None] = [float(t) for t in stack.sample_times()]
    if stack.has_default() and stack.ops and any(info.has_default() for info in stack.ops):
        existing.insert(0, None)
    times = existing + sorted(set(keep.tolist()) - set(existing) - {time})
    if time not in times:
        times.append(time)
    targets = [(t, local if t == time else _usd_local(xformable, t)) for t in times]

    prim = xformable.GetPrim()
    old_names = {info.attr_name for info in stack.ops}
    solved = None
    if shape is None and form == "preserve" and not stack.issues and _held_elsewhere(prim, old_names):
        remainder = _with_remainder(prim, _ops_of(stack, time))
        try:
            solved = _solve_all(remainder, stack, targets) if remainder else None
        except _Unrepresentable:
            solved = None  # replaced by a single transform op below
        if solved is not None:
            shape, form = remainder, "matrix"
            notes.append(f"its ops are kept (a weaker layer holds them, which this layer cannot remove) "
                         f"and {shape[-1].token} added for what they cannot hold")
    elif shape is not None:
        try:
            solved = _solve_all(shape, stack, targets)
        except _Unrepresentable as why:
            fallback = str(why)
    if solved is None:
        form = "matrix"
        shape = [_matrix_op()]
        solved = [{0: m} for _, m in targets]

    new_ops = []
    attrs = {}
    for op in shape:
        if op.attr_name not in attrs:
            attr = prim.GetAttribute(op.attr_name)
            if attr and _precision_of(attr) != op.precision and _only_in_edit_target(attr):
                prim.RemoveProperty(op.attr_name)  # retyped: every sample is re-authored below
                attr = None
            if not attr:
                attr = prim.CreateAttribute(op.attr_name, _value_type(op.op_type, op.precision), False)
            else:
                op.precision = _precision_of(attr)
            attrs[op.attr_name] = attr
        new_ops.append(UsdGeom.XformOp(attrs[op.attr_name], op.inverse))
    xformable.SetXformOpOrder(new_ops, stack.reset)
    reduced = False
    for (t, _), values in zip(targets, solved):
        for i, value in values.items():
            op = shape[i]
            set_value(attrs[op.attr_name], _gf_value(op.op_type, op.precision, value), t)
            reduced |= op.precision != "double"
    for name in sorted(old_names - set(attrs)):
        prim.RemoveProperty(name)  # only the edit target's spec
    stale = sorted(name for name in old_names - set(attrs) if prim.HasAttribute(name))
    if stale:
        notes.append(f"{', '.join(stale)} stay authored in a weaker layer, unused (this layer cannot remove them)")
    baked = tuple(t for t in existing if t != time)
    if baked:
        notes.append(f"the stack changed shape: {len(baked)} existing sample(s) baked into it")
    return _result(form, xformable, targets, reduced, fallback=fallback, baked=baked, notes=notes)


def _solve_all(shape: list[_Op], stack: OpStack, targets) -> list[dict[int, np.ndarray]]:
    """The values of ``shape``'s free ops for each ``(time, local)`` of ``targets``
    (its fixed ops as ``stack`` has them then); raises :class:`_Unrepresentable`."""
    return [_solve(_with_fixed(shape, _ops_of(stack, t)), m) for t, m in targets]


def _held_elsewhere(prim: Usd.Prim, names) -> bool:
    """Whether a layer other than the edit target holds one of the attributes ``names``."""
    return any(not _only_in_edit_target(prim.GetAttribute(name)) for name in names)


#: Names for the transform op added after a stack that weaker layers hold.
_REMAINDER_NAMES = ("xformOp:transform", "xformOp:transform:remainder")


def _with_remainder(prim: Usd.Prim, current: list[_Op]) -> list[_Op] | None:
    """``current`` with every op fixed, plus an innermost free transform op (None when
    both names are taken)."""
    name = next((n for n in _REMAINDER_NAMES if not prim.HasAttribute(n)), None)
    if name is None:
        return None
    suffix = name.removeprefix("xformOp:transform").removeprefix(":")
    return [replace(op, free=False) for op in current] + [_Op(name, "transform", suffix, False, "double", free=True)]


def _precision_of(attr: Usd.Attribute) -> str:
    name = str(attr.GetTypeName())
    if name.startswith("half") or name == "quath":
        return "half"
    return "float" if name.startswith("float") or name == "quatf" else "double"


def _only_in_edit_target(attr: Usd.Attribute) -> bool:
    """Whether the edit target layer holds the attribute's only spec."""
    layer = attr.GetStage().GetEditTarget().GetLayer()
    specs = attr.GetPropertyStack(Usd.TimeCode.Default())
    return len(specs) == 1 and specs[0].layer == layer


def _usd_local(xformable: UsdGeom.Xformable, time: float | None) -> np.ndarray:
    return np.array(xformable.GetLocalTransformation(_time_code(time)), dtype=np.float64)


def _result(form: str, xformable: UsdGeom.Xformable, targets, reduced: bool, fallback: str | None = None,
            baked: tuple = (), notes: list[str] = ()) -> AuthorResult:
    residual = max((float(np.max(np.abs(_usd_local(xformable, t) - m))) for t, m in targets), default=0.0)
    order = xformable.GetXformOpOrderAttr().Get() or []
    return AuthorResult(
        op_form=form,
        ops=tuple(str(t) for t in order),
        fallback=fallback,
        float_error=residual if reduced else None,
        residual=residual,
        baked_times=baked,
        notes=tuple(notes),
    )
