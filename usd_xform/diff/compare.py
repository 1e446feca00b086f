"""What moved between two aligned batches of world matrices, and why (pure numpy).

Conventions: row vectors, ``world = local @ parent_world``; arrays are aligned (row
``i`` of the old and the new batch are the same prim, joint or instance).

A row *moved* when its world differs beyond the tolerances in any of the movement
kinds (:data:`MOVEMENTS`), measured on the two worlds' decompositions
(:func:`usd_xform.xmath.decompose_matrix`, as ``decompose`` decomposes):

* ``translated``: ``|t_new - t_old|`` > the position tolerance (stage units);
* ``rotated``: the angle of ``R_old^T @ R_new`` (the world rotation that takes the old
  frame to the new one) > the angle tolerance (degrees);
* ``scaled``: some ``|s_new| / |s_old| - 1`` beyond the scale tolerance (relative);
* ``sheared``: some shear term ``(xy, xz, yz)`` changed by more than the scale tolerance;
* ``reflected``: the determinant changed sign.

A row that moved is a change *of its own* when its new world is not where its old
local transform carries it under its parent's new world (``old_world @
inv(old_parent_world) @ new_parent_world``, compared with the same tolerances), or
when its parent is another one than before; otherwise it moved with an ancestor,
and counts among the ``descendants`` of its nearest ancestor in the batch that
changed of its own (none when what carried it is outside the batch: a skeleton's or
an instancer's prim, or a static prim at another time than the default).
Rows bit for bit equal are never decomposed, nor those a cheap bound on their entries
vouches for (:func:`within_screen`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usd_xform.xmath import decompose_matrix, depths_from_parents, det3, local_from_world, quaternion_from_matrix

__all__ = ["KINDS", "MOVEMENTS", "Deltas", "OwnChanges", "Tolerances", "beyond", "movement_kinds", "nearest_marked",
           "own_changes", "within_screen", "world_deltas"]

#: The kinds of movement, in the order of :func:`movement_kinds`'s columns.
MOVEMENTS = ("translated", "rotated", "scaled", "sheared", "reflected")
#: Every kind a change may have.
KINDS = (*MOVEMENTS, "added", "removed")


@dataclass(frozen=True)
class Tolerances:
    """Absolute position (stage units), angle (degrees), scale and shear (relative)."""

    position: float
    angle: float
    scale: float


@dataclass(frozen=True)
class Deltas:
    """World deltas of a batch of M rows.

    Attributes
    ----------
    translation : (M, 3)   new translation - old
    angle : (M,)           degrees of the rotation taking the old frame to the new
    axis : (M, 3)          its unit axis (world), (0, 0, 0) for no rotation
    scale : (M, 3)         scale factors ``|s_new| / |s_old|``
    shear : (M, 3)         new shear - old
    reflected : (M,) bool  the determinant changed sign
    non_finite : (M,) bool one of the two worlds has nan or inf entries, the other not
    """

    translation: np.ndarray
    angle: np.ndarray
    axis: np.ndarray
    scale: np.ndarray
    shear: np.ndarray
    reflected: np.ndarray
    non_finite: np.ndarray


def world_deltas(old: np.ndarray, new: np.ndarray) -> Deltas:
    """The deltas from ``old`` (M, 4, 4) to ``new`` (M, 4, 4) worlds (module docstring)."""
    a, b = decompose_matrix(old), decompose_matrix(new)
    q = quaternion_from_matrix(np.swapaxes(a.rotation, -1, -2) @ b.rotation)
    sine = np.linalg.norm(q[..., 1:], axis=-1)
    angle = np.degrees(2.0 * np.arctan2(sine, np.abs(q[..., 0])))
    with np.errstate(divide="ignore", invalid="ignore"):
        axis = np.where(sine[..., None] > 0, q[..., 1:] / sine[..., None], 0.0)
        scale = np.abs(b.scale) / np.abs(a.scale)
    return Deltas(
        translation=b.translate - a.translate,
        angle=angle,
        axis=axis,
        scale=np.where(np.abs(a.scale) == np.abs(b.scale), 1.0, scale),
        shear=b.shear - a.shear,
        reflected=(np.sign(a.scale[..., 0]) != np.sign(b.scale[..., 0])) & ~a.non_finite & ~b.non_finite,
        non_finite=a.non_finite != b.non_finite,
    )


def movement_kinds(d: Deltas, tol: Tolerances) -> np.ndarray:
    """(M, 5) bool: which of :data:`MOVEMENTS` each row of ``d`` shows beyond ``tol``
    (a world that became or stopped being finite counts as translated)."""
    with np.errstate(invalid="ignore"):
        return np.stack([
            (np.linalg.norm(d.translation, axis=-1) > tol.position) | d.non_finite,
            d.angle > tol.angle,
            (np.abs(d.scale - 1.0) > tol.scale).any(axis=-1),
            (np.abs(d.shear) > tol.scale).any(axis=-1),
            d.reflected,
        ], axis=-1)


#: Margin of :func:`within_screen` below the tolerances (the coupling of one entry's
#: step into the angle, scale and shear terms of a Gram-Schmidt decomposition).
_SCREEN_MARGIN = 8.0


def within_screen(old: np.ndarray, new: np.ndarray, tol: Tolerances) -> np.ndarray:
    """(M,) bool: rows of ``new`` whose basis is surely within ``tol`` of ``old``'s
    without decomposing: no basis entry moved by more than the tolerances (angle in
    radians, scale) over :data:`_SCREEN_MARGIN` times a lower bound of the old basis's
    smallest singular value (``|det| / |A|_F^2``: small for a sheared or flat frame, whose
    decomposition a small step moves most), and the same determinant sign.  Rows it
    does not vouch for are decomposed."""
    a, b = old[:, :3, :3], new[:, :3, :3]
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        step = np.abs(b - a).max(axis=(1, 2)) * np.sqrt(3.0) * _SCREEN_MARGIN
        det = det3(a)
        smallest = np.abs(det) / np.einsum("kij,kij->k", a, a)
        bound = min(tol.scale, np.radians(tol.angle)) * smallest
        return (step <= bound) & (np.sign(det) == np.sign(det3(b)))


def beyond(old: np.ndarray, new: np.ndarray, tol: Tolerances) -> np.ndarray:
    """(M,) bool: rows whose world moved beyond ``tol`` in some kind of :data:`MOVEMENTS`:
    a translation beyond the position tolerance says so at once, :func:`within_screen`
    clears the others' bases, the decomposition decides the rest."""
    with np.errstate(invalid="ignore", over="ignore"):
        out = np.linalg.norm(new[:, 3, :3] - old[:, 3, :3], axis=-1) > tol.position
    rows = np.flatnonzero(~out)
    rows = rows[~within_screen(old[rows], new[rows], tol)]
    if len(rows):
        out[rows] = movement_kinds(world_deltas(old[rows], new[rows]), tol).any(axis=1)
    return out


