"""Per-instance checks of every PointInstancer, one pass over its arrays per time.

Instance ``i`` of an instancer evaluates to ``L_i = S_i @ R_i @ T_i`` (row vectors):
``S_i`` its scale, ``R_i`` usd-core's matrix of its quaternion ``q`` *as authored*
(``R = (1 - |q|^2) I + |q|^2 R(q / |q|)``: not normalized, so a non-unit ``q`` scales
and shears the instance), ``T_i`` its position; its world is ``L_i @ W`` with ``W``
the instancer's world matrix.  What :func:`instance_checks` finds, per instancer:

* ``non-finite``: NaN or Inf in ``positions``, the orientation array or ``scales``;
* ``non-unit``: ``| |q| - 1 |`` above the tolerance of the array's precision
  (:mod:`usd_xform.check.precision`), zero included;
* ``singular``: ``L_i`` singular (a zero scale, or a degenerate non-unit ``q``);
* ``reflection``: ``det(L_i) < 0``: an odd number of negative scales (``det R >= 0``
  for every ``q``);
* ``proto-index``: ``protoIndices`` outside the ``prototypes`` targets;
* sheared worlds: ``L_i @ W`` sheared while ``L_i`` is not (an instance rotated
  under a non-uniformly scaled instancer), per instance over the times;
* array-length mismatches, per time.

Each array-level problem is looked for at the times that array is authored (its
default value, its time samples); ``singular`` and ``reflection`` at those of the
orientations and scales; sheared worlds also at the instancer's (and its ancestors')
transform samples.  With ``--time T``, only at ``T``.

Cost: the arrays come from usd-core without a copy (:mod:`usd_xform.read.instancers`)
and are checked in chunks of :data:`CHUNK` instances.  The screens of
:mod:`usd_xform.check.instance_screens` pass over every instance in the arrays' own
precision (a float32 ``|q|^2`` band, chunk minima and maxima of the scales and
protoIndices, a sum of the positions, and under a world that can shear instances the
Gram matrix of their world rows); the exact tests below, in float64 (per-instance
closed forms ``|q|^2``, ``det R = (1 - 2 v^2)^2 + 4 w^2 v^2`` with ``v^2 = x^2 + y^2 +
z^2``, ``det S``, and full 3x3 matrices for singular candidates and world shear),
run only on the instances the screens do not vouch for.  The screens never clear
an instance the exact tests would flag, so the findings are the exact tests'.
No per-instance Python.

Findings per (rule, instancer, array) are capped at ``max_instance_findings`` (in
time, then instance order); :class:`Hits` counts what it left out.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from usd_xform.check.instance_screens import Screens, Workspace, quaternion_columns
from usd_xform.check.precision import quaternion_tolerance, shear_tolerance
from usd_xform.check.rules._base import CheckContext, Rule
from usd_xform.check.samples import _local_flags, _nonuniform_or_sheared
from usd_xform.read.instancers import ORIENTATION_PRECISION, InstancerData, InstancerSample
from usd_xform.report.models import Finding
from usd_xform.xmath import det3, matrix_from_quaternion, shear_angle

__all__ = ["CHUNK", "Hits", "InstanceChecks", "Mismatch", "ShearedInstances", "instance_checks", "instance_findings"]

#: Instances checked at once: the screens' float32 temporaries (~20 columns of CHUNK
#: values) stay in the CPU caches, the per-chunk Python work is small next to them,
#: and the chunk arrays are reused (``instance_screens.Workspace``).  Measured: 16k and 32k
#: alike, 4k and 128k slower.  Memory stays bounded whatever the instance count.
CHUNK = 1 << 15


@dataclass
class Hits:
    """The instances of one instancer showing one problem in one array, over its times.

    Keeps the first ``limit`` (time, then instance order; all when ``limit`` is None)
    and counts the rest.

    Attributes
    ----------
    kind : str
        ``non-finite``, ``non-unit``, ``singular``, ``reflection`` or ``proto-index``.
    instancer : InstancerData
    attr : str
        The array (``positions``, ``orientations``, ``orientationsf``, ``scales``,
        ``protoIndices``).
    data : dict
        Put in every finding's ``data`` (the tolerance applied and the precision it
        followed, the prototype count, ...).
    kept : list of (time, indices (K,) int64, values (K,) float64)
        The kept hits per time: ``values`` are the measured quantity (``|q|``,
        the determinant, the proto index; NaN for non-finite, left out of ``data``).
    total : int
        Every hit, kept or not.
    first_left_out : (time, index) or None
        The first hit not kept.
    """

    kind: str
    instancer: InstancerData
    attr: str
    data: dict
    limit: int | None
    kept: list[tuple[float | None, np.ndarray, np.ndarray]] = field(default_factory=list)
    total: int = 0
    first_left_out: tuple[float | None, int] | None = None
    times: int = 0

    @property
    def kept_count(self) -> int:
        return sum(len(index) for _, index, _ in self.kept)

    def add(self, time: float | None, index: np.ndarray, values: np.ndarray) -> None:
        """Record hits ``index`` (sorted) with their ``values`` at ``time``."""
        if not len(index):
            return
        self.total += len(index)
        self.times += 1
        room = len(index) if self.limit is None else max(0, self.limit - self.kept_count)
        if room:
            self.kept.append((time, index[:room].copy(), np.array(values[:room])))
        if room < len(index) and self.first_left_out is None:
            self.first_left_out = (time, int(index[room]))


@dataclass
class ShearedInstances:
    """Per instance of one instancer, the times its world is sheared while it is not.

    Arrays have one entry per instance index seen (``first < 0``: never sheared).
    ``first`` indexes ``times``; ``ancestor`` per time is the nearest of the instancer
    and its ancestors whose local matrix has non-uniform scale or shear.
    """

    instancer: InstancerData
    tolerance: float
    times: list[float | None] = field(default_factory=list)
    ancestor: list[str | None] = field(default_factory=list)
    first: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    first_angle: np.ndarray = field(default_factory=lambda: np.zeros(0))
    largest: np.ndarray = field(default_factory=lambda: np.zeros(0))
    count: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def add(self, k: int, index: np.ndarray, angle: np.ndarray) -> None:
        """Record instances ``index`` sheared by ``angle`` (degrees) at ``times[k]``."""
        if not len(index):
            return
        need = int(index[-1]) + 1
        if need > len(self.first):
            grow = need - len(self.first)
            self.first = np.concatenate([self.first, np.full(grow, -1, dtype=np.int64)])
            self.first_angle = np.concatenate([self.first_angle, np.zeros(grow)])
            self.largest = np.concatenate([self.largest, np.zeros(grow)])
            self.count = np.concatenate([self.count, np.zeros(grow, dtype=np.int64)])
        new = self.first[index] < 0
        self.first[index[new]] = k
        self.first_angle[index[new]] = angle[new]
        self.largest[index] = np.maximum(self.largest[index], angle)
        self.count[index] += 1


@dataclass(frozen=True)
class Mismatch:
    """Per-instance arrays of one instancer whose lengths differ at one time.

    ``lengths`` has every array with a value then (``protoIndices`` first, 0 when
    absent); ``count`` is ``len(protoIndices)``, usd-core's instance count."""

    instancer: InstancerData
    time: float | None
    lengths: dict[str, int]
    count: int

    @property
    def wrong(self) -> list[str]:
        """The arrays whose length is not ``count`` (an empty ``orientations`` or
        ``scales`` means none, which usd-core accepts; ``positions`` never may be)."""
        return [name for name, n in self.lengths.items()
                if name != "protoIndices" and n != self.count and (n or name == "positions")]


