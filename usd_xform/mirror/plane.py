"""The mirror plane: fit it to paired positions, measure how well pairs follow it.

A plane is one of :class:`usd_xform.conventions.Plane` (``yz``: normal X, ``xz``:
normal Y, ``xy``: normal Z) at ``offset`` along its normal: the points with
``p[axis] == offset``.  Reflecting a point changes only its normal component,
``p[axis] -> 2 * offset - p[axis]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from usd_xform.conventions import Plane


def reflect_points(points: np.ndarray, plane: Plane, offset: float = 0.0) -> np.ndarray:
    """Reflect points through the plane.

    Parameters
    ----------
    points : array-like, shape (..., 3)
    plane : Plane
    offset : float
        Position of the plane along its normal axis.

    Returns
    -------
    ndarray, shape (..., 3)
    """
    out = np.array(points, dtype=np.float64, copy=True)
    a = Plane(plane).normal_axis
    out[..., a] = 2.0 * offset - out[..., a]
    return out


def rig_size(points: np.ndarray) -> float:
    """The diagonal of the bounding box of ``points`` (shape (N, 3)); 1.0 for fewer
    than two distinct points, so that relative tolerances stay meaningful.

    Computed scaled by the largest extent, so that coordinates near the float limit
    (1e300) give their finite diagonal rather than an overflow; an extent beyond the
    float range gives ``inf``.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(points) == 0:
        return 1.0
    with np.errstate(over="ignore"):  # an extent beyond the float range is inf
        extent = points.max(axis=0) - points.min(axis=0)
    top = float(np.max(extent))
    if _SCALED_NORM_ABOVE < top < np.inf:  # the squares would overflow
        size = top * float(np.linalg.norm(extent / top))
    else:  # inf and NaN extents give inf and NaN
        size = float(np.linalg.norm(extent))
    return size if size > 0 else 1.0


#: Extents above which :func:`rig_size` scales before squaring (their squares overflow
#: near 1e154).
_SCALED_NORM_ABOVE = 1e150


@dataclass(frozen=True)
class PlaneFit:
    """A plane and how well the pairs' positions follow it.

    Attributes
    ----------
    plane : Plane
    offset : float
    errors : ndarray, shape (K,)
        Per pair, ``|reflect(left) - right|``.
    residual : float
        The largest of ``errors`` (0 for no pairs).
    rms : float
    """

    plane: Plane
    offset: float
    errors: np.ndarray

    @property
    def residual(self) -> float:
        return float(self.errors.max()) if self.errors.size else 0.0

    @property
    def rms(self) -> float:
        return float(np.sqrt(np.mean(self.errors**2))) if self.errors.size else 0.0


def plane_errors(left: np.ndarray, right: np.ndarray, plane: Plane, offset: float = 0.0,
                 rows: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """``|reflect(left) - right|`` per pair; ``left``, ``right`` shape (K, 3) -> (K,).
    With ``rows`` (two int arrays of shape (K,)), ``left`` and ``right`` are any (N, 3)
    points and the pairs are ``left[rows[0][k]]``, ``right[rows[1][k]]``.  Large inputs
    are measured (and gathered) a batch at a time."""
    left, right = np.asarray(left, dtype=np.float64), np.asarray(right, dtype=np.float64)
    if rows is None and (left.ndim != 2 or len(left) <= _ERRORS_CHUNK):
        return np.linalg.norm(reflect_points(left, plane, offset) - right, axis=-1)
    batches = [slice(k, k + _ERRORS_CHUNK) for k in range(0, len(left) if rows is None else len(rows[0]), _ERRORS_CHUNK)]
    if rows is None:
        pairs = ((left[batch], right[batch]) for batch in batches)
    else:
        pairs = ((left[rows[0][batch]], right[rows[1][batch]]) for batch in batches)
    return np.concatenate([np.zeros(0), *(plane_errors(a, b, plane, offset) for a, b in pairs)])


#: Pairs per batch of :func:`plane_errors` (bounded temporaries at half a million pairs).
_ERRORS_CHUNK = 1 << 14


def fit_offset(left: np.ndarray, right: np.ndarray, plane: Plane) -> float:
    """The offset along the plane's normal that best fits the pairs: the median of
    the pairs' midpoints along the normal (robust to a few asymmetric pairs)."""
    a = Plane(plane).normal_axis
    if len(left) == 0:
        return 0.0
    return float(np.median((np.asarray(left)[:, a] + np.asarray(right)[:, a]) / 2.0))


def fit_plane(
    left: np.ndarray,
    right: np.ndarray,
    planes: Sequence[Plane] = tuple(Plane),
) -> list[PlaneFit]:
    """Fit each candidate plane (axis and offset) to paired positions.

    Parameters
    ----------
    left, right : array-like, shape (K, 3)
        Positions of the left and right joint of each pair, in the mirroring space.
    planes : sequence of Plane
        Candidates (default all three).

    Returns
    -------
    list of PlaneFit
        Best first: smallest residual, then smallest rms.
    """
    left = np.asarray(left, dtype=np.float64).reshape(-1, 3)
    right = np.asarray(right, dtype=np.float64).reshape(-1, 3)
    fits = []
    for plane in planes:
        offset = fit_offset(left, right, plane)
        fits.append(PlaneFit(Plane(plane), offset, plane_errors(left, right, plane, offset)))
    return sorted(fits, key=lambda f: (f.residual, f.rms))
