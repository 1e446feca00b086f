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
    if root_parent is None:
        root_parent = np.broadcast_to(np.eye(4), batch + (n, 4, 4))
    root_parent = np.broadcast_to(np.asarray(root_parent, dtype=np.float64), batch + (n, 4, 4))
    locals_ = np.broadcast_to(locals_, batch + (n, 4, 4))
    wanted = np.broadcast_to(wanted, batch + (n, 4, 4))
    spaces = np.empty(batch + (n, 4, 4))
    out = np.array(locals_, copy=True)
    depth = depths_from_parents(parent)
    for level in range(int(depth.max()) + 1 if n else 0):
        idx = np.flatnonzero(depth == level)
        par = parent[idx]
        parent_space = np.where(
            (par >= 0)[:, None, None], spaces[..., np.maximum(par, 0), :, :], root_parent[..., idx, :, :]
        )
        moved = is_target[idx]
        spaces[..., idx, :, :] = np.where(
            moved[:, None, None], wanted[..., idx, :, :], locals_[..., idx, :, :] @ parent_space
        )
        if moved.any():
            t = idx[moved]
            out[..., t, :, :] = wanted[..., t, :, :] @ affine_inverse(parent_space[..., moved, :, :])
            out[..., t, :, 3] = (0.0, 0.0, 0.0, 1.0)  # affine by construction; drop rounding noise
    return spaces, out
