"""The batched arrays the rules share, computed once per file and cached on the
:class:`~usd_xform.check.rules.CheckContext` (the prim worlds, which one rule reads, are
not kept: :func:`world_rows`).

Everything a matrix rule looks at is a :class:`MatrixRows`: a stack of (R, 4, 4)
matrices with, per row, where it comes from (prim, joint, attribute, time).  One call
of :func:`usd_xform.xmath.matrix_metrics` per source covers every prim (or joint) at
every time; rules then only loop over the rows they report.

Which rows exist (DESIGN: report only what someone authored):

* prim locals: the default value where the stack's default is authored
  (``StageXforms.default_authored``), and every authored time sample of the prim;
  with ``--time T``, every prim at ``T`` instead; not the instance proxies that repeat
  a prototype's first instance (:func:`usd_xform.check.prototypes.repeated_rows`);
* prim worlds: ``(prim, t)`` where the prim or an ancestor (up to a reset) has a
  local row at ``t``; for the default time, only where the prim and all those
  ancestors have an authored default;
* skinned prims: ``primvars:skel:geomBindTransform``, default value and samples;
* skeletons: ``bindTransforms`` and ``restTransforms`` (default value) per joint,
  and every SkelAnimation sample per animated joint.

PointInstancer instances are checked apart, in chunks (:mod:`usd_xform.check.instances`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields
from functools import cached_property

import numpy as np
from pxr import Usd

from usd_xform.check.prototypes import repeated_rows
from usd_xform.check.rules._base import CheckContext
from usd_xform.check.stacks import group_of, orient_samples
from usd_xform.read import GEOM_BIND_TRANSFORM, op_value
from usd_xform.xmath import Metrics, depths_from_parents, matrix_metrics, op_matrix

#: Relative spread of a basis's row lengths above which its scale counts as non-uniform.
NONUNIFORM_TOLERANCE = 1e-6

#: Largest deviation of a last-column entry from (0, 0, 0, 1) that is rounding, not a
#: projective matrix (exporters write 1.0000000000000002).
PROJECTIVE_TOLERANCE = 1e-9

#: Per problem kind (the ``kind`` of :meth:`MatrixRows.site`), whether one op's own
#: matrix shows it; used to name the op attribute responsible for a prim finding.
_OP_SHOWS: dict[str, Callable] = {
    "shear": lambda m, ctx: m.shear_angle > ctx.options.shear_tolerance,
    "reflection": lambda m, ctx: m.determinant < 0,
    "singular": lambda m, ctx: m.singular,
    "non-finite": lambda m, ctx: m.non_finite,
}


def is_projective(matrices: np.ndarray) -> np.ndarray:
    """(..., 4, 4) -> (...) bool: last column off (0, 0, 0, 1) beyond the tolerance."""
    return np.abs(matrices[..., :, 3] - _AFFINE_COLUMN).max(axis=-1) > PROJECTIVE_TOLERANCE


_AFFINE_COLUMN = np.array([0.0, 0.0, 0.0, 1.0])


#: Matrices per :func:`usd_xform.xmath.matrix_metrics` call: bounds its temporaries
#: (a few times the input) on million-prim stages.
METRICS_CHUNK = 1 << 16


def _chunks(matrices):
    """``matrices`` (an ndarray or :class:`GatheredMatrices`, (R, 4, 4)) as ndarrays of
    at most :data:`METRICS_CHUNK` rows."""
    for k in range(0, max(len(matrices), 1), METRICS_CHUNK):
        yield matrices[k:k + METRICS_CHUNK]


def _metrics(matrices, ctx: CheckContext) -> Metrics:
    """:func:`usd_xform.xmath.matrix_metrics` of (R, 4, 4) ``matrices``, in chunks."""
    tolerance = ctx.options.singular_tolerance
    parts = [matrix_metrics(chunk, singular_tolerance=tolerance) for chunk in _chunks(matrices)]
    if len(parts) == 1:
        return parts[0]
    return Metrics(**{f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(Metrics)})


class GatheredMatrices:
    """The (R, 4, 4) matrices of a prim source, read where they are kept instead of
    copied: row ``k`` is ``source(rows[k:k + 1], time)[0]`` at time ``times[k]`` (NaN =
    default), ``source`` a :class:`usd_xform.read.StageXforms` ``local_of`` or
    ``world_of``.  A million-prim stage's locals and worlds then exist once, and the
    metrics gather them a chunk at a time.

    Indexing with an int, a slice, an index or mask array, or a tuple starting with one
    of those (``m[hits, :, 3]``) returns a new ndarray of those rows.
    """

    def __init__(self, rows: np.ndarray, times: np.ndarray, source: Callable):
        self._rows, self._times, self._source = rows, times, source

    @property
    def shape(self) -> tuple[int, int, int]:
        return (len(self._rows), 4, 4)

    def __len__(self) -> int:
        return len(self._rows)

    def __getitem__(self, index) -> np.ndarray:
        rest = ()
        if isinstance(index, tuple):
            index, rest = index[0], index[1:]
        if isinstance(index, slice):
            positions = np.arange(*index.indices(len(self)))
        else:
            positions = np.arange(len(self))[index]
        if positions.ndim == 0:
            return _matrices_at(self._rows[[positions]], self._times[[positions]], self._source)[0][rest]
        return _matrices_at(self._rows[positions], self._times[positions], self._source)[(slice(None), *rest)]


def _time(value: float) -> float | None:
    return None if np.isnan(value) else float(value)


@dataclass
class MatrixRows:
    """Matrices of one source with where each row comes from.

    Attributes
    ----------
    what : str
        How messages name the matrix (``local matrix``, ``bind transform``, ...).
    matrices : ndarray or GatheredMatrices, shape (R, 4, 4)
    prim : ndarray of object, shape (R,)
        Prim path per row (the prim, the Skeleton or the SkelAnimation).
    time : ndarray, shape (R,)
        Time code per row; NaN for the default value.
    joint : ndarray of object, shape (R,), or None
        Joint path per row (skeleton sources).
    attr : ndarray of object, shape (R,), or None
        Attribute per row; None for prim locals, whose responsible op attribute is
        found per finding (:meth:`site`).
    ctx : CheckContext
    prim_index : ndarray of int, shape (R,), or None
        Row in ``ctx.xforms`` (prim sources).
    culprit : callable, optional
        ``(row, kind) -> attribute name``: the attribute responsible for a problem of
        ``kind`` at a row, for sources without a per-row ``attr``.
    """

    what: str
    matrices: np.ndarray | GatheredMatrices
    prim: np.ndarray
    time: np.ndarray
    ctx: CheckContext = field(repr=False)
    joint: np.ndarray | None = None
    attr: np.ndarray | None = None
    prim_index: np.ndarray | None = None
    culprit: Callable[[int, str], str | None] | None = field(default=None, repr=False)

    @cached_property
    def metrics(self):
        """:func:`usd_xform.xmath.matrix_metrics` of every row (one batched call)."""
        return _metrics(self.matrices, self.ctx)

    @cached_property
    def finite(self) -> np.ndarray:
        """Rows without NaN or Inf, shape (R,) bool."""
        return ~self.metrics.non_finite

    @property
    def singular(self) -> np.ndarray:
        """Rows whose volume vanishes (relative to the longest basis row), shape (R,) bool."""
        return self.metrics.singular

    @cached_property
    def regular(self) -> np.ndarray:
        """Finite, non-singular rows: where determinant signs and shear angles mean something."""
        return self.finite & ~self.singular

    @cached_property
    def projective(self) -> np.ndarray:
        """Rows whose last column is not (0, 0, 0, 1) beyond :data:`PROJECTIVE_TOLERANCE`."""
        return np.concatenate([is_projective(chunk) for chunk in _chunks(self.matrices)])

    def label(self, site: dict) -> str:
        """How a message names the matrix of ``site``: ``what``, plus the responsible
        attribute where it was found per finding (``local matrix (xformOp:scale)``)."""
        attr = site["attr"]
        if self.attr is None and attr and attr != "xformOpOrder":
            return f"{self.what} ({attr})"
        return self.what

    def site(self, i: int, kind: str | None) -> dict:
        """The finding fields (prim, time, joint, attr) of row ``i``; ``kind`` names the
        problem so that a prim finding can name the op that causes it."""
        attr = None
        if self.attr is not None:
            attr = self.attr[i]
        elif self.culprit is not None and kind is not None:
            attr = self.culprit(i, kind)
        return {
            "prim": self.prim[i],
            "time": _time(self.time[i]),
            "joint": None if self.joint is None else self.joint[i],
            "attr": attr,
        }


# -- prims ------------------------------------------------------------------------


def _effective_parents(ctx: CheckContext) -> np.ndarray:
    xf = ctx.xforms
    return np.where(xf.resets, -1, xf.parent_index)


def _local_row_index(ctx: CheckContext) -> tuple[np.ndarray, np.ndarray]:
    """(prim rows, times) of every prim local to check; NaN time = default."""
    xf = ctx.xforms
    n = len(xf)
    checked = ~repeated_rows(ctx)
    if ctx.options.time is not None:
        rows = np.flatnonzero(checked)
        return rows, np.full(len(rows), float(ctx.options.time))
    counts = np.fromiter((len(t) for t in xf.sample_times), dtype=np.int64, count=n)
    defaults = np.flatnonzero(xf.default_authored & checked)
    sampled = np.repeat(np.arange(n), counts)
    times = np.concatenate([np.zeros(0), *xf.sample_times]) if counts.any() else np.zeros(0)
    keep = checked[sampled]
    return np.concatenate([defaults, sampled[keep]]), np.concatenate([np.full(len(defaults), np.nan), times[keep]])


def _matrices_at(rows: np.ndarray, times: np.ndarray, source: Callable) -> np.ndarray:
    """``source(rows, time)`` gathered per distinct time, shape (R, 4, 4)
    (``StageXforms.local_of``: only the rows asked for are gathered)."""
    out = np.empty((len(rows), 4, 4))
    for t, members in _by_time(times):
        out[members] = source(rows[members], _time(t))
    return out


def _paths(ctx: CheckContext) -> np.ndarray:
    """``ctx.xforms.paths`` as an object array, shape (N,) (cached on the context)."""
    return ctx.shared("path_array", lambda ctx: np.array(ctx.xforms.paths, dtype=object))


def _by_time(times: np.ndarray):
    """Yield ``(time, positions)`` per distinct time (NaN = default first)."""
    default = np.isnan(times)
    if default.any():
        yield np.nan, np.flatnonzero(default)
    timed = np.flatnonzero(~default)
    if len(timed):
        order = timed[np.argsort(times[timed], kind="stable")]
        values, starts = np.unique(times[order], return_index=True)
        for t, members in zip(values, np.split(order, starts[1:])):
            yield t, members


def local_rows(ctx: CheckContext) -> MatrixRows:
    """Every prim local matrix to check (see the module docstring)."""

    def compute(ctx: CheckContext) -> MatrixRows:
        xf = ctx.xforms
        rows, times = _local_row_index(ctx)
        paths = _paths(ctx)
        result = MatrixRows(
            what="local matrix",
            matrices=GatheredMatrices(rows, times, xf.local_of),
            prim=paths[rows] if len(rows) else np.zeros(0, dtype=object),
            time=times,
            ctx=ctx,
            prim_index=rows,
        )
        result.culprit = lambda i, kind: _culprit_op(ctx, int(rows[i]), _time(times[i]), kind)
        return result

    return ctx.shared("local_rows", compute)


def _culprit_op(ctx: CheckContext, row: int, time: float | None, kind: str) -> str:
    """Name of the first op whose own matrix shows ``kind`` at ``time``; else
    ``xformOpOrder`` (the problem comes from how the ops combine)."""
    ops = group_of(ctx, row).stack.ops
    if ops:
        prim = ctx.xforms.prims[row]
        code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
        matrices = []
        for op in ops:
            value = prim.GetAttribute(op.attr_name).Get(code)
            matrices.append(np.eye(4) if value is None else op_matrix(op.op_type, op_value(value), inverse=op.inverse))
        matrices = np.stack(matrices)
        shows = is_projective(matrices) if kind == "projective" else _OP_SHOWS[kind](_metrics(matrices, ctx), ctx)
        hits = np.flatnonzero(shows)
        if len(hits):
            return ops[int(hits[0])].attr_name
    return "xformOpOrder"


@dataclass
class WorldRows(MatrixRows):
    """Prim world matrices with, per row, whether the local is orthogonal and the
    nearest ancestor whose local has non-uniform scale or shear (-1: none)."""

    local_orthogonal: np.ndarray | None = None
    ancestor: np.ndarray | None = None


def _levels(parent: np.ndarray) -> list[np.ndarray]:
    """Rows of each tree level below the roots (level 1, 2, ...), parents first."""
    depth = depths_from_parents(parent)
    order = np.argsort(depth, kind="stable")
    bounds = np.searchsorted(depth[order], np.arange(1, int(depth.max(initial=0)) + 2))
    return [order[a:b] for a, b in zip(bounds[:-1], bounds[1:])]


def _propagate(flags: np.ndarray, parent: np.ndarray, levels: list[np.ndarray], combine) -> np.ndarray:
    """``flags[i] = combine(flags[i], flags[parent[i]])`` top-down, one level per pass."""
    out = flags.copy()
    for members in levels:
        out[members] = combine(out[members], out[parent[members]])
    return out


def _nearest_flagged_ancestor(flags: np.ndarray, parent: np.ndarray) -> np.ndarray:
    """Per node, the nearest strict ancestor with ``flags`` set, -1 for none."""
    anc = parent.copy()
    pending = np.flatnonzero(anc >= 0)
    while len(pending):
        pending = pending[~flags[anc[pending]]]
        anc[pending] = parent[anc[pending]]
        pending = pending[anc[pending] >= 0]
    return anc


def _nonuniform_or_sheared(local: np.ndarray, sheared: np.ndarray) -> np.ndarray:
    """Per matrix of ``local`` (N, 4, 4): non-uniform scale, or ``sheared`` (N,) bool."""
    norms = np.linalg.norm(local[:, :3, :3], axis=-1)
    top = norms.max(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        spread = (top - norms.min(axis=-1)) / top
    return (spread > NONUNIFORM_TOLERANCE) | sheared


def _local_flags(local: np.ndarray, ctx: CheckContext) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per matrix of ``local`` (N, 4, 4): sheared, non-finite, and non-uniform or
    sheared (a parent like that shears its children's worlds), each (N,) bool."""
    m = _metrics(local, ctx)
    sheared = m.shear_angle > ctx.options.shear_tolerance
    return sheared, m.non_finite, _nonuniform_or_sheared(local, sheared)


