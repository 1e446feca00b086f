"""Op stacks of a whole stage, read once per distinct stack shape.

Reading a prim's op stack (:func:`usd_xform.read.read_op_stack`) costs far more than
opening the prim, and a stage has few distinct stacks: a prim's stack issues, unused
ops and XformCommonAPI compatibility depend only on its ``xformOpOrder`` tokens and on
which ``xformOp:`` attributes it authors.  :func:`stack_groups` reads those two per
prim (two cheap usd-core calls), groups prims by them, and parses one representative
stack per group; the rules then report per member.  The instance proxies that repeat a
prototype's first instance are left out (:func:`usd_xform.check.prototypes.repeated_rows`).  Op values are read only where a
rule needs them: orient ops (every prim that has one) and rotate ops of time-sampled
prims.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np
from pxr import Gf, Usd, UsdGeom, Vt

from usd_xform.check.prototypes import repeated_rows
from usd_xform.check.rules._base import CheckContext
from usd_xform.read import OpStack, captured_diagnostics, op_value, read_op_stack
from usd_xform.read.forked import map_ranges
from usd_xform.read.opstack import order_key, stack_parts

#: Gf quaternion types and the Vt arrays that convert a list of them in one call;
#: the arrays' memory holds ``(x, y, z, w)`` per quaternion.
_QUATERNION_ARRAYS = {Gf.Quatf: Vt.QuatfArray, Gf.Quatd: Vt.QuatdArray, Gf.Quath: Vt.QuathArray}

#: Rotate op types whose values are euler angles (degrees, packed x, y, z).
ROTATE_OPS = frozenset(
    ("rotateX", "rotateY", "rotateZ", "rotateXYZ", "rotateXZY", "rotateYXZ", "rotateYZX", "rotateZXY", "rotateZYX")
)


@dataclass
class StackGroup:
    """Prims whose op stacks have the same shape.

    Attributes
    ----------
    stack : OpStack
        The stack of the first member (its ``prim`` names that member).
    members : ndarray of int, shape (M,)
        Rows (in ``ctx.xforms``) of the prims sharing it, in stage order.
    """

    stack: OpStack
    members: np.ndarray
    _common_api: bool | None = None

    def issues(self) -> list[tuple[str, str, str]]:
        """``(kind, token, message)`` of the stack's issues, the message without the
        representative's path (it holds for every member)."""
        rep = f"{self.stack.prim}: "
        return [(issue.kind, issue.token, issue.message.removeprefix(rep)) for issue in self.stack.issues]

    def common_api_compatible(self, stage: Usd.Stage) -> bool:
        """usd-core's verdict (``UsdGeom.XformCommonAPI``) on the representative."""
        if self._common_api is None:
            with captured_diagnostics():  # usd-core warns again about entries the reader reports
                self._common_api = bool(UsdGeom.XformCommonAPI(stage.GetPrimAtPath(self.stack.prim)))
        return self._common_api


def _group_rows(prims: list[Usd.Prim], skip: np.ndarray | None, start: int, stop: int) -> dict[tuple, np.ndarray]:
    """The rows ``start:stop`` but those ``skip`` (N,) bool marks (None: none), by
    op-stack signature (:func:`usd_xform.read.opstack.stack_signature`), keys in order
    of first row; each group's rows an int64 array (8 bytes a row to keep and to pickle
    back from a forked reader, not a Python int).  The xformOpOrder values of one set of
    op names are told apart by ``==`` (far cheaper than a key per prim); each distinct
    one becomes a key once."""
    rows = range(start, stop) if skip is None else (np.flatnonzero(~skip[start:stop]) + start).tolist()
    by_names: dict[tuple, list[tuple[object, list[int]]]] = {}  # op names -> [(xformOpOrder value, rows)]
    keyed: dict[tuple, list[int]] = {}  # past the values compared per set of names: by key
    for i, (order, names) in zip(rows, map(stack_parts, map(prims.__getitem__, rows))):
        orders = by_names.setdefault(names, [])
        for value, members in orders:
            if _same_order(value, order):
                members.append(i)
                break
        else:
            if len(orders) < _COMPARED_ORDERS:
                orders.append((order, [i]))
            else:
                keyed.setdefault((order_key(order), names), []).append(i)
    groups = [((order_key(order), names), members) for names, orders in by_names.items() for order, members in orders]
    groups += keyed.items()
    return {key: np.array(members, dtype=np.int64) for key, members in sorted(groups, key=lambda group: group[1][0])}