@dataclass
class InstanceChecks:
    """Everything :func:`instance_checks` found; ``instances`` counts the instances
    checked (per instancer, its longest array over the times) and ``times`` the time
    codes checked (the default value aside)."""

    limit: int | None
    hits: dict[tuple[str, str, str], Hits] = field(default_factory=dict)
    sheared: list[ShearedInstances] = field(default_factory=list)
    mismatches: list[Mismatch] = field(default_factory=list)
    instances: int = 0
    times: set[float] = field(default_factory=set)

    def of(self, kind: str) -> list[Hits]:
        """The :class:`Hits` of ``kind``, in instancer order (then array order)."""
        return [h for (k, _, _), h in self.hits.items() if k == kind and h.total]

    def hits_for(self, kind: str, inst: InstancerData, attr: str, **data) -> Hits:
        """The :class:`Hits` of ``kind`` on array ``attr`` of ``inst`` (made with ``data``)."""
        key = (kind, inst.path, attr)
        if key not in self.hits:
            self.hits[key] = Hits(kind, inst, attr, data, self.limit)
        return self.hits[key]


def instance_checks(ctx: CheckContext) -> InstanceChecks:
    """The per-instance problems of every instancer of ``ctx`` (cached on it)."""

    def compute(ctx: CheckContext) -> InstanceChecks:
        found = InstanceChecks(limit=ctx.options.max_instance_findings)
        for inst in ctx.instancers:
            _scan(ctx, inst, found)
        return found

    return ctx.shared("instance_checks", compute)