def _local_flags_at(xf, time: float, default: tuple, ctx: CheckContext) -> tuple:
    """:func:`_local_flags` of the locals at ``time``: the default time's, with only
    the time-sampled prims' recomputed (the others' locals are the same)."""
    rows = xf.animated
    out = tuple(flag.copy() for flag in default)
    for flag, at in zip(out, _local_flags(xf.local_of(rows, time), ctx)):
        flag[rows] = at
    return out


def world_rows(ctx: CheckContext) -> WorldRows:
    """Every prim world matrix to check, with its local's orthogonality and the
    ancestor a shear would come from.  Not cached on the context: one rule reads them
    (``sheared-world``), and the rows and their metrics are about 60 bytes a row, which
    a million-prim check would keep through every later rule."""
    xf = ctx.xforms
    n = len(xf)
    parent = _effective_parents(ctx)
    levels = _levels(parent)
    local = local_rows(ctx)
    parts: list[tuple[float, np.ndarray]] = []
    for t, members in _by_time(local.time):
        has = np.zeros(n, dtype=bool)
        has[local.prim_index[members]] = True
        if np.isnan(t):
            authored = _propagate(xf.default_authored, parent, levels, np.logical_and)
            rows = np.flatnonzero(_propagate(has, parent, levels, np.logical_or) & authored)
        else:
            rows = np.flatnonzero(_propagate(has, parent, levels, np.logical_or))
        parts.append((t, rows))
    rows = np.concatenate([np.zeros(0, dtype=np.int64), *(r for _, r in parts)])
    times = np.concatenate([np.zeros(0), *(np.full(len(r), t) for t, r in parts)])
    orthogonal = np.empty(len(rows), dtype=bool)
    ancestor = np.empty(len(rows), dtype=np.int64)
    start = 0
    default = _local_flags(xf.local(), ctx)
    for t, members in parts:
        stop = start + len(members)
        time = _time(t)
        sheared, non_finite, flags = default if time is None else _local_flags_at(xf, time, default, ctx)
        orthogonal[start:stop] = ~sheared[members] & ~non_finite[members]
        ancestor[start:stop] = _nearest_flagged_ancestor(flags, parent)[members]
        start = stop
    paths = _paths(ctx)
    return WorldRows(
        what="world matrix",
        matrices=GatheredMatrices(rows, times, xf.world_of),
        prim=paths[rows] if len(rows) else np.zeros(0, dtype=object),
        time=times,
        ctx=ctx,
        prim_index=rows,
        local_orthogonal=orthogonal,
        ancestor=ancestor,
    )


