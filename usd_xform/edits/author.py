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

from usd_xform.edits.solve import EXACT_TOLERANCE, FREE_TYPES, ROTATE_ABC, ROTATE_AXIS, Solution, Unrepresentable, solve_stack
from usd_xform.edits.values import set_value, times_array
from usd_xform.errors import TargetError, UsageError
from usd_xform.read import OpStack, read_op_stack
from usd_xform.xmath import PROJECTIVE_TOLERANCE, op_matrix

__all__ = ["AuthorResult", "EXACT_TOLERANCE", "OP_FORMS", "author_local"]

#: The forms :func:`author_local` can write.
OP_FORMS = ("preserve", "common", "matrix")
#: The note of a default-time write on a prim whose ops are time-sampled.
HIDDEN_DEFAULT_NOTE = "the prim's ops are time-sampled: the default value written is hidden by the samples"
#: The value of each free op type that evaluates to the identity.
_IDENTITY_VALUES = {
    "translate": np.zeros(3), "scale": np.ones(3), "orient": np.array([1.0, 0.0, 0.0, 0.0]),
    "transform": np.eye(4), **{t: np.zeros(3) for t in ROTATE_ABC}, **{t: np.float64(0.0) for t in ROTATE_AXIS},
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
    local = checked_local(prim, local)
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
        notes.append(HIDDEN_DEFAULT_NOTE)

    fallback = None
    if ops == "preserve":
        if stack.issues:
            fallback = f"the op stack is malformed ({stack.issues[0].message.split(': ', 1)[-1]})"
        else:
            try:
                shape, values, added = _solve_augmenting(current, local)
            except Unrepresentable as why:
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
        except Unrepresentable as why:
            fallback, shape = str(why), None
        else:
            written = _write_values(xformable, stack, current, values, time, times)
            return _result(ops, xformable, [(time, local)], written, notes=notes)
    return _reshape(xformable, stack, shape, local, time, times, ops, fallback, notes)


# ---------------------------------------------------------------------------------------
# reading the stack
# ---------------------------------------------------------------------------------------


def checked_local(prim: Usd.Prim, local) -> np.ndarray:
    """``local`` as a float64 (4, 4) array; raises TargetError unless ``prim`` is an
    editable Xformable and ``local`` a finite affine matrix."""
    path = prim.GetPath().pathString
    if not prim.IsA(UsdGeom.Xformable):
        raise TargetError(f"{path}: not an Xformable prim ({prim.GetTypeName() or 'untyped'})")
    if prim.IsInstanceProxy():
        raise TargetError(f"{path}: is an instance proxy and cannot be edited")
    local = np.asarray(local, dtype=np.float64)
    if local.shape == (4, 4):
        local = exact_affine(local[None])
        if affine_rows(local)[0]:
            return local[0]
    raise TargetError(f"{path}: the local matrix must be a finite affine 4x4 (last column 0, 0, 0, 1)")


def editable(prim: Usd.Prim) -> bool:
    """Whether :func:`author_local` can edit ``prim``: an Xformable, not an instance proxy."""
    return prim.IsA(UsdGeom.Xformable) and not prim.IsInstanceProxy()


def exact_affine(local: np.ndarray) -> np.ndarray:
    """``local`` (M, 4, 4) with the last column of each matrix set to exactly
    ``(0, 0, 0, 1)`` where it is within round-off of it (``PROJECTIVE_TOLERANCE``, as
    the ``projective-matrix`` rule allows): a computed ``world @ inv(parent)`` carries
    ~1e-17 there, and what is authored must not.  Other rows are left as they are (a
    copy when anything changes)."""
    column = local[:, :, 3]
    close = np.all(np.abs(column - (0, 0, 0, 1)) <= PROJECTIVE_TOLERANCE, axis=1)
    close &= np.any(column != (0, 0, 0, 1), axis=1)
    if not np.any(close):
        return local
    local = local.copy()
    local[close, :, 3] = (0.0, 0.0, 0.0, 1.0)
    return local


def affine_rows(local: np.ndarray) -> np.ndarray:
    """Per matrix of ``local`` (M, 4, 4): finite and affine (last column 0, 0, 0, 1); (M,) bool."""
    return np.isfinite(local).all(axis=(1, 2)) & np.all(local[:, :, 3] == (0, 0, 0, 1), axis=1)


def _ops_of(stack: OpStack, time: float | None) -> list[_Op]:
    """The stack's ops with their matrices and values at ``time``, free ones marked."""
    result = []
    for info, free in zip(stack.ops, free_flags(stack.ops)):
        value = info.value(time)
        matrix = np.eye(4) if value is None else op_matrix(info.op_type, value, inverse=info.inverse)
        result.append(_Op(info.token, info.op_type, info.suffix, info.inverse, info.precision,
                          free, matrix, value))
    return result


def free_flags(ops) -> list[bool]:
    """Which of ``ops`` (objects with ``attr_name``, ``op_type`` and ``suffix``) are free:
    an unsuffixed op of a type the solver can choose, whose attribute is named once."""
    counts: dict[str, int] = {}
    for op in ops:
        counts[op.attr_name] = counts.get(op.attr_name, 0) + 1
    return [op.op_type in FREE_TYPES and not op.suffix and counts[op.attr_name] == 1 for op in ops]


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
    rotate = next((op.op_type for op in current if op.op_type in ROTATE_ABC and not op.suffix), None)
    rotate = rotate or f"rotate{(order or 'XYZ').upper()}"
    if rotate not in ROTATE_ABC:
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
    ``local``: :func:`usd_xform.edits.solve.solve_stack` on a batch of one; raises
    :class:`Unrepresentable` when no values do."""
    matrices = np.stack([op.matrix for op in stack])[None] if stack else np.zeros((1, 0, 4, 4))
    currents = [None if op.current is None else np.asarray(op.current, dtype=np.float64)[None] for op in stack]
    solution = solve_stack(stack, matrices, currents, local[None])
    solution.raise_for(0)
    return {i: value[0] for i, value in solution.values.items()}


def _solve_augmenting(stack: list[_Op], local: np.ndarray) -> tuple[list[_Op], dict[int, np.ndarray], list[str]]:
    """Solve ``stack``, adding the free ops it lacks (translate, rotateXYZ, scale) when
    their absence is all that stops it; returns the shape, its values and the names added."""
    added: list[str] = []
    while True:
        try:
            return stack, _solve(stack, local), added
        except Unrepresentable as why:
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
    if op_type in ROTATE_AXIS:
        return float(value)
    vec = {"double": Gf.Vec3d, "float": Gf.Vec3f, "half": Gf.Vec3h}[precision]
    return vec(*(float(v) for v in value))


def _value_type(op_type: str, precision: str) -> Sdf.ValueTypeName:
    names = Sdf.ValueTypeNames
    if op_type == "transform":
        return names.Matrix4d
    if op_type == "orient":
        return {"double": names.Quatd, "float": names.Quatf, "half": names.Quath}[precision]
    if op_type in ROTATE_AXIS:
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
    return bool(same_values(np.asarray(a, dtype=np.float64)[None], np.asarray(b, dtype=np.float64)[None])[0])


def same_values(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per row of two batches of op values (M, ...), whether they are equal to ~1e-12
    (relative to ``b``): not worth writing.  Shape (M,) bool."""
    a, b = a.reshape(len(a), -1), b.reshape(len(b), -1)
    return np.abs(a - b).max(axis=1, initial=0.0) <= 1e-12 * np.maximum(1.0, np.abs(b).max(axis=1, initial=0.0))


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
        except Unrepresentable:
            solved = None  # replaced by a single transform op below
        if solved is not None:
            shape, form = remainder, "matrix"
            notes.append(f"its ops are kept (a weaker layer holds them, which this layer cannot remove) "
                         f"and {shape[-1].token} added for what they cannot hold")
    elif shape is not None:
        try:
            solved = _solve_all(shape, stack, targets)
        except Unrepresentable as why:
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
        notes.append(baked_note(baked))
    return _result(form, xformable, targets, reduced, fallback=fallback, baked=baked, notes=notes)


def baked_note(baked: tuple) -> str:
    """The note of a stack that changed shape with the existing samples ``baked`` into it."""
    return f"the stack changed shape: {len(baked)} existing sample(s) baked into it"


def _solve_all(shape: list[_Op], stack: OpStack, targets) -> list[dict[int, np.ndarray]]:
    """The values of ``shape``'s free ops for each ``(time, local)`` of ``targets``
    (its fixed ops as ``stack`` has them then); raises :class:`Unrepresentable` (the
    reason of the first target, in order, that fails).  The targets whose ops have a
    value at the same positions are solved as one batch (:func:`solve_stack` is row
    by row: the values are those of a batch of one)."""
    rows = [_with_fixed(shape, _ops_of(stack, t)) for t, _ in targets]
    groups: dict[tuple[bool, ...], list[int]] = {}
    for r, ops in enumerate(rows):
        groups.setdefault(tuple(op.current is None for op in ops), []).append(r)
    solved: list[tuple[Solution, int] | None] = [None] * len(rows)
    for missing, members in groups.items():
        matrices = np.array([[op.matrix for op in rows[r]] for r in members]).reshape(len(members), len(shape), 4, 4)
        currents = [None if none else np.array([np.asarray(rows[r][i].current, dtype=np.float64) for r in members])
                    for i, none in enumerate(missing)]
        solution = solve_stack(rows[members[0]], matrices, currents, np.array([targets[r][1] for r in members]))
        for position, r in enumerate(members):
            solved[r] = (solution, position)
    for solution, position in solved:
        solution.raise_for(position)
    return [{i: value[position] for i, value in solution.values.items()} for solution, position in solved]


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