def _chain(ctx: CheckContext, row: int) -> list[int]:
    """``row`` and its Xformable ancestors up to a reset or the root, nearest first."""
    xf = ctx.xforms
    chain = [row]
    while not xf.resets[chain[-1]] and xf.parent_index[chain[-1]] >= 0:
        chain.append(int(xf.parent_index[chain[-1]]))
    return chain


def _scan_times(ctx: CheckContext, inst: InstancerData, chain: list[int]) -> list[float | None]:
    """The instancer's array times and its transform's (its own and its ancestors')."""
    if ctx.options.time is not None:
        return [float(ctx.options.time)]
    own = inst.times
    xf = ctx.xforms
    moved = np.concatenate([np.zeros(0), *(xf.sample_times[r] for r in chain)])
    samples = np.union1d(np.array([t for t in own if t is not None], dtype=np.float64), moved)
    return ([None] if None in own else []) + samples.tolist()


def _authored(ctx: CheckContext, inst: InstancerData, name: str | None, time: float | None) -> bool:
    """Whether array ``name`` holds an authored value at ``time`` (any time with --time)."""
    if name is None or name not in inst.array_times:
        return False
    if ctx.options.time is not None:
        return True
    if time is None:
        return inst.array_defaults[name]
    times = inst.array_times[name]
    k = np.searchsorted(times, time)
    return bool(k < len(times) and times[k] == time)


def _world_shear_source(ctx: CheckContext, chain: list[int], time: float | None) -> tuple[np.ndarray, str | None] | None:
    """The instancer's world 3x3 at ``time`` and the chain prim responsible when it is
    not a uniform scale times a rotation (where instance worlds can be sheared); None
    otherwise, or where the world is not finite or not authored at the default time."""
    xf = ctx.xforms
    if time is None and not xf.default_authored[chain].all():
        return None
    world = xf.world(time)[chain[0]]
    if not np.isfinite(world).all():
        return None
    sheared = shear_angle(world[:3, :3]) > ctx.options.shear_tolerance
    if not _nonuniform_or_sheared(world[None], np.array([sheared]))[0]:
        return None
    flags = _local_flags(xf.local(time)[chain], ctx)[2]
    culprit = next((r for r, flagged in zip(chain, flags) if flagged), None)
    return world[:3, :3], None if culprit is None else xf.paths[culprit]


def _non_finite_rows(values: np.ndarray) -> np.ndarray | None:
    """Rows of ``values`` (K, C) holding NaN or Inf, or None when there are none (one
    sum in the array's own precision decides that for the chunk; an overflow of that
    sum only costs the exact test)."""
    if np.isfinite(values.sum()):
        return None
    return ~np.isfinite(values).all(axis=1)


def _columns(values: np.ndarray | None, rows: np.ndarray) -> np.ndarray | None:
    """``values[rows]`` as float64 columns, shape (C, len(rows)), each contiguous
    (elementwise work on contiguous columns is ~10x faster than on strided ones)."""
    return None if values is None else np.ascontiguousarray(values[rows].T, dtype=np.float64)