# -- skeletons --------------------------------------------------------------------


def _joint_rows(ctx: CheckContext, what: str, attr: str, pick: Callable) -> MatrixRows:
    matrices, prims, joints = [], [], []
    for skel in ctx.skeletons:
        m = pick(skel)
        if m is None or len(m) == 0:
            continue
        matrices.append(np.asarray(m, dtype=np.float64).reshape(-1, 4, 4))
        prims += [skel.path] * len(m)
        joints += [str(j) for j in skel.joints[: len(m)]]
    stacked = np.concatenate(matrices) if matrices else np.zeros((0, 4, 4))
    r = len(stacked)
    return MatrixRows(
        what=what,
        matrices=stacked,
        prim=np.array(prims, dtype=object),
        time=np.full(r, np.nan),
        ctx=ctx,
        joint=np.array(joints, dtype=object),
        attr=np.full(r, attr, dtype=object),
    )


_ANIM_ATTR = {"reflection": "scales", "singular": "scales", "shear": "rotations", "projective": "scales"}
_ANIM_CHANNELS = np.array(["translations", "rotations", "scales"], dtype=object)


def _animation_samples(anim) -> list[tuple[float | None, tuple]]:
    """``(time, (translations, rotations, scales))`` of every authored animation sample:
    the default values (if all authored), then every valid time sample."""
    found = []
    defaults = (anim.default_translations, anim.default_rotations, anim.default_scales)
    if all(d is not None for d in defaults):
        found.append((None, defaults))
    for k, t in enumerate(anim.times):
        if anim.valid[k]:
            found.append((float(t), (anim.translations[k], anim.rotations[k], anim.scales[k])))
    return found


