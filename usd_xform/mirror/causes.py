"""Inherited offsets: which pairs are off only because a pair above them is.

A pair's *parent pair* is the pair of its two joints' parents (when those two are a pair
of the rig, in either order).  Below a parent pair, the right joint's frame *expected
from its local* is where it would be if its local were the mirror of the left joint's,
under the right joint's actual parent:

    inherited = mirror(M_left) @ inv(mirror(M_left_parent)) @ M_right_parent

(every mode maps ``M`` to ``F @ M @ P``, so this is ``F @ local_left @ inv(F) @
M_right_parent``: plane offset and reflection cancel).  A pair whose frame matches that,
but not the mirrored left frame, has locals that mirror each other: it moved with its
parent pair, and is an *inherited* pair, not a cause.  The *cause* is the highest pair
whose own locals differ.

Arrays are over a rig's joints (``N``) or pairs (``P``); matrices are row-vector,
``world = local @ parent_world``.
"""

from __future__ import annotations

import numpy as np

from usd_xform.conventions import MirrorMode, Plane
from usd_xform.xmath import affine_inverse, mirror_matrix


def parent_pairs(parent_index: np.ndarray, left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Per pair, the index of its parent pair, -1 for none (roots, a shared center
    parent, or parents that are not a pair).

    Parameters
    ----------
    parent_index : ndarray of int, shape (N,)
    left, right : ndarray of int, shape (P,)
        The pairs' joints.

    Returns
    -------
    ndarray of int64, shape (P,)
    """
    parent_index = np.asarray(parent_index, dtype=np.int64)
    left, right = np.asarray(left, dtype=np.int64), np.asarray(right, dtype=np.int64)
    pair_of = np.full(len(parent_index) + 1, -1, dtype=np.int64)  # joint -> its pair; the last slot: no joint
    pair_of[left] = pair_of[right] = np.arange(len(left))
    up_left, up_right = parent_index[left], parent_index[right]
    a, b = pair_of[up_left], pair_of[up_right]  # index -1 reads the no-joint slot
    return np.where((a >= 0) & (a == b) & (up_left != up_right), a, -1)


def inherited_frames(matrices: np.ndarray, parent_index: np.ndarray, left: np.ndarray, right: np.ndarray,
                     plane: Plane, mode: MirrorMode, offset: float = 0.0) -> np.ndarray:
    """The right joints' frames expected from their mirrored locals (module doc).

    Parameters
    ----------
    matrices : ndarray, shape (N, 4, 4)
        The rig's matrices in its mirroring space.
    left, right : ndarray of int, shape (K,)
        Pairs that have a parent pair.

    Returns
    -------
    ndarray, shape (K, 4, 4)
    """
    parent_index = np.asarray(parent_index, dtype=np.int64)
    plane, mode = Plane(plane).value, MirrorMode(mode).value
    mirrored = mirror_matrix(matrices[left], plane, mode, offset)
    mirrored_parent = mirror_matrix(matrices[parent_index[left]], plane, mode, offset)
    return mirrored @ affine_inverse(mirrored_parent) @ matrices[parent_index[right]]


def anchors(inherited: np.ndarray, parents: np.ndarray, reportable: np.ndarray, excused: np.ndarray) -> np.ndarray:
    """Per pair, the reported cause it belongs to.

    A pair that is ``inherited`` (its locals mirror, its parent pair is off) belongs
    to its parent pair's anchor when that anchor is a reported cause or an excused one;
    any other ``reportable`` pair is a cause of its own.  A pair whose own frames draw a
    mirror image (a shape symmetry: not ``reportable``) is no cause, so what moved with
    it is judged on its own.

    Parameters
    ----------
    inherited : ndarray of bool, shape (P,)
        The pair is off, its parent pair too, and its locals mirror each other.
    parents : ndarray of int, shape (P,)
        :func:`parent_pairs`.
    reportable : ndarray of bool, shape (P,)
        Off even after its shape's symmetries (and not ``excused``).
    excused : ndarray of bool, shape (P,)
        Not judged (layout: model prims), though what moved with it belongs to it.

    Returns
    -------
    ndarray of int64, shape (P,)
        The pair's own index for a reported cause, that of the cause an inherited pair
        moved with, -2 for a pair that is excused or moved with an excused one, -1 for
        the rest.
    """
    count = len(inherited)
    anchor = np.where(excused, -2, np.where(reportable & ~inherited, np.arange(count), -1))
    pending = np.flatnonzero(inherited & ~excused)
    # chains resolve top-down: a pass settles every pending pair whose parent pair is settled
    settled = np.ones(count, dtype=bool)
    settled[pending] = False
    while len(pending):
        ready = settled[parents[pending]]
        if not ready.any():  # a parent cycle cannot happen in a rig; stop rather than spin
            break
        rows = pending[ready]
        above = anchor[parents[rows]]
        anchor[rows] = np.where(above != -1, above, np.where(reportable[rows], rows, -1))
        settled[rows] = True
        pending = pending[~ready]
    return anchor
