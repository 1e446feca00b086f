"""Put some joints of a hierarchy at new space matrices, keep the others' locals.

The shared step of skeleton and Xform mirroring: the targets get the mirrored space
matrices; every other joint keeps its local matrix (so an unpaired child of a
target moves with it), and each target's local is recomputed against its parent's
*new* space matrix: ``local = space @ inv(parent_space)`` (row vectors).
"""

from __future__ import annotations

import numpy as np

from usd_xform.xmath import affine_inverse, depths_from_parents


def mirror_targets(
    matrices: np.ndarray,
    sources: np.ndarray,
    targets: np.ndarray,
    mirror,
) -> np.ndarray:
    """A copy of ``matrices`` with ``matrices[..., targets]`` replaced by
    ``mirror(matrices[..., sources])`` (all taken from the input, so a swap reads
    the original values of both sides).

    Parameters
    ----------
    matrices : ndarray, shape (..., N, 4, 4)
    sources, targets : ndarray of int, shape (P,)
    mirror : callable
        ``(..., P, 4, 4) -> (..., P, 4, 4)``.
    """
    out = np.array(matrices, dtype=np.float64, copy=True)
    if len(targets):
        out[..., targets, :, :] = mirror(np.asarray(matrices)[..., sources, :, :])
    return out


def repose(
    locals_: np.ndarray,
    parent_index: np.ndarray,
    wanted: np.ndarray,
    is_target: np.ndarray,
    root_parent: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Space matrices and locals after moving the targets to ``wanted``.

    Parameters
    ----------
    locals_ : array-like, shape (..., N, 4, 4)
        Current local matrices (any leading batch, e.g. time samples).
    parent_index : array-like of int, shape (N,)
        -1 for roots; parents listed before children.
    wanted : array-like, shape (..., N, 4, 4)
        Space matrices; only the targets' rows are read.
    is_target : array-like of bool, shape (N,)
    root_parent : array-like, shape (..., N, 4, 4), optional
        For each root, the space matrix of what it hangs under (identity by default).

    Returns
    -------
    spaces : ndarray, shape (..., N, 4, 4)
        Every joint's new space matrix.
    locals : ndarray, shape (..., N, 4, 4)
        The input locals with the targets' replaced (affine: their last column is
        exactly ``(0, 0, 0, 1)``).
    """
    locals_ = np.asarray(locals_, dtype=np.float64)
    wanted = np.asarray(wanted, dtype=np.float64)
    parent = np.asarray(parent_index, dtype=np.int64)
    is_target = np.asarray(is_target, dtype=bool)
    batch = np.broadcast_shapes(locals_.shape[:-3], wanted.shape[:-3])
    n = len(parent)

    def joint_major(A: np.ndarray) -> np.ndarray:
        """``A`` broadcast to (..., N, 4, 4) as a contiguous (N, ..., 4, 4) array: one
        level's joints are then whole blocks, cheap to gather."""
        return np.ascontiguousarray(np.moveaxis(np.broadcast_to(A, batch + (n, 4, 4)), -3, 0))

    L, W = joint_major(locals_), joint_major(wanted)
    R = None if root_parent is None else joint_major(np.asarray(root_parent, dtype=np.float64))
    spaces = np.empty_like(L)
    out = L.copy()
    depth = depths_from_parents(parent)
    for level in range(int(depth.max()) + 1 if n else 0):
        idx = np.flatnonzero(depth == level)
        par = parent[idx]
        has = par >= 0
        parent_space = np.empty((len(idx),) + L.shape[1:])
        parent_space[has] = spaces[par[has]]
        parent_space[~has] = np.eye(4) if R is None else R[idx[~has]]
        moved = is_target[idx]
        level_spaces = L[idx] @ parent_space
        if moved.any():
            t = idx[moved]
            level_spaces[moved] = W[t]
            out[t] = W[t] @ affine_inverse(parent_space[moved])
            out[t, ..., :, 3] = (0.0, 0.0, 0.0, 1.0)  # affine by construction; drop rounding noise
        spaces[idx] = level_spaces
    return np.moveaxis(spaces, 0, -3), np.moveaxis(out, 0, -3)
