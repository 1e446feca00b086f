"""Inverses and the local <-> world relation.

USD's convention: ``world = local @ parent_world`` (row vectors), hence
``local = world @ inv(parent_world)``; a prim with ``!resetXformStack!`` ignores its
parent (``world == local``).
"""

from __future__ import annotations

import numpy as np

from ._arrays import as_array

_AFFINE_COLUMN = np.array([0.0, 0.0, 0.0, 1.0])


def det3(A: np.ndarray) -> np.ndarray:
    """Determinants of 3x3 matrices (the explicit formula; faster than ``np.linalg.det``).

    Parameters
    ----------
    A : ndarray, shape (..., 3, 3)

    Returns
    -------
    det : ndarray, shape (...)
    """
    return (
        A[..., 0, 0] * (A[..., 1, 1] * A[..., 2, 2] - A[..., 1, 2] * A[..., 2, 1])
        - A[..., 0, 1] * (A[..., 1, 0] * A[..., 2, 2] - A[..., 1, 2] * A[..., 2, 0])
        + A[..., 0, 2] * (A[..., 1, 0] * A[..., 2, 1] - A[..., 1, 1] * A[..., 2, 0])
    )


def inverse3(A: np.ndarray) -> np.ndarray:
    """Inverses of 3x3 matrices by the adjugate; singular ones give inf/nan entries.

    Parameters
    ----------
    A : ndarray, shape (..., 3, 3)

    Returns
    -------
    inv : ndarray, shape (..., 3, 3)
    """
    adj = np.empty_like(A)
    for r in range(3):
        r1, r2 = (r + 1) % 3, (r + 2) % 3
        for c in range(3):
            c1, c2 = (c + 1) % 3, (c + 2) % 3
            # Cyclic index order makes every cofactor carry its own sign.
            adj[..., c, r] = A[..., r1, c1] * A[..., r2, c2] - A[..., r1, c2] * A[..., r2, c1]
    det = np.sum(A[..., 0, :] * adj[..., :, 0], axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return adj / det[..., None, None]


def is_affine(M, tolerance: float = 0.0) -> np.ndarray:
    """Whether each matrix's last column is ``(0, 0, 0, 1)``.

    Parameters
    ----------
    M : array-like, shape (..., 4, 4)
    tolerance : float, default 0.0
        Largest absolute deviation of an entry of the last column; 0 asks for an
        exact match.

    Returns
    -------
    affine : ndarray of bool, shape (...)
        False where the last column holds nan or inf.
    """
    M = as_array(M, (4, 4), "M")
    return np.all(np.abs(M[..., :, 3] - _AFFINE_COLUMN) <= tolerance, axis=-1)


def affine_inverse(M) -> np.ndarray:
    """Inverses of 4x4 matrices, fast for affine ones.

    An affine matrix (last column exactly ``(0, 0, 0, 1)``) ``[[A, 0], [t, 1]]`` has the
    inverse ``[[inv(A), 0], [-t @ inv(A), 1]]``, with ``inv(A)`` by the adjugate.
    Other (projective) matrices fall back to a general inverse (``np.linalg.inv``).

    Parameters
    ----------
    M : array-like, shape (..., 4, 4)

    Returns
    -------
    inv : ndarray, shape (..., 4, 4)
        Singular matrices give non-finite (inf/nan) entries; no exception is raised.
    """
    M = as_array(M, (4, 4), "M")
    out = np.zeros_like(M)
    A_inv = inverse3(M[..., :3, :3])
    out[..., :3, :3] = A_inv
    with np.errstate(invalid="ignore", over="ignore"):
        out[..., 3, :3] = -np.einsum("...i,...ij->...j", M[..., 3, :3], A_inv)
    out[..., 3, 3] = 1.0
    projective = ~is_affine(M)
    if np.any(projective):
        out[projective] = _general_inverse(M[projective])
    return out


def _general_inverse(M: np.ndarray) -> np.ndarray:
    """``np.linalg.inv`` of (K, 4, 4) matrices, with nan for the singular ones."""
    try:
        return np.linalg.inv(M)
    except np.linalg.LinAlgError:
        out = np.full_like(M, np.nan)
        for n, m in enumerate(M):
            try:
                out[n] = np.linalg.inv(m)
            except np.linalg.LinAlgError:
                pass
        return out


def local_from_world(world, parent_world) -> np.ndarray:
    """Local matrices that put prims at ``world`` under parents at ``parent_world``.

    ``local = world @ inv(parent_world)`` (row vectors; the inverse multiplies on the
    right).

    Parameters
    ----------
    world, parent_world : array-like, shape (..., 4, 4)
        Broadcast against each other.

    Returns
    -------
    local : ndarray, shape (..., 4, 4)
    """
    world = as_array(world, (4, 4), "world")
    return world @ affine_inverse(parent_world)


def world_from_local(local, parent_world) -> np.ndarray:
    """World matrices: ``world = local @ parent_world``.

    Parameters
    ----------
    local, parent_world : array-like, shape (..., 4, 4)
        Broadcast against each other.

    Returns
    -------
    world : ndarray, shape (..., 4, 4)
    """
    return as_array(local, (4, 4), "local") @ as_array(parent_world, (4, 4), "parent_world")


def depths_from_parents(parent_index) -> np.ndarray:
    """Depth of each node in a forest (roots are 0).

    Parameters
    ----------
    parent_index : array-like of int, shape (N,)
        Index of each node's parent, -1 for a root; parents come before children
        (``parent_index[n] < n``).

    Returns
    -------
    depth : ndarray of int, shape (N,)

    Raises
    ------
    ValueError
        If a parent index is not in ``[-1, n)`` for node ``n``.
    """
    parent = np.asarray(parent_index, dtype=np.int64)
    if parent.ndim != 1:
        raise ValueError(f"parent_index must have shape (N,), got {parent.shape}")
    nodes = np.arange(len(parent))
    bad = (parent < -1) | (parent >= nodes)
    if np.any(bad):
        n = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"parent_index[{n}] = {parent[n]}: parents must be listed before their children (-1 = root)"
        )
    # Pointer jumping: after pass p each node knows its distance to the ancestor 2**p
    # levels up, so the passes are log2(max depth), each O(N).
    depth = (parent >= 0).astype(np.int64)
    ancestor = parent.copy()
    climbing = ancestor >= 0
    while np.any(climbing):
        up = ancestor[climbing]
        depth[climbing] += depth[up]
        ancestor[climbing] = ancestor[up]
        climbing = ancestor >= 0
    return depth


