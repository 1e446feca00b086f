"""Nearest rotations (polar decomposition) and shear removal, for fixes."""

from __future__ import annotations

import numpy as np

from ._arrays import as_array
from ._space import det3


def _polar_factor(A: np.ndarray, proper: bool) -> np.ndarray:
    """The orthogonal factor ``U @ Vt`` of ``A = U S Vt`` (..., 3, 3); with ``proper``
    the sign of its last singular direction is chosen so that the determinant is +1."""
    U, _, Vt = np.linalg.svd(A)
    if proper:
        flip = det3(U @ Vt) < 0.0
        U = U.copy()
        U[..., :, 2] = np.where(flip[..., None], -U[..., :, 2], U[..., :, 2])
    return U @ Vt


def nearest_rotation(R) -> np.ndarray:
    """The proper rotations closest (Frobenius norm) to matrices.

    The orthogonal polar factor by SVD, ``R = U S Vt -> U diag(1, 1, d) Vt`` with
    ``d = det(U Vt)``, so the result is a rotation (determinant +1) even for a
    reflected input (whose closest rotation flips the least significant direction).

    Parameters
    ----------
    R : array-like, shape (..., 3, 3) or (..., 4, 4)
        For 4x4 input the upper 3x3 is replaced and everything else is kept.

    Returns
    -------
    rotation : ndarray, same shape as ``R``
        For a singular matrix one of the equally near rotations.
    """
    R = np.asarray(R, dtype=np.float64)
    if R.shape[-2:] == (4, 4):
        out = R.copy()
        out[..., :3, :3] = _polar_factor(R[..., :3, :3], proper=True)
        return out
    return _polar_factor(as_array(R, (3, 3), "R"), proper=True)


def orthonormalize(M, keep_scale: bool = True) -> np.ndarray:
    """Remove shear from 4x4 transforms, keeping position, row lengths and handedness.

    The basis rows are normalized, replaced by the nearest orthonormal frame with the
    same handedness (the polar factor of the normalized rows, so no row is preferred),
    then given back their lengths: ``diag(|r|) @ polar(diag(1/|r|) @ M3)``.  A
    reflected matrix stays reflected (determinant sign kept); zero rows stay zero.

    Parameters
    ----------
    M : array-like, shape (..., 4, 4)
    keep_scale : bool, default True
        Keep each basis row's length; False leaves unit rows (an orthonormal frame).

    Returns
    -------
    M : ndarray, shape (..., 4, 4)
        Row 3 and the last column are those of the input.
    """
    M = as_array(M, (4, 4), "M")
    A = M[..., :3, :3]
    lengths = np.linalg.norm(A, axis=-1)
    unit = A / np.where(lengths > 0.0, lengths, 1.0)[..., None]
    frame = _polar_factor(unit, proper=False)
    out = M.copy()
    out[..., :3, :3] = frame * lengths[..., None] if keep_scale else frame
    return out
