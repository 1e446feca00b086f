"""Per-matrix health metrics: shear angle, determinant, handedness, singular,
non-finite, projective; one vectorized pass over (..., 4, 4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usd_xform.conventions import SINGULAR_TOLERANCE

from ._arrays import as_array
from ._space import det3, is_affine


@dataclass(frozen=True)
class Metrics:
    """Metrics of a batch of matrices; every field has the batch shape ``(...)``.

    Attributes
    ----------
    shear_angle : ndarray of float
        Degrees: the largest deviation from 90 degrees of the angle between any two
        basis rows (rows 0-2 of the upper 3x3), in [0, 90].  0 for orthogonal rows
        (any scale, any reflection).  A pair with a zero-length row counts as 0 (the
        matrix is singular).  nan for non-finite matrices.
    determinant : ndarray of float
        Determinant of the upper 3x3 (nan for non-finite matrices).
    handedness : ndarray of int8
        +1 (right-handed, det > 0), -1 (a reflection, det < 0), 0 for singular or
        non-finite matrices.
    singular : ndarray of bool
        ``|det| <= singular_tolerance * L**3`` where ``L`` is the longest basis row:
        the volume relative to a cube of the largest scale, so the test does not depend
        on units (a uniformly tiny or huge matrix is not singular; a flattened one is).
        A zero matrix is singular; non-finite matrices are not reported singular.
    non_finite : ndarray of bool
        Any entry of the 4x4 is nan or inf.
    projective : ndarray of bool
        The last column differs from ``(0, 0, 0, 1)`` by more than
        ``projective_tolerance`` in some entry (or holds nan/inf).  Real files carry
        round-off there (``M[3, 3] == 1 + 2e-16`` in exported skeletons), which is not
        a projective transform.
    """

    shear_angle: np.ndarray
    determinant: np.ndarray
    handedness: np.ndarray
    singular: np.ndarray
    non_finite: np.ndarray
    projective: np.ndarray


#: Largest deviation of a last-column entry from ``(0, 0, 0, 1)`` that still counts as
#: affine (round-off of exporters, far below any intended projection).
PROJECTIVE_TOLERANCE = 1e-9


def matrix_metrics(
    M, singular_tolerance: float = SINGULAR_TOLERANCE, projective_tolerance: float = PROJECTIVE_TOLERANCE
) -> Metrics:
    """Health metrics of 4x4 transforms (see :class:`Metrics` for each field).

    Parameters
    ----------
    M : array-like, shape (..., 4, 4)
        Row-vector transforms (basis vectors are rows 0-2).
    singular_tolerance : float, default ``conventions.SINGULAR_TOLERANCE``
        Relative volume below which a matrix counts as singular.
    projective_tolerance : float, default ``PROJECTIVE_TOLERANCE`` (1e-9)
        Absolute deviation of the last column from ``(0, 0, 0, 1)`` tolerated.

    Returns
    -------
    Metrics
        Each field of shape ``(...)``.
    """
    M = as_array(M, (4, 4), "M")
    non_finite = ~np.all(np.isfinite(M), axis=(-2, -1))
    A = M[..., :3, :3]
    with np.errstate(invalid="ignore", divide="ignore"):
        shear_angle, longest = _shear_and_longest(A)
        determinant = det3(A)
        singular = np.abs(determinant) <= singular_tolerance * longest**3
    singular &= ~non_finite
    handedness = np.where(singular | non_finite, 0, np.sign(determinant)).astype(np.int8)
    return Metrics(
        shear_angle=np.where(non_finite, np.nan, shear_angle),
        determinant=np.where(non_finite, np.nan, determinant),
        handedness=handedness,
        singular=singular,
        non_finite=non_finite,
        projective=~is_affine(M, projective_tolerance),
    )


def shear_angle(A) -> np.ndarray:
    """Degrees: the largest deviation from 90 degrees between two basis rows of
    ``A`` (..., 3, 3) (:attr:`Metrics.shear_angle`, without the non-finite masking;
    rows may have any length: scaling a row does not change it)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return _shear_and_longest(as_array(A, (3, 3), "A"))[0]


def _shear_and_longest(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shear angle (degrees) of the basis rows of ``A`` (..., 3, 3) and the length of
    the longest row."""
    r0, r1, r2 = A[..., 0, :], A[..., 1, :], A[..., 2, :]
    n0 = np.sqrt(np.einsum("...i,...i->...", r0, r0))
    n1 = np.sqrt(np.einsum("...i,...i->...", r1, r1))
    n2 = np.sqrt(np.einsum("...i,...i->...", r2, r2))
    largest_cos = np.maximum.reduce(
        [
            _abs_cos(np.einsum("...i,...i->...", r0, r1), n0 * n1),
            _abs_cos(np.einsum("...i,...i->...", r0, r2), n0 * n2),
            _abs_cos(np.einsum("...i,...i->...", r1, r2), n1 * n2),
        ]
    )
    return np.degrees(np.arcsin(np.minimum(largest_cos, 1.0))), np.maximum(np.maximum(n0, n1), n2)


def _abs_cos(dot: np.ndarray, norms: np.ndarray) -> np.ndarray:
    """``|dot| / norms``, 0 where a norm is zero."""
    return np.where(norms > 0.0, np.abs(dot) / np.where(norms > 0.0, norms, 1.0), 0.0)