def worlds_from_locals(locals_, parent_index, resets=None) -> np.ndarray:
    """World matrices of a whole hierarchy from its local matrices, level by level.

    ``world[n] = local[n] @ world[parent_index[n]]``; roots and nodes with
    ``resets[n]`` (``!resetXformStack!``) have ``world[n] = local[n]``.  All nodes of one
    depth are multiplied in one batched ``matmul``, so the cost is one numpy call per
    tree level.

    Parameters
    ----------
    locals_ : array-like, shape (N, 4, 4)
    parent_index : array-like of int, shape (N,)
        -1 for a root; parents listed before their children.
    resets : array-like of bool, shape (N,), optional
        Nodes that ignore their parent's transform.

    Returns
    -------
    worlds : ndarray, shape (N, 4, 4)

    Raises
    ------
    ValueError
        For mismatched shapes or a parent listed after its child.
    """
    locals_ = as_array(locals_, (4, 4), "locals")
    parent = np.asarray(parent_index, dtype=np.int64)
    if locals_.ndim != 3 or parent.shape != locals_.shape[:1]:
        raise ValueError(
            f"locals must have shape (N, 4, 4) and parent_index (N,), got {locals_.shape} and {parent.shape}"
        )
    if resets is not None:
        resets = np.asarray(resets, dtype=bool)
        if resets.shape != parent.shape:
            raise ValueError(f"resets must have shape {parent.shape}, got {resets.shape}")
        parent = np.where(resets, -1, parent)
    depth = depths_from_parents(parent)
    worlds = locals_.copy()
    if len(depth) == 0:
        return worlds
    order = np.argsort(depth, kind="stable")
    bounds = np.searchsorted(depth[order], np.arange(1, depth.max() + 2))
    with np.errstate(invalid="ignore", over="ignore"):  # NaN/Inf locals propagate, silently
        for start, stop in zip(bounds[:-1], bounds[1:]):
            for at in range(start, stop, _LEVEL_CHUNK):  # a wide level's gathers stay small
                level = order[at:min(stop, at + _LEVEL_CHUNK)]
                worlds[level] = locals_[level] @ worlds[parent[level]]
    return worlds


#: Nodes of one level multiplied per ``matmul`` in :func:`worlds_from_locals`: its
#: temporaries (two gathers and the product) are 3 * 128 bytes a node, 25 MB at most.
_LEVEL_CHUNK = 1 << 16