def _animation_rows(ctx: CheckContext) -> MatrixRows:
    """Per SkelAnimation sample and driven joint, the joint-local matrix as usd-core
    computes it (:meth:`usd_xform.read.SkeletonData.joint_locals`)."""
    blocks, prims, joints, times, bad_channels = [], [], [], [], []
    for skel in ctx.skeletons:
        anim = skel.animation
        if anim is None:
            continue
        driven = np.flatnonzero(anim.joint_index >= 0)
        rows = anim.joint_index[driven]
        names = [str(anim.joints[k]) for k in driven]
        for time, channels in _animation_samples(anim):
            blocks.append(skel.joint_locals(time)[rows])
            prims += [anim.path] * len(rows)
            joints += names
            times.append(np.full(len(rows), np.nan if time is None else time))
            bad_channels.append(np.stack([~np.isfinite(np.asarray(c)[driven]).all(axis=-1) for c in channels]))
    matrices = np.concatenate(blocks) if blocks else np.zeros((0, 4, 4))
    nonfinite = np.concatenate(bad_channels, axis=1) if bad_channels else np.zeros((3, 0), dtype=bool)

    def culprit(i: int, kind: str) -> str:
        if kind == "non-finite":
            return _ANIM_CHANNELS[int(np.argmax(nonfinite[:, i]))]
        return _ANIM_ATTR[kind]

    return MatrixRows(
        what="animated joint transform",
        matrices=matrices,
        prim=np.array(prims, dtype=object),
        time=np.concatenate(times) if times else np.zeros(0),
        ctx=ctx,
        joint=np.array(joints, dtype=object),
        culprit=culprit,
    )