#: xformOpOrder values compared by ``==`` per set of op names; the further distinct ones
#: (a file whose every prim orders the same ops differently) are grouped by key, so
#: that grouping stays linear in the prims.
_COMPARED_ORDERS = 16


def _same_order(a, b) -> bool:
    """Whether two xformOpOrder values give the same :func:`~usd_xform.read.opstack.order_key`."""
    if isinstance(a, Vt.TokenArray) and isinstance(b, Vt.TokenArray):
        return a == b
    return order_key(a) == order_key(b)


#: The rules that read :func:`stack_groups` (the matrix rules only for the op a finding
#: names): a check running one of them reads the op stacks with the locals.  A rule
#: left out still gets its groups, from a pass of their own.
STACK_RULES = frozenset(("XF006", "XF008", "XF009", "XF010", "XF011", "XF012", "XF013", "XF014", "XF015"))


def signature_pass(stage: Usd.Stage, codes) -> Callable[[list[Usd.Prim], int, int], dict] | None:
    """The op-stack grouping as an ``extra`` pass of :func:`usd_xform.read.read_stage`
    (read with the locals, in the same processes) when one of the rule ``codes`` reads
    the groups (:data:`STACK_RULES`) and every row is grouped: on a stage without native
    instances (:func:`usd_xform.check.prototypes.repeated_rows` marks none).  None
    elsewhere: :func:`stack_groups` then reads on first use, after the repeated
    instance proxies are known."""
    if STACK_RULES.isdisjoint(codes) or stage.GetPrototypes():
        return None
    return partial(_group_rows_of, None)


def _group_rows_of(skip: np.ndarray | None, prims: list[Usd.Prim], start: int, stop: int) -> dict[tuple, np.ndarray]:
    return _group_rows(prims, skip, start, stop)


def stack_groups(ctx: CheckContext) -> list[StackGroup]:
    """Every Xformable (but the repeated instance proxies) grouped by op-stack shape
    (cached on the context)."""

    def compute(ctx: CheckContext) -> list[StackGroup]:
        groups: dict[tuple, list[np.ndarray]] = {}
        parts, ctx.xforms.extra_parts = ctx.xforms.extra_parts, None  # read with the locals (signature_pass): taken
        if parts is None:
            parts = ctx.xforms.map_ranges(partial(_group_rows, ctx.xforms.prims, repeated_rows(ctx)))
        for part in parts:  # rows in order
            for key, rows in part.items():
                groups.setdefault(key, []).append(rows)
        return [
            StackGroup(read_op_stack(ctx.xforms.prims[int(rows[0][0])]), np.concatenate(rows))
            for rows in groups.values()
        ]

    return ctx.shared("stack_groups", compute)


def group_of(ctx: CheckContext, row: int) -> StackGroup:
    """The group of the prim at ``row``."""

    def compute(ctx: CheckContext) -> np.ndarray:
        index = np.full(len(ctx.xforms), -1, dtype=np.int64)  # -1: a repeated instance proxy
        for g, group in enumerate(stack_groups(ctx)):
            index[group.members] = g
        return index

    return stack_groups(ctx)[int(ctx.shared("stack_group_index", compute)[row])]


def stack_issue_findings(ctx: CheckContext, rule, kind: str):
    """The findings of ``rule`` for the malformed xformOpOrder entries of ``kind``
    (see :class:`usd_xform.read.StackIssue`)."""
    paths = ctx.xforms.paths
    for group in stack_groups(ctx):
        issues = [(token, message) for k, token, message in group.issues() if k == kind]
        for token, message in issues:
            for i in group.members:
                yield rule.finding(ctx, paths[i], message, attr="xformOpOrder", data={"token": token})