@dataclass(frozen=True)
class OwnChanges:
    """The rows that changed of their own (``rows``, sorted) of an aligned batch, their
    ``kinds`` (R, 5), ``deltas`` and ``descendants`` (R,): the rows that moved with them."""

    rows: np.ndarray
    kinds: np.ndarray
    deltas: Deltas
    descendants: np.ndarray


def own_changes(old: np.ndarray, new: np.ndarray, old_parent: np.ndarray, new_parent: np.ndarray,
                same_parent: np.ndarray, tree: np.ndarray, tol: Tolerances) -> OwnChanges:
    """The changes of an aligned batch of M rows, by cause (module docstring).

    Parameters
    ----------
    old, new : ndarray, shape (M, 4, 4)
        Worlds.
    old_parent, new_parent : callable ``rows -> (K, 4, 4)``
        The worlds of those rows' parents (identity for a root or a reset).
    same_parent : ndarray, shape (M,) bool
        The row's parent is the same one on both sides.
    tree : ndarray, shape (M,) int64
        The row's parent among the M rows (-1: none there), parents first.
    """
    differ = np.flatnonzero(np.any(old != new, axis=(1, 2)))
    a, b = old[differ], new[differ]
    differ = differ[~((a == b) | (np.isnan(a) & np.isnan(b))).all(axis=(1, 2))]  # nan in the same places
    if not len(differ):
        none = np.zeros(0, dtype=np.int64)
        return OwnChanges(none, np.zeros((0, len(MOVEMENTS)), dtype=bool), world_deltas(old[none], new[none]), none)
    moved = differ[beyond(old[differ], new[differ], tol)]
    carried = np.zeros(len(moved), dtype=bool)
    keep = same_parent[moved]
    if keep.any():
        rows = moved[keep]
        with np.errstate(all="ignore"):
            expected = local_from_world(old[rows], old_parent(rows)) @ new_parent(rows)
        carried[keep] = ~beyond(expected, new[rows], tol)
    own_mask = np.zeros(len(old), dtype=bool)
    own_mask[moved[~carried]] = True
    followers = moved[carried]
    owner = nearest_marked(tree, own_mask)[followers]  # -1: carried by a parent outside the batch
    rows = np.flatnonzero(own_mask)
    counts = np.bincount(owner[owner >= 0], minlength=len(old))[rows]
    deltas = world_deltas(old[rows], new[rows])
    return OwnChanges(rows, movement_kinds(deltas, tol), deltas, counts)


def nearest_marked(parent: np.ndarray, marked: np.ndarray) -> np.ndarray:
    """Per node of a forest (``parent`` (M,), -1 = root, parents first), its nearest
    strict ancestor in ``marked`` (M,) bool, or -1: one vector step per depth level."""
    parent = np.asarray(parent, dtype=np.int64)
    owner = np.full(len(parent), -1, dtype=np.int64)
    if not len(parent):
        return owner
    depth = depths_from_parents(parent)
    order = np.argsort(depth, kind="stable")
    levels = np.split(order, np.cumsum(np.bincount(depth))[:-1])
    for level in levels[1:]:
        up = parent[level]
        owner[level] = np.where(marked[up], up, owner[up])
    return owner