def _geom_bind_rows(ctx: CheckContext) -> MatrixRows:
    """Every authored ``primvars:skel:geomBindTransform`` (:func:`usd_xform.read.read_geom_binds`)."""
    binds = ctx.geom_binds
    return MatrixRows(
        what="geom bind transform",
        matrices=binds.matrices,
        prim=np.array(binds.prims, dtype=object),
        time=binds.time,
        ctx=ctx,
        attr=np.full(len(binds), GEOM_BIND_TRANSFORM, dtype=object),
    )


def matrix_rows(ctx: CheckContext) -> list[MatrixRows]:
    """Every matrix source a matrix rule checks: prim locals, skinned prims' geom bind
    transforms, then joint bind, rest and animated transforms."""

    def compute(ctx: CheckContext) -> list[MatrixRows]:
        sources = [local_rows(ctx)]
        if ctx.geom_binds is not None:
            sources.append(_geom_bind_rows(ctx))
        if ctx.skeletons:
            sources += [
                _joint_rows(ctx, "bind transform", "bindTransforms", lambda s: s.bind),
                _joint_rows(ctx, "rest transform", "restTransforms", lambda s: s.rest),
                _animation_rows(ctx),
            ]
        return [s for s in sources if len(s.matrices)]

    return ctx.shared("matrix_rows", compute)


