"""Author local matrices on many prims at once: :func:`author_locals`.

The result, and every value written, is what :func:`usd_xform.edits.author_local`
gives prim by prim (see it for the forms, precision and time handling); the work is
batched instead:

1. every prim's op stack and op values are read (usd-core reads, before any write);
2. the (prim, time) rows are grouped by stack shape (the xformOpOrder tokens, and
   which ops have a value there) and each group is solved at once in numpy
   (:func:`usd_xform.edits.solve.solve_stack`);
3. the values are written through the Sdf specs of the edit layer inside one
   ``Sdf.ChangeBlock`` per chunk of prims, with the samples that
   :func:`usd_xform.edits.set_value` would copy or key (an overlay's copy of the
   weaker layers' samples, a static op keyed at the other times written);
4. the residual is the numpy evaluation of each stack as written (the values rounded
   to their attributes' precision), which agrees with usd-core's to ~1e-12.

A prim the batch cannot write as ``author_local`` would goes through
``author_local`` itself: a stack whose shape cannot hold the matrix where the
batch does not change it as ``author_local`` does (``preserve``'s added ops on a
static stack written at the default time, its transform op replacing a stack
written at one time when the edit layer holds every opinion, or after the ops a
weaker layer holds; ``common``/``matrix`` on a stack of another shape), a
malformed stack, a prim written at several times whose ops lack a value at one of
them or at the same time twice, an edit target that maps paths, and every invalid
request (which raises there).  A default-time write on a time-sampled stack is in
the batch (``author_local``'s note says the samples hide it); its transform op,
when it gets one, holds every sample time's local.

Prims are processed in chunks (:data:`CHUNK` prims), so memory stays bounded
whatever the number of prims.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from dataclasses import replace as replace_op

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

from usd_xform.collector import collection_paused
from usd_xform.edits.author import (
    HIDDEN_DEFAULT_NOTE,
    _IDENTITY_VALUES,
    _REMAINDER_NAMES,
    _augment,
    OP_FORMS,
    AuthorResult,
    _common_shape,
    _gf_value,
    _held_elsewhere,
    _matrix_op,
    _Op,
    _value_type,
    affine_rows,
    author_local,
    baked_note,
    exact_affine,
    editable,
    free_flags,
    same_values,
)
from usd_xform.edits.solve import solve_stack
from usd_xform.errors import UsageError
from usd_xform.read import OpStack, op_value, read_op_stacks
from usd_xform.read.opstack import RESET_TOKEN
from usd_xform.xmath import OP_VALUE_SHAPES, compose_ops, op_matrix

__all__ = ["CHUNK", "author_locals"]

#: Prims read, solved and written together.
CHUNK = 8192


@dataclass
class _Plan:
    """One prim to write in the batch."""

    index: int  # into the caller's prims
    prim: Usd.Prim
    stack: OpStack
    times: list  # the times written, in order (None = default)
    keep: list  # the times keyed before the first timed write: ``times`` and the caller's others, sorted
    rows: slice  # its rows of the local array
    values: list  # per time, per op: the attribute's value there (as usd-core gives it) or None
    sample_times: np.ndarray  # the sorted union of its ops' sample times
    fallback: str | None = None  # why its stack is replaced by a single transform op (see _replaceable)
    remainder: str | None = None  # or the name of the transform op added after its ops (see _remainder_name)
    shape: list | None = None  # the stack grown by the free ops it lacked (see _grown), solved instead
    source: list | None = None  # per op of ``shape``: its index in the stack, None for an added op
    added: list | None = None  # the names of the added ops, in the order added
    solved: list | None = None  # per time: {op index: value} of the values that change
    residual: list | None = None  # per time: largest |evaluated - requested| of the stack as written
    reduced: list | None = None  # per time: whether a float/half value is written
    baked: np.ndarray | None = None  # (S, 4, 4): the locals at its sample times, for the rows after ``times``


def author_locals(prims: Sequence[Usd.Prim], times: Sequence[Sequence[float]], local, ops: str = "preserve",
                  order: str | None = None, sample_times: Sequence[np.ndarray] | None = None,
                  keep_times: Sequence[Sequence[float]] | None = None) -> list[list[AuthorResult]]:
    """Author local matrices on many prims: for each prim, the same results and
    edits as ``[author_local(prim, m, time=t, ops=ops, order=order, times=its_times)
    for t, m in ...]`` (``its_times``: the prim's times, and its ``keep_times``).

    Parameters
    ----------
    prims : sequence of Usd.Prim
        Distinct Xformable prims of the stage whose edit target receives the edits.
    times : sequence of sequences of float
        Per prim, the times to write (in the order to write them); empty: the
        default time only.
    local : array-like, shape (R, 4, 4)
        The local matrices, prim by prim and time by time (one row for a prim
        written at the default time): ``R = sum(max(1, len(t)) for t in times)``.
    ops, order :
        As for :func:`usd_xform.edits.author_local`.
    sample_times : sequence of array-like, optional
        Per prim, the sorted union of its ops' authored sample times, when the caller
        has it (:attr:`usd_xform.read.StageXforms.sample_times` of the same stage);
        read from each op stack otherwise.
    keep_times : sequence of sequences of float, optional
        Per prim, the times it is written at by other calls of the same batch
        (``author_local``'s ``times``): they keep their current value until written.

    Returns
    -------
    list of list of AuthorResult
        Per prim, one result per time written.

    Raises
    ------
    TargetError, UsageError
        As ``author_local`` (for the first prim in error; the prims before it in
        its chunk are written).
    """
    with collection_paused():  # a plan per prim, op stacks, Gf values: nothing to collect until done
        return _author_locals(prims, times, local, ops, order, sample_times, keep_times)


def _author_locals(prims, times, local, ops, order, sample_times, keep_times) -> list[list[AuthorResult]]:
    local = exact_affine(np.asarray(local, dtype=np.float64).reshape(-1, 4, 4))
    counts = np.array([max(1, len(t)) for t in times], dtype=np.int64)
    if len(counts) != len(prims) or int(counts.sum()) != len(local):
        raise ValueError(f"{len(prims)} prims with {int(counts.sum())} times but {len(local)} local matrices")
    starts = np.concatenate([[0], np.cumsum(counts)]).tolist()
    valid_prims = np.logical_and.reduceat(affine_rows(local), starts[:-1]) if len(prims) else np.zeros(0, dtype=bool)
    target = prims[0].GetStage().GetEditTarget() if len(prims) else None
    layer = target.GetLayer() if target is not None and target.GetMapFunction().isIdentity else None
    results: list[list[AuthorResult] | None] = [None] * len(prims)
    orders: dict[tuple, tuple] = {}
    for begin in range(0, len(prims), CHUNK):
        chunk = range(begin, min(len(prims), begin + CHUNK))
        candidates = []
        if layer is not None and ops in OP_FORMS:
            usable = valid_prims[begin:chunk.stop].tolist()
            candidates = [k for k in chunk if usable[k - begin] and editable(prims[k])]
        stacks = read_op_stacks([prims[k] for k in candidates])
        plans = []
        for k, stack in zip(candidates, stacks):
            known = None if sample_times is None else sample_times[k]
            keep = _keep(times[k], None if keep_times is None else keep_times[k])
            written = [float(t) for t in times[k]] or [None]
            plan = _plan(k, prims[k], stack, written, keep, slice(starts[k], starts[k + 1]), known)
            if plan is not None:
                plans.append(plan)
        done = _solve_plans(plans, local, ops, order, layer,
                            replace=layer is not None and _alone(prims[0].GetStage(), layer))
        _write(layer, done, local)
        for plan, result in zip(done, _results(done, ops, orders)):
            results[plan.index] = result
        for k in chunk:
            if results[k] is None:
                keep = _keep(times[k], None if keep_times is None else keep_times[k])
                results[k] = [author_local(prims[k], local[starts[k] + j], time=t, ops=ops, order=order, times=keep)
                              for j, t in enumerate([float(t) for t in times[k]] or [None])]
    return results


def _keep(times: Sequence[float], others: Sequence[float] | None) -> list[float]:
    """The times a prim keeps until written: its own and the caller's others, sorted."""
    own = [float(t) for t in times]
    return own if not others else sorted(set(own) | {float(t) for t in others})


def _plan(k: int, prim: Usd.Prim, stack: OpStack, written: list, keep: list, rows: slice,
          sample_times) -> _Plan | None:
    """The prim's plan, or None when ``author_local`` must write it."""
    if len(set(written)) != len(written) or stack.issues:
        return None  # a time written twice solves the second time from the first
    sample_times = stack.sample_times() if sample_times is None else np.asarray(sample_times, dtype=np.float64)
    codes = [_DEFAULT if t is None else Usd.TimeCode(t) for t in written]
    values = [[info.attribute.Get(code) for info in stack.ops] for code in codes]
    if len(written) > 1 and any(v is None for per_time in values for v in per_time):
        return None  # an op given a value at one time would have one at the next
    return _Plan(k, prim, stack, written, keep, rows, values, sample_times)


_DEFAULT = Usd.TimeCode.Default()


#: Vt array types that convert a column of op values to numpy at once, by (op type
#: kind, precision); other values are converted one by one (:func:`usd_xform.read.op_value`).
_VT_ARRAYS = {
    ("vector", "double"): Vt.Vec3dArray, ("vector", "float"): Vt.Vec3fArray, ("vector", "half"): Vt.Vec3hArray,
    ("transform", "double"): Vt.Matrix4dArray,
}


def _column(op, values: list) -> np.ndarray:
    """The op values ``values`` (usd-core's, one per row) as float64, shape (M, *value shape)."""
    shape = OP_VALUE_SHAPES[op.op_type]
    kind = "transform" if op.op_type == "transform" else "vector" if shape == (3,) else ""
    array_type = _VT_ARRAYS.get((kind, op.precision))
    if array_type is not None:
        try:
            return np.asarray(array_type(values), dtype=np.float64).reshape((len(values), *shape))
        except (TypeError, ValueError):
            pass  # a corrupt value: op_value names it
    return np.stack([op_value(v, op.op_type, op.attr_name) for v in values]).reshape((len(values), *shape))


def _shape_of(stack: OpStack, ops: str, order) -> list[_Op] | None:
    """The ops to solve for ``stack`` in form ``ops`` (fixed and free as
    ``author_local`` marks them), or None when the form has another shape."""
    shape = [_Op(info.token, info.op_type, info.suffix, info.inverse, info.precision, free)
             for info, free in zip(stack.ops, free_flags(stack.ops))]
    if ops == "preserve":
        return shape
    try:
        wanted = _common_shape(shape, order) if ops == "common" else [_matrix_op()]
    except UsageError:
        return None
    return shape if [o.shape_key() for o in wanted] == [o.shape_key() for o in shape] else None


def _hidden(plan: _Plan) -> bool:
    """Whether ``plan`` writes the default time of a time-sampled stack (the samples
    hide what is written: ``author_local`` says so in a note)."""
    return plan.times == [None] and len(plan.sample_times) > 0


def _alone(stage: Usd.Stage, layer: Sdf.Layer) -> bool:
    """Whether ``layer`` holds every opinion of ``stage`` (the others are empty)."""
    return all(used == layer or used.empty for used in stage.GetUsedLayers())


def _replaceable(plan: _Plan, why, ops: str) -> bool:
    """Whether the batch writes the fallback of ``plan`` as ``author_local`` does: in
    ``preserve`` form, when the solver refused the matrix for a reason no added op
    removes, on a stack written at one time (static, or time-sampled and written at
    the default time), with no ``xformOp:transform`` attribute other than the stack's
    own (and the edit layer holding every opinion: the caller's part).
    ``author_local`` then gives the prim a single transform op, its samples baked in."""
    if ops != "preserve" or why.missing or len(plan.times) != 1 or (len(plan.sample_times) and not _hidden(plan)):
        return False
    names = {info.attr_name for info in plan.stack.ops}
    return "xformOp:transform" in names or not plan.prim.HasAttribute("xformOp:transform")


def _solve_plans(plans: list[_Plan], local: np.ndarray, ops: str, order, layer: Sdf.Layer | None,
                 replace: bool) -> list[_Plan]:
    """Solve every (plan, time) row, grouped by shape; returns the plans all of whose
    rows solved, and those whose stack changes as ``author_local`` would change it
    when the solve refuses the matrix: (``replace``) replaced by a transform op
    (:func:`_replaceable`), or kept with a transform op added after its ops
    (:func:`_remainder_name`, ``layer``: the edit layer); the others are left to ``author_local``."""
    groups: dict[tuple, list[tuple[_Plan, int]]] = {}
    for plan in plans:
        key = id(plan.stack.order)  # read_op_stacks shares it between the stacks of one shape and value types
        for j, values in enumerate(plan.values):
            groups.setdefault((key, tuple(v is not None for v in values)), []).append((plan, j))
    failed: set[int] = set()
    remainders: dict[tuple, list[tuple[_Plan, int]]] = {}
    grown: dict[tuple, list[tuple[_Plan, int]]] = {}
    for (key, has_value), members in groups.items():
        shape = _shape_of(members[0][0].stack, ops, order)
        if shape is None:
            failed.update(plan.index for plan, _ in members)
            continue
        for plan, _, why in _solve_members(shape, members, has_value, local):
            if _grown(plan, shape, list(range(len(shape))), why, ops):
                grown.setdefault((key, has_value, tuple(op.token for op in plan.shape)), []).append((plan, 0))
            elif replace and _replaceable(plan, why, ops):
                plan.fallback = str(why)
            elif (name := _remainder_name(plan, why, ops, layer)) is not None:
                plan.fallback, plan.remainder = str(why), name
                remainders.setdefault((key, has_value, name), []).append((plan, 0))
                if _hidden(plan):  # its samples baked into the added op: one row per sample time
                    _bake_rows(plan)
                    for j in range(1, len(plan.values)):
                        remainders.setdefault((key, tuple(v is not None for v in plan.values[j]), name), []).append((plan, j))
            else:
                failed.add(plan.index)
    while grown:  # as author_local grows a stack until it holds the matrix or lacks nothing it can add
        pending, grown = grown, {}
        for (key, has_value, _), members in pending.items():
            shape, source = members[0][0].shape, members[0][0].source
            has = tuple(i is not None and has_value[i] for i in source)
            for plan, _, why in _solve_members(shape, members, has, local, source=source, every=True):
                if _grown(plan, shape, source, why, ops):
                    grown.setdefault((key, has_value, tuple(op.token for op in plan.shape)), []).append((plan, 0))
                else:
                    failed.add(plan.index)  # author_local refuses, or writes its fallback
    for (_, has_value, name), members in remainders.items():
        shape = [replace_op(op, free=False) for op in _shape_of(members[0][0].stack, ops, order)]
        shape.append(_Op(name, "transform", name.removeprefix("xformOp:transform").removeprefix(":"), False, "double",
                         free=True))
        failed.update(plan.index for plan, _, _ in _solve_members(shape, members, (*has_value, False), local))
    return [plan for plan in plans if plan.index not in failed]


def _bake_rows(plan: _Plan) -> None:
    """Give ``plan`` (a time-sampled stack written at the default time) a row per
    sample time after its written one: its ops' values there (``values``) and its
    local there (``baked``), what ``author_local`` bakes into an added op."""
    xformable = UsdGeom.Xformable(plan.prim)
    codes = [Usd.TimeCode(t) for t in plan.sample_times.tolist()]
    plan.values = plan.values + [[info.attribute.Get(code) for info in plan.stack.ops] for code in codes]
    plan.baked = np.array([xformable.GetLocalTransformation(code) for code in codes], dtype=np.float64).reshape(-1, 4, 4)


def _grown(plan: _Plan, shape: list[_Op], source: list, why, ops: str) -> bool:
    """Whether ``plan`` is solved again with ``shape`` grown by the free ops whose
    absence ``why`` names (``preserve`` adds them as ``author_local`` does:
    :func:`usd_xform.edits.author._augment`): for a static stack written at the
    default time, when none of the added names is an attribute of the prim already.
    Sets ``plan.shape``, ``plan.source`` and ``plan.added``."""
    if ops != "preserve" or not why.missing or plan.times != [None] or len(plan.sample_times):
        return False
    bigger = _augment(shape, why.missing)
    if bigger is None:
        return False
    position = {id(op): i for i, op in enumerate(shape)}
    new = [op.attr_name for op in bigger if id(op) not in position]
    if any(plan.prim.HasAttribute(name) for name in new):
        return False
    plan.shape, plan.source = bigger, [None if id(op) not in position else source[position[id(op)]] for op in bigger]
    plan.added = (plan.added or []) + [f"xformOp:{'rotateXYZ' if kind == 'rotate' else kind}" for kind in why.missing]
    return True


def _solve_members(shape: list[_Op], members: list[tuple[_Plan, int]], has_value: tuple, local: np.ndarray,
                   source: list | None = None, every: bool = False) -> list:
    """Solve the rows ``members`` ((plan, time position)) of one ``shape`` (``has_value``:
    which ops have a value there; ``source``: each op's index in the plans' stacks,
    the same by default) and store each solved row's changed values (``every``: all
    its free ops' values) as Gf values, its residual and precision flag on its plan;
    returns ``(plan, time position, reason)`` of the rows that failed.  A position
    past the plan's written times is a baked row (:func:`_bake_rows`)."""
    m = len(members)
    source = source or list(range(len(shape)))
    currents = [_column(op, [plan.values[j][k] for plan, j in members]) if has else None
                for op, has, k in zip(shape, has_value, source)]
    matrices = np.empty((m, len(shape), 4, 4))
    for i, (op, current) in enumerate(zip(shape, currents)):
        matrices[:, i] = np.eye(4) if current is None else op_matrix(op.op_type, current, inverse=op.inverse)
    wanted = local[[plan.rows.start + min(j, len(plan.times) - 1) for plan, j in members]]
    for r, (plan, j) in enumerate(members):
        if j >= len(plan.times):
            wanted[r] = plan.baked[j - len(plan.times)]
    solution = solve_stack(shape, matrices, currents, wanted)
    changed = {i: np.ones(m, dtype=bool) if currents[i] is None or every else ~same_values(v, currents[i])
               for i, v in solution.values.items()}
    residual = _max_abs(_evaluated(shape, matrices, currents, solution.values, changed) - wanted).tolist()
    reduced = np.zeros(m, dtype=bool)
    for i, rows in changed.items():
        if shape[i].precision != "double":
            reduced |= rows
    written = [(i, _gf_values(shape[i], v), changed[i].tolist()) for i, v in solution.values.items()]
    failures = []
    for r, ((plan, j), bad, row_reduced) in enumerate(zip(members, solution.failed.tolist(), reduced.tolist())):
        if bad:
            failures.append((plan, j, solution.reasons[r]))
            continue
        if plan.solved is None:
            rows = len(plan.values)
            plan.solved, plan.residual, plan.reduced = [None] * rows, [0.0] * rows, [False] * rows
        plan.solved[j] = {i: values[r] for i, values, rows in written if rows[r]}
        plan.residual[j], plan.reduced[j] = residual[r], row_reduced
    return failures


def _remainder_name(plan: _Plan, why, ops: str, layer: Sdf.Layer) -> str | None:
    """The name of the transform op ``author_local`` adds after the ops of ``plan``
    when ``preserve`` cannot hold its matrix and a weaker layer holds the ops (which
    the edit layer cannot remove; an overlay): for a stack written at the default
    time (a time-sampled one gets its samples baked into the op), a reason no added
    rotate/scale/translate removes, and a free name (``xformOp:transform``, else
    ``xformOp:transform:remainder``); None otherwise."""
    if ops != "preserve" or why.missing or plan.times != [None] or not plan.stack.ops:
        return None
    # the ops are authored: when the edit layer has no spec of the first, a weaker layer holds it
    first = plan.stack.ops[0].attribute
    if layer.GetAttributeAtPath(first.GetPath()) is not None and not _held_elsewhere(
            plan.prim, {info.attr_name for info in plan.stack.ops}):
        return None
    return next((n for n in _REMAINDER_NAMES if not plan.prim.HasAttribute(n)), None)


#: Vt array types that convert a column of solved values to Gf values at once, by
#: (value shape, precision), and the numpy type to round to first (as Gf rounds a
#: Python float: a half from the float).
_GF_ARRAYS = {
    ((3,), "double"): (Vt.Vec3dArray, (np.float64,)), ((3,), "float"): (Vt.Vec3fArray, (np.float32,)),
    ((3,), "half"): (Vt.Vec3hArray, (np.float32, np.float16)), ((4, 4), "double"): (Vt.Matrix4dArray, (np.float64,)),
}


def _gf_values(op: _Op, values: np.ndarray) -> list:
    """The solved values (M, *value shape) of ``op`` as the Gf/Python values
    ``_gf_value`` gives one by one (vectors and matrices converted by one Vt array)."""
    converter = _GF_ARRAYS.get((OP_VALUE_SHAPES[op.op_type], op.precision))
    if converter is None or op.op_type == "orient":
        return [_gf_value(op.op_type, op.precision, v) for v in values]
    array_type, casts = converter
    for cast in casts:
        values = values.astype(cast)
    return list(array_type.FromNumpy(np.ascontiguousarray(values)))


def _evaluated(shape, matrices, currents, values, changed) -> np.ndarray:
    """The local matrices (M, 4, 4) of the stacks as written: each changed free op with
    its solved value rounded to the attribute's precision, every other op as it is
    (the numpy evaluation of :func:`usd_xform.xmath.op_matrix`, usd-core's to ~1e-12)."""
    matrices = matrices.copy()
    for i, value in values.items():
        stored = _stored(value, shape[i].precision)
        if currents[i] is not None:
            stored = np.where(changed[i].reshape(-1, *[1] * (value.ndim - 1)), stored, currents[i])
        matrices[:, i] = op_matrix(shape[i].op_type, stored, inverse=shape[i].inverse)
    return compose_ops([matrices[:, i] for i in range(len(shape))], [op.token for op in shape])


def _stored(value: np.ndarray, precision: str) -> np.ndarray:
    """``value`` as an attribute of ``precision`` holds it (a half is rounded from the
    float, as Gf converts a Python number)."""
    if precision == "double":
        return value
    value = value.astype(np.float32)
    return (value.astype(np.float16) if precision == "half" else value).astype(np.float64)


def _max_abs(A: np.ndarray) -> np.ndarray:
    return np.abs(A).reshape(len(A), -1).max(axis=1, initial=0.0)


def _write(layer: Sdf.Layer, plans: list[_Plan], local: np.ndarray) -> None:
    """Write the plans' changed values on ``layer`` (every Usd read done first, then
    one change block), with the samples ``set_value`` would copy or key; a plan with a
    ``fallback`` gets its single transform op (:func:`_replacement`), or its added one."""
    edits = []
    replacements = []
    replaced = [plan for plan in plans if plan.fallback is not None and plan.remainder is None]
    matrices = iter(_gf_values(_matrix_op(), local[[plan.rows.start for plan in replaced]].reshape(-1, 4, 4)))
    grown = []
    for plan in plans:
        if plan.shape is not None:
            order = Vt.TokenArray([RESET_TOKEN] * plan.stack.reset + [op.token for op in plan.shape])
            values = []
            for i, value in plan.solved[0].items():
                op, k = plan.shape[i], plan.source[i]
                info = None if k is None else plan.stack.ops[k]
                if info is None:
                    type_name = _value_type(op.op_type, op.precision)
                else:
                    type_name = info.type_name or info.attribute.GetTypeName()
                values.append((op.attr_name, type_name, value))
            grown.append((plan.prim.GetPath(), order, values))
            continue
        if plan.remainder is not None:
            order = Vt.TokenArray([RESET_TOKEN] * plan.stack.reset + [op.token for op in plan.stack.ops] + [plan.remainder])
            added = [solved[len(plan.stack.ops)] for solved in plan.solved]
            entries = dict(zip([None, *plan.sample_times.tolist()], added)) if _hidden(plan) else added[0]
            replacements.append((plan.prim.GetPath(), [], order, plan.remainder, entries))
            continue
        if plan.fallback is not None:
            replacements.append(_replacement(plan, next(matrices)))
            continue
        by_op: dict[int, dict] = {}
        for j, t in enumerate(plan.times):
            for i, value in plan.solved[j].items():
                by_op.setdefault(i, {})[t] = value
        prim_path = plan.prim.GetPath()
        owner = layer.GetPrimAtPath(prim_path)
        for i, written in by_op.items():
            info = plan.stack.ops[i]
            attr = info.attribute
            entries = {}
            if plan.times != [None]:
                entries = _kept_samples(layer, attr, plan, info)
            elif _hidden(plan):
                entries = _copied_samples(layer, attr)
            entries.update(written)
            path = prim_path.AppendProperty(info.attr_name)
            spec = None if owner is None else layer.GetAttributeAtPath(path)
            type_name = None if spec is not None else info.type_name or attr.GetTypeName()
            edits.append((prim_path, path, spec, type_name, entries))
    with Sdf.ChangeBlock():
        for prim_path, order, values in grown:
            owner = Sdf.CreatePrimInLayer(layer, prim_path)
            _spec_of(owner, "xformOpOrder", Sdf.ValueTypeNames.TokenArray, Sdf.VariabilityUniform).default = order
            for name, type_name, value in values:
                _spec_of(owner, name, type_name).default = value
        for prim_path, removed, order, name, entries in replacements:
            owner = Sdf.CreatePrimInLayer(layer, prim_path)
            for removed_name in removed:
                owner.RemoveProperty(owner.properties[removed_name])
            spec = _spec_of(owner, name, Sdf.ValueTypeNames.Matrix4d)
            _spec_of(owner, "xformOpOrder", Sdf.ValueTypeNames.TokenArray, Sdf.VariabilityUniform).default = order
            if not isinstance(entries, dict):
                spec.default = entries
                continue
            for t, value in entries.items():
                if t is None:
                    spec.default = value
                else:
                    layer.SetTimeSample(spec.path, t, value)
        owner, owner_path = None, None
        for prim_path, path, spec, type_name, entries in edits:
            if spec is None:
                if owner_path != prim_path:
                    owner, owner_path = Sdf.CreatePrimInLayer(layer, prim_path), prim_path
                spec = Sdf.AttributeSpec(owner, path.name, type_name)
            for t, value in entries.items():
                if t is None:
                    spec.default = value
                else:
                    layer.SetTimeSample(path, t, value)


def _spec_of(owner: Sdf.PrimSpec, name: str, type_name: Sdf.ValueTypeName,
             variability=Sdf.VariabilityVarying) -> Sdf.AttributeSpec:
    """``owner``'s attribute spec ``name``, created (of ``type_name``) when it has none."""
    spec = owner.attributes.get(name)
    return spec if spec is not None else Sdf.AttributeSpec(owner, name, type_name, variability)


def _replacement(plan: _Plan, local: Gf.Matrix4d) -> tuple:
    """What ``author_local``'s fallback writes for ``plan`` (a stack written at one
    time): its op attributes removed, xformOpOrder ``[!resetXformStack!,]
    xformOp:transform``, the transform holding ``local`` at the written time and the
    current local at the stack's default (when it has one), at the prim's other kept
    times and (a time-sampled stack written at the default time) at its sample
    times.  Returns ``(prim path, removed names, order, transform op name, {time: value})``."""
    time = plan.times[0]
    default = [None] if any(v is not None for v in plan.values[0]) else []
    baked = [t for t in default + plan.keep + (plan.sample_times.tolist() if _hidden(plan) else []) if t != time]
    entries = {}
    if baked:
        xformable = UsdGeom.Xformable(plan.prim)
        if len(plan.sample_times):  # the local of each time
            entries = {t: _gf_value("transform", "double", np.array(xformable.GetLocalTransformation(Usd.TimeCode(t))))
                       for t in baked}
        else:  # one local at every time
            current = _gf_value("transform", "double", np.array(xformable.GetLocalTransformation()))
            entries = {t: current for t in baked}
    entries[time] = local
    names = sorted({info.attr_name for info in plan.stack.ops} - {"xformOp:transform"})
    order = Vt.TokenArray(([RESET_TOKEN] if plan.stack.reset else []) + ["xformOp:transform"])
    return plan.prim.GetPath(), names, order, "xformOp:transform", entries


def _copied_samples(layer: Sdf.Layer, attr: Usd.Attribute) -> dict:
    """The samples ``set_value`` copies onto ``layer`` before a default-time write:
    the attribute's composed samples when ``layer`` holds none of them ({} else)."""
    composed = attr.GetTimeSamples()
    if not composed or layer.GetNumTimeSamplesForPath(attr.GetPath()):
        return {}
    return {t: attr.Get(Usd.TimeCode(t)) for t in composed}


def _kept_samples(layer: Sdf.Layer, attr: Usd.Attribute, plan: _Plan, info) -> dict:
    """The samples ``set_value`` authors on ``layer`` before an op's first timed
    write, so that every other time keeps its value: the weaker layers' samples
    copied (when ``layer`` holds none), and the written times the op has no sample
    at (for a static op, also the stack's other sample times), keyed with their
    current value."""
    composed = attr.GetTimeSamples()
    if composed:
        have = set(composed)
        copied = [] if layer.GetNumTimeSamplesForPath(attr.GetPath()) else composed
        keyed = list(copied) + [t for t in plan.keep if t not in have]
    else:
        keyed = sorted(set(plan.keep) | set(plan.sample_times.tolist()))
    identity = _gf_value(info.op_type, info.precision, _IDENTITY_VALUES[info.op_type])
    entries = {}
    for t in keyed:
        value = attr.Get(Usd.TimeCode(t))
        entries[t] = identity if value is None else value
    return entries


def _results(plans: list[_Plan], ops: str, orders: dict) -> list[list[AuthorResult]]:
    """Per plan, its results (``orders``: one tuple per distinct xformOpOrder, shared)."""
    results = []
    for plan in plans:
        if plan.shape is not None:
            order = ("!resetXformStack!",) * plan.stack.reset + tuple(op.token for op in plan.shape)
            note = f"added {', '.join(plan.added)} for what the stack could not hold"
            residual = plan.residual[0]
            results.append([AuthorResult("preserve", order, None, residual if plan.reduced[0] else None, residual, (),
                                         (note,))])
            continue
        hidden = (HIDDEN_DEFAULT_NOTE,) if _hidden(plan) else ()
        if plan.remainder is not None:
            order = ("!resetXformStack!",) * plan.stack.reset + tuple(op.token for op in plan.stack.ops) + (plan.remainder,)
            note = (f"its ops are kept (a weaker layer holds them, which this layer cannot remove) "
                    f"and {plan.remainder} added for what they cannot hold")
            baked = tuple(plan.sample_times.tolist()) if hidden else ()
            results.append([AuthorResult("matrix", order, plan.fallback, None, max(plan.residual), baked,
                                         (*hidden, note, *((baked_note(baked),) if baked else ())))])
            continue
        if plan.fallback is not None:
            baked = (None,) if plan.times != [None] and any(v is not None for v in plan.values[0]) else ()
            baked = tuple(plan.sample_times.tolist()) if hidden else baked
            notes = hidden + ((baked_note(baked),) if baked else ())
            ops_written = orders.setdefault(("!resetXformStack!",) * plan.stack.reset + ("xformOp:transform",),
                                            ("!resetXformStack!",) * plan.stack.reset + ("xformOp:transform",))
            results.append([AuthorResult("matrix", ops_written, plan.fallback, None, 0.0, baked, notes)])
            continue
        order = tuple(plan.stack.order)
        order = orders.setdefault(order, order)
        results.append([AuthorResult(ops, order, None, residual if reduced else None, residual, (), hidden)
                        for residual, reduced in zip(plan.residual, plan.reduced)])
    return results