def _op_samples(ctx: CheckContext, wanted, members_of, with_default: bool, convert) -> tuple[list, list, list, object]:
    """Every value of the ops of types ``wanted`` of the prims ``members_of(group)``:
    per value its prim row, op, time (None = default), in order of group, prim, op,
    then time (default first), and ``convert(values)`` of the Gf values usd-core gives.
    Read over ``ctx.xforms.jobs`` processes; the time samples only of the prims whose
    ops have some (``StageXforms.sample_times``)."""
    reads = []  # (row, op), in report order
    for group in stack_groups(ctx):
        ops = [op for op in group.stack.ops if op.op_type in wanted]
        if ops:
            reads += [(i, op) for i in members_of(group).tolist() for op in ops]
    prims, names = ctx.xforms.prims, [op.attr_name for _, op in reads]
    sample_times = ctx.xforms.sample_times
    default = Usd.TimeCode.Default()

    def read(start: int, stop: int) -> tuple[list[int], list[float | None], object]:
        which, times, values = [], [], []
        for k in range(start, stop):
            row = reads[k][0]
            attr = prims[row].GetAttribute(names[k])
            found = [(None, attr.Get(default))] if with_default else []
            if len(sample_times[row]):
                found += [(float(t), attr.Get(t)) for t in attr.GetTimeSamples()]
            for t, value in found:
                if value is not None:
                    which.append(k)
                    times.append(t)
                    values.append(value)
        return which, times, convert(values)

    parts = map_ranges(read, len(reads), ctx.xforms.jobs)
    which = [k for part in parts for k in part[0]]
    return ([reads[k][0] for k in which], [reads[k][1] for k in which], [t for part in parts for t in part[1]],
            [part[2] for part in parts])


def _quaternions(values: list) -> np.ndarray:
    """Gf quaternions -> shape (K, 4) float64 ``(w, x, y, z)``, one Vt conversion per
    quaternion type (:func:`usd_xform.read.op_value` per value otherwise)."""
    out = np.empty((len(values), 4))
    by_type: dict[type, list[int]] = {}
    for k, value in enumerate(values):
        by_type.setdefault(type(value), []).append(k)
    if not by_type.keys() <= _QUATERNION_ARRAYS.keys():  # not a quaternion: as the reader converts it
        return np.array([op_value(v) for v in values], dtype=np.float64).reshape(-1, 4)
    for kind, rows in by_type.items():
        xyzw = np.asarray(_QUATERNION_ARRAYS[kind]([values[k] for k in rows]), dtype=np.float64).reshape(-1, 4)
        out[rows] = xyzw[:, [3, 0, 1, 2]]
    return out


@dataclass
class OrientSamples:
    """Every authored orient op value, one row per (op, time): ``prim_index`` (R,),
    ``attr`` (R,) object, ``time`` (R,) (NaN = default value), ``values`` (R, 4)
    ``(w, x, y, z)`` as authored, ``precision`` (R,) object (``half``, ``float``,
    ``double``: the op's)."""

    prim_index: np.ndarray
    attr: np.ndarray
    time: np.ndarray
    values: np.ndarray
    precision: np.ndarray


def orient_samples(ctx: CheckContext) -> OrientSamples:
    """Every orient op value (default and samples) of the stage."""

    def compute(ctx: CheckContext) -> OrientSamples:
        rows, ops, times, values = _op_samples(ctx, {"orient"}, lambda g: g.members, True, _quaternions)
        return OrientSamples(
            np.array(rows, dtype=np.int64),
            np.array([op.attr_name for op in ops], dtype=object),
            np.array([np.nan if t is None else t for t in times], dtype=np.float64),
            np.concatenate(values),
            np.array([op.precision for op in ops], dtype=object),
        )

    return ctx.shared("orient_samples", compute)


@dataclass
class RotateTrack:
    """The time samples of one rotate op: ``values`` (T, 3) or (T, 1), degrees."""

    prim: str
    attr: str
    op_type: str
    times: np.ndarray
    values: np.ndarray


def rotate_tracks(ctx: CheckContext) -> list[RotateTrack]:
    """Every rotate op with two or more time samples (only time-sampled prims are read)."""
    animated = np.zeros(len(ctx.xforms), dtype=bool)
    animated[ctx.xforms.animated] = True
    runs: dict[tuple[int, str], list] = {}
    rows, ops, times, values = _op_samples(ctx, ROTATE_OPS, lambda g: g.members[animated[g.members]], False,
                                           lambda found: [op_value(value).reshape(-1) for value in found])
    for i, op, t, value in zip(rows, ops, times, (v for part in values for v in part), strict=True):
        runs.setdefault((i, op.attr_name), [op.op_type, [], []])
        runs[(i, op.attr_name)][1].append(t)
        runs[(i, op.attr_name)][2].append(value)
    return [
        RotateTrack(ctx.xforms.paths[i], attr, op_type, np.array(times), np.array(values))
        for (i, attr), (op_type, times, values) in runs.items()
        if len(times) >= 2
    ]