# -- op values --------------------------------------------------------------------


@dataclass
class QuaternionRows:
    """Quaternions ``(w, x, y, z)`` as authored (not normalized), one per row, with
    where each comes from and the precision it was stored at (``half``, ``float``,
    ``double``; the tolerances follow it, :mod:`usd_xform.check.precision`)."""

    what: str
    values: np.ndarray
    prim: np.ndarray
    time: np.ndarray
    attr: np.ndarray
    precision: np.ndarray
    joint: np.ndarray | None = None

    def site(self, i: int) -> dict:
        return {
            "prim": self.prim[i],
            "time": _time(self.time[i]),
            "joint": None if self.joint is None else self.joint[i],
            "attr": self.attr[i],
        }


def quaternion_rows(ctx: CheckContext) -> list[QuaternionRows]:
    """Every orient op value (default and samples) and SkelAnimation rotation."""
    found = []
    orient = orient_samples(ctx)
    if len(orient.prim_index):
        paths = _paths(ctx)
        found.append(QuaternionRows("orient op", orient.values, paths[orient.prim_index], orient.time, orient.attr,
                                    orient.precision))
    for skel in ctx.skeletons:
        anim = skel.animation
        if anim is None:
            continue
        samples = _animation_samples(anim)
        if not samples:
            continue
        q = np.stack([np.asarray(channels[1], dtype=np.float64) for _, channels in samples])
        t = np.array([np.nan if time is None else time for time, _ in samples])
        t_count, k_count = q.shape[:2]
        found.append(
            QuaternionRows(
                "animated joint rotation",
                q.reshape(-1, 4),
                np.full(t_count * k_count, anim.path, dtype=object),
                np.repeat(t, k_count),
                np.full(t_count * k_count, "rotations", dtype=object),
                np.full(t_count * k_count, "float", dtype=object),  # quatf[]
                joint=np.array([str(j) for j in anim.joints] * t_count, dtype=object),
            )
        )
    return found