@dataclass(frozen=True)
class _At:
    """What one instancer's chunks share at one time: the sample, which arrays are
    authored then (:func:`_authored`), the tolerances (the orientation precision's),
    the screens, the world shear source (:func:`_world_shear_source`) with the
    :class:`ShearedInstances` it adds to (None: no instance can be sheared), and the
    screens' reused arrays."""

    sample: InstancerSample
    authored: dict[str, bool]
    precision: str
    quaternion_tolerance: float
    shear_tolerance: float
    singular_tolerance: float
    screens: Screens
    world: tuple[np.ndarray, ShearedInstances] | None
    work: Workspace


def _scan(ctx: CheckContext, inst: InstancerData, found: InstanceChecks) -> None:
    options = ctx.options
    precision = ORIENTATION_PRECISION[inst.orientation_attr]
    qtol = quaternion_tolerance(options, precision)
    stol = shear_tolerance(options, precision)
    chain = _chain(ctx, ctx.xforms.index(inst.path))
    sheared = ShearedInstances(inst, stol)
    work = Workspace()
    largest = 0
    for time in _scan_times(ctx, inst, chain):
        sample = inst.sample(time)
        largest = max(largest, *sample.lengths.values(), 0)
        if time is not None:
            found.times.add(time)
        authored = {name: _authored(ctx, inst, name, time) for name in inst.array_times}
        if any(authored.values()):
            _check_lengths(sample, inst, found)
        world = _world_shear_source(ctx, chain, time)
        if world is not None:
            sheared.times.append(time)
            sheared.ancestor.append(world[1])
        at = _At(sample, authored, precision, qtol, stol, options.singular_tolerance,
                 Screens.of(qtol, options.singular_tolerance, stol, None if world is None else world[0]),
                 None if world is None else (world[0], sheared), work)
        n = min((len(a) for a in sample.arrays.values()), default=0)
        for start in range(0, n, CHUNK):
            _check_chunk(ctx, inst, at, slice(start, min(n, start + CHUNK)), found)
    found.instances += largest
    if len(sheared.first):
        found.sheared.append(sheared)


def _check_lengths(sample: InstancerSample, inst: InstancerData, found: InstanceChecks) -> None:
    lengths = {"protoIndices": sample.count, **{k: v for k, v in sample.lengths.items() if k != "protoIndices"}}
    mismatch = Mismatch(inst, sample.time, lengths, sample.count)
    if mismatch.wrong:
        found.mismatches.append(mismatch)


def _check_chunk(ctx: CheckContext, inst: InstancerData, at: _At, rows: slice, found: InstanceChecks) -> None:
    """Every per-instance rule over instances ``rows`` of ``at.sample``: the screens
    (:mod:`usd_xform.check.instance_screens`) over every instance, in the arrays' own
    precision, then the exact tests on the instances they do not vouch for."""
    sample, screens = at.sample, at.screens
    time = sample.time
    orient = sample.orientation_attr
    positions = sample.arrays.get("positions")
    if positions is not None:
        bad = _non_finite_rows(positions[rows])
        if bad is not None and bad.any() and at.authored["positions"]:
            hit = np.flatnonzero(bad)
            found.hits_for("non-finite", inst, "positions").add(time, rows.start + hit, np.full(len(hit), np.nan))

    n = rows.stop - rows.start
    q, squares, n2 = _IDENTITY_COLUMNS[screens.dtype]  # broadcast over the chunk when there are no orientations
    n2_range = (1.0, 1.0)  # of every instance when the chunk is in the band, else None
    vouched = None  # (K,) bool, or None: every instance
    if orient is not None:
        q = quaternion_columns(sample.arrays[orient][rows], screens.dtype, at.work)
        squares = np.multiply(q, q, out=at.work.get("squares", q.shape, q.dtype.type))
        n2 = np.add(squares[0], squares[1], out=at.work.get("n2", (n,), q.dtype.type))
        n2 += squares[2]
        n2 += squares[3]
        low, high = screens.n2_band
        smallest, largest = float(n2.min()), float(n2.max())
        if smallest > low and largest < high:  # NaN: not
            n2_range = screens.n2_bounds(smallest, largest)
        else:
            n2_range = None
            vouched = (n2 > low) & (n2 < high)
    scales = sample.arrays.get("scales")
    if scales is not None:
        chunk = scales[rows]
        if not screens.scales_clear(float(chunk.min()), float(chunk.max())):
            clear = screens.scales_clear(chunk.min(axis=1), chunk.max(axis=1))
            vouched = clear if vouched is None else vouched & clear
    suspicious = np.zeros(0, dtype=np.int64) if vouched is None else np.flatnonzero(~vouched)
    regular = _exact_rows(inst, at, rows, suspicious, found)

    shear = screens.shear
    if at.world is not None and shear is not False:
        if n2_range is not None and shear is not True and shear.clears(q, squares, n2_range, at.work):
            measure = regular
        else:
            # every instance (True), or the candidates among those the screens vouch for
            measure = np.ones(n, dtype=bool) if shear is True else \
                np.broadcast_to(shear.candidates(q, squares, n2), (n,))
            if vouched is not None:
                measure = measure & vouched
                measure[regular] = True
            measure = np.flatnonzero(measure)
        if len(measure):
            _measure_world_shear(at, rows, measure)

    indices = sample.arrays.get("protoIndices")
    if indices is not None and at.authored["protoIndices"]:
        chunk = indices[rows]
        hits = found.hits_for("proto-index", inst, "protoIndices", prototypes=len(inst.prototypes))
        if chunk.min() < 0 or chunk.max() >= len(inst.prototypes):
            hit = np.flatnonzero((chunk < 0) | (chunk >= len(inst.prototypes)))
            hits.add(time, rows.start + hit, chunk[hit])


