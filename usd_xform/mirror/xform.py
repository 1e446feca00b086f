"""Mirror an Xform hierarchy, in world space or in the space of a root prim.

The rig is every Xformable below the root (the whole stage without one).  Its
*space* matrices are ``world @ inv(root_world)``.  Targets get their source's
mirrored space matrix; their locals are recomputed against their parents' new space
matrices (:func:`usd_xform.mirror.pose.repose`) and authored with
:func:`usd_xform.edits.batch.author_locals` (what :func:`usd_xform.edits.author_local`
writes, batched), keeping each prim's op stack shape where it can.  A target is written at every time sample of itself, its source or any of their
ancestors (the times at which the result can change; each ``author_local`` call is
given all of them, so that every frame keeps its own value until written), or at the
default time when none of them is animated.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from usd_xform.conventions import MirrorMode, Plane
from usd_xform.errors import TargetError
from usd_xform.mirror.pose import mirror_targets, repose
from usd_xform.xmath import affine_inverse, mirror_matrix


class RowPaths(Sequence):
    """The paths of rows of a :class:`usd_xform.read.StageXforms`, each without its
    first ``cut`` characters, made on access: a million-prim rig keeps its row array,
    not a million strings (``cut=0`` gives the stage's own path strings).

    Parameters
    ----------
    paths : list of str
        ``StageXforms.paths``.
    rows : ndarray of int, shape (M,)
        Ascending rows.
    cut : int
    """

    _CHUNK = 1 << 16

    def __init__(self, paths: list, rows: np.ndarray, cut: int = 0) -> None:
        self._paths, self._rows, self._cut = paths, rows, cut
        self._every = len(rows) == len(paths)  # ascending distinct rows: all of them, in order

    def __len__(self) -> int:
        return len(self._rows)

    def __getitem__(self, i):
        cut = self._cut
        if isinstance(i, slice):
            paths = self._paths[i] if self._every else [self._paths[r] for r in self._rows[i].tolist()]
            return [p[cut:] for p in paths] if cut else paths
        return self._paths[i if self._every else int(self._rows[i])][cut:]

    def __iter__(self) -> Iterator[str]:
        cut = self._cut
        if self._every:
            yield from (p[cut:] for p in self._paths) if cut else self._paths
            return
        for start in range(0, len(self._rows), self._CHUNK):
            yield from (self._paths[r][cut:] for r in self._rows[start:start + self._CHUNK].tolist())

    def __eq__(self, other) -> bool:
        return isinstance(other, Sequence) and list(self) == list(other)

    __hash__ = None


@dataclass(frozen=True)
class XformRig:
    """The Xformables below a root, as rows of a :class:`usd_xform.read.StageXforms`.

    Attributes
    ----------
    root : str
        The root prim path (``/`` for the whole stage).
    rows : ndarray of int, shape (M,)
        Rows of the rig's prims in the StageXforms, parents first.
    names : RowPaths
        Their paths relative to the root (what name pairing reads), a sequence of str.
    parent_index : ndarray of int, shape (M,)
        Parent within the rig; -1 when the parent is outside it or the prim resets
        the xform stack (for the whole stage without resets, the StageXforms' own
        array, read-only).
    outer_parent : ndarray of int, shape (M,)
        For rig roots, the StageXforms row of the parent outside the rig (-1 for
        none or a reset; for the whole stage without resets, a read-only -1 view).
    root_row : int
        Row of the root (or its nearest Xformable ancestor), -1 for none.
    """

    root: str
    rows: np.ndarray
    names: list
    parent_index: np.ndarray
    outer_parent: np.ndarray
    root_row: int


def xform_rig(xforms, root: str | None = None) -> XformRig:
    """The rig below ``root`` (``None``: the whole stage).

    Raises
    ------
    TargetError
        When ``root`` is not a prim of the stage, or has no Xformable below it.
    """
    root = root or "/"
    if root != "/":
        root = root.rstrip("/")
        prim = xforms.stage.GetPrimAtPath(root)
        if not prim or not prim.IsValid():
            raise TargetError(f"--root {root}: no such prim")
    prefix = "/" if root == "/" else root + "/"
    paths = xforms.paths
    rows = np.flatnonzero(np.fromiter((p.startswith(prefix) and p != root for p in paths), dtype=bool, count=len(paths)))
    if not len(rows):
        raise TargetError(f"--root {root}: no Xformable prims below it")
    parents = np.asarray(xforms.parent_index, dtype=np.int64)
    resets = np.asarray(xforms.resets, dtype=bool)
    if len(rows) == len(paths) and not resets.any():  # the whole stage: its parents (read-only), none outside
        parent_index = parents.view()
        parent_index.flags.writeable = False
        outer = np.broadcast_to(np.int64(-1), rows.shape)
    else:
        local_row = np.full(len(paths), -1, dtype=np.int64)
        local_row[rows] = np.arange(len(rows))
        parents, resets = parents[rows], resets[rows]
        parent_index = np.where(parents >= 0, local_row[np.maximum(parents, 0)], -1)
        parent_index[resets] = -1
        outer = np.where((parent_index < 0) & ~resets, parents, -1)
    root_row = -1
    path = root
    while path not in ("", "/"):  # one scan of the paths per ancestor (no index of every path)
        try:
            root_row = paths.index(path)
            break
        except ValueError:
            path = path.rsplit("/", 1)[0]
    return XformRig(root, rows, RowPaths(paths, rows, len(prefix)), parent_index, outer, root_row)


def rig_spaces(xforms, rig: XformRig, time: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Space matrices of the rig's prims and, for rig roots, of what they hang under.

    Returns
    -------
    spaces : ndarray, shape (M, 4, 4)
        ``world @ inv(root_world)``.
    outer : ndarray, shape (M, 4, 4)
        For each rig root, its outside parent's space matrix (``inv(root_world)`` for
        no parent or a reset: the root space seen from world space).
    """
    world = xforms.world(time)
    to_space = affine_inverse(world[rig.root_row] if rig.root_row >= 0 else np.eye(4))
    spaces = world[rig.rows] @ to_space
    outer = np.broadcast_to(to_space, spaces.shape).copy()
    hangs = np.flatnonzero(rig.outer_parent >= 0)  # only the roots under an outside parent have their own
    outer[hangs] = world[rig.outer_parent[hangs]] @ to_space
    return spaces, outer


def measured_spaces(xforms, rig: XformRig, time: float | None = None) -> np.ndarray:
    """The spaces of :func:`rig_spaces` for measuring a rig, shape (M, 4, 4).  For a rig
    whose root is the stage's (no root prim: its space is world space) the worlds
    themselves, read-only (the whole stage's world array when the rig is every prim),
    without a copy nor the product with the identity (which differs only in the sign
    of zeros)."""
    world = xforms.world(time)
    if rig.root_row >= 0:
        return world[rig.rows] @ affine_inverse(world[rig.root_row])
    return world if len(rig.rows) == len(world) else world[rig.rows]


def _relevant_times(xforms, rig: XformRig, sources: np.ndarray, targets: np.ndarray) -> list[np.ndarray]:
    """Per target, the sample times of itself, its source and all their ancestors."""
    parents = np.asarray(xforms.parent_index, dtype=np.int64).tolist()
    chain: list[np.ndarray] = []
    for i, own in enumerate(xforms.sample_times):
        up = chain[parents[i]] if parents[i] >= 0 else _NO_TIMES
        chain.append(own if not len(up) else up if not len(own) else np.union1d(own, up))
    rows = rig.rows.tolist()
    result = []
    for s, t in zip(sources.tolist(), targets.tolist()):
        a, b = chain[rows[t]], chain[rows[s]]
        result.append(a if not len(b) else b if not len(a) else np.union1d(a, b))
    return result


_NO_TIMES = np.zeros(0)
_NO_TIMES.setflags(write=False)


@dataclass
class XformMirror:
    """What was authored: per target, the new space matrix at the measuring time
    and the author results (one per time written)."""

    before: np.ndarray  # (P, 4, 4) targets' space matrices before, at the measuring time
    after: np.ndarray  # (P, 4, 4) after
    results: list  # per target: list of AuthorResult
    times: list  # per target: times written (None = default)


def mirror_xforms(
    stage,
    xforms,
    rig: XformRig,
    sources,
    targets,
    plane: Plane,
    mode: MirrorMode,
    offset: float,
    ops: str = "preserve",
    time: float | None = None,
) -> XformMirror:
    """Author the targets of ``rig`` on ``stage`` (an edit session's stage).

    Parameters
    ----------
    stage : Usd.Stage
        Where to author (the StageXforms was read from the same composed stage).
    xforms : usd_xform.read.StageXforms
    rig : XformRig
    sources, targets : array-like of int, shape (P,)
        Rig indices.
    plane, mode, offset :
        The mirror.
    ops : str
        ``preserve`` | ``common`` | ``matrix`` (see :func:`usd_xform.edits.author_local`).
    time : float or None
        The measuring time, for :attr:`XformMirror.before` / ``after``.
    """
    from usd_xform.edits import author_locals

    sources = np.asarray(sources, dtype=np.int64)
    targets = np.asarray(targets, dtype=np.int64)
    is_target = np.zeros(len(rig.rows), dtype=bool)
    is_target[targets] = True

    def mirror(m):
        return mirror_matrix(m, Plane(plane).value, MirrorMode(mode).value, offset)

    def solve(t):
        spaces, outer = rig_spaces(xforms, rig, t)
        local = xforms.local(t)[rig.rows]
        new_spaces, new_local = repose(local, rig.parent_index, mirror_targets(spaces, sources, targets, mirror), is_target, outer)
        return spaces[targets], new_spaces[targets], new_local[targets]  # the rig-wide arrays go

    measured = solve(time)
    spaces, new_spaces = measured[0], measured[1]
    relevant = _relevant_times(xforms, rig, sources, targets)
    written = [[float(t) for t in times] for times in relevant]
    # one row per (target, time written), target by target; a static target's row is its default
    row_target = np.repeat(np.arange(len(targets)), [max(1, len(times)) for times in written])
    row_time = np.array([t for times in written for t in (times or [np.nan])], dtype=np.float64)
    local = np.empty((len(row_target), 4, 4))
    for t in [None, *sorted(set(row_time[~np.isnan(row_time)].tolist()))]:
        rows = np.isnan(row_time) if t is None else row_time == t
        if np.any(rows):
            local[rows] = (measured if t == time else solve(t))[2][row_target[rows]]
    measured = None
    prims = []
    same_stage = xforms.stage is stage  # its prims are the ones to edit
    for row in rig.rows[targets].tolist():
        prim = xforms.prims[row] if same_stage else stage.GetPrimAtPath(xforms.paths[row])
        if not prim:
            raise TargetError(f"{xforms.paths[row]}: prim not found in the stage being edited")
        prims.append(prim)
    own_times = [xforms.sample_times[rig.rows[target]] for target in targets.tolist()]
    results = author_locals(prims, written, local, ops=ops, sample_times=own_times)
    return XformMirror(spaces, new_spaces, results, [times or [None] for times in written])