#: The identity quaternion's columns, squares and |q|^2 per screen dtype (an instancer without orientations).
_IDENTITY_COLUMNS = {dtype: (np.array([[0.0], [0.0], [0.0], [1.0]], dtype=dtype),
                             np.array([[0.0], [0.0], [0.0], [1.0]], dtype=dtype), np.ones(1, dtype=dtype))
                     for dtype in (np.float32, np.float64)}


def _exact_rows(inst: InstancerData, at: _At, rows: slice, index: np.ndarray, found: InstanceChecks) -> np.ndarray:
    """The exact tests of ``non-finite`` (orientations, scales), ``non-unit``,
    ``singular`` and ``reflection`` on instances ``rows.start + index`` (sorted), in
    float64; returns the ones among ``index`` that are finite and not singular."""
    sample = at.sample
    time = sample.time
    orient = sample.orientation_attr
    non_unit = found.hits_for("non-unit", inst, orient, precision=at.precision, tolerance=at.quaternion_tolerance) \
        if orient is not None and at.authored[orient] else None
    tol = at.singular_tolerance
    determinant = [found.hits_for("singular", inst, "scales", tolerance=tol),
                   found.hits_for("singular", inst, orient, tolerance=tol),
                   found.hits_for("reflection", inst, "scales")] \
        if (orient is not None and at.authored[orient]) or at.authored.get("scales") else None
    if not len(index):
        return index
    n = len(index)
    q = _columns(sample.arrays.get(orient) if orient else None, rows.start + index)  # x, y, z, w
    s = _columns(sample.arrays.get("scales"), rows.start + index)
    # a quaternion or scale is finite exactly where |q|^2 or det S is (no float64 overflow
    # from float32 or half values; inf * 0 is NaN)
    n2 = np.ones(n) if q is None else q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]
    det_scale = np.ones(n) if s is None else s[0] * s[1] * s[2]
    finite_q, finite_s = np.isfinite(n2), np.isfinite(det_scale)
    finite = finite_q & finite_s  # what the matrix rules need (positions do not enter them)
    for name, bad in ((orient, ~finite_q), ("scales", ~finite_s)):
        if bad.any() and at.authored.get(name, False):
            hit = index[bad]
            found.hits_for("non-finite", inst, name).add(time, rows.start + hit, np.full(len(hit), np.nan))

    if non_unit is not None:
        hit = np.flatnonzero((n2 < (1.0 - at.quaternion_tolerance) ** 2) | (n2 > (1.0 + at.quaternion_tolerance) ** 2))
        non_unit.add(time, rows.start + index[hit], np.sqrt(n2[hit]))  # NaN: neither

    # det L = det S * det R in closed form; det R >= 0 for every quaternion
    det_rot = np.ones(n)
    if q is not None:
        w2 = q[3] * q[3]
        v2 = n2 - w2
        det_rot = (1.0 - 2.0 * v2) ** 2 + 4.0 * w2 * v2
    det = det_scale * det_rot
    largest_scale = np.ones(n) if s is None else np.maximum(np.maximum(np.abs(s[0]), np.abs(s[1])), np.abs(s[2]))
    # |row of R| <= |1 - |q|^2| + |q|^2: a superset of the singular rows, then exactly
    candidate = np.flatnonzero(finite & (np.abs(det) <= tol * (largest_scale * (np.abs(1.0 - n2) + n2)) ** 3))
    singular = np.zeros(n, dtype=bool)
    if len(candidate):
        linear = _linear(q, s, candidate)
        longest = np.linalg.norm(linear, axis=-1).max(axis=-1)
        singular[candidate] = np.abs(det3(linear)) <= tol * longest**3
    if determinant is not None:
        by_scales, by_orientation, reflection = determinant
        hit = np.flatnonzero(singular)
        by_scale = np.abs(det_scale[hit]) <= tol * largest_scale[hit] ** 3
        by_scales.add(time, rows.start + index[hit[by_scale]], det[hit[by_scale]])
        by_orientation.add(time, rows.start + index[hit[~by_scale]], det[hit[~by_scale]])
        hit = np.flatnonzero(finite & ~singular & (det_scale < 0))
        reflection.add(time, rows.start + index[hit], det[hit])
    return index[finite & ~singular]


def _measure_world_shear(at: _At, rows: slice, index: np.ndarray) -> None:
    """Record the instances ``rows.start + index`` (sorted; finite, not singular)
    whose world is sheared while they are not, in float64 matrices."""
    w3, sheared = at.world
    sample = at.sample
    orient = sample.orientation_attr
    q = _columns(sample.arrays.get(orient) if orient else None, rows.start + index)
    s = _columns(sample.arrays.get("scales"), rows.start + index)
    everyone = np.arange(len(index))
    rotation = _linear(q, None, everyone)
    local = rotation if s is None else rotation * s.T[:, :, None]
    world_shear = shear_angle(local @ w3)
    keep = (shear_angle(rotation) <= at.shear_tolerance) & (world_shear > at.shear_tolerance)
    sheared.add(len(sheared.times) - 1, rows.start + index[keep], world_shear[keep])


def _linear(q: np.ndarray | None, s: np.ndarray | None, rows: np.ndarray) -> np.ndarray:
    """``S @ R`` of instances ``rows`` of the columns ``q`` (4, K) ``(x, y, z, w)`` and
    ``s`` (3, K), shape (len(rows), 3, 3), the quaternions as authored (not normalized)."""
    linear = np.tile(np.eye(3), (len(rows), 1, 1)) if q is None else \
        matrix_from_quaternion(q[[3, 0, 1, 2]][:, rows].T, normalize=False)
    return linear if s is None else linear * s.T[rows][:, :, None]


def instance_findings(rule: Rule, ctx: CheckContext, hits: Hits, message) -> Iterator[Finding]:
    """The findings of ``rule`` for ``hits``: one per kept instance and time
    (``message(value) -> str``; ``data`` has ``value``), then, if some were left out,
    one finding without ``instance`` that counts them (``data.left_out``)."""
    path, attr = hits.instancer.path, hits.attr
    for time, index, values in hits.kept:
        for i, value in zip(index.tolist(), values.tolist()):
            measured = {} if value != value else {"value": value}  # NaN: nothing measured
            yield rule.finding(ctx, path, message(value), time=time, attr=attr, instance=i,
                               data={**measured, **hits.data})
    if hits.first_left_out is not None:
        left_out = hits.total - hits.kept_count
        time, first = hits.first_left_out
        yield rule.finding(
            ctx, path,
            f"... and {left_out:,} more instances of {attr} like these (findings past the first {hits.limit} "
            f"of this rule on this array are counted, not listed; --max-instance-findings)",
            time=time, attr=attr,
            data={"left_out": left_out, "total": hits.total, "limit": hits.limit, "first_left_out": first},
        )
