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


def fit_offset(left: np.ndarray, right: np.ndarray, plane: Plane, tolerance: float | None = None,
               parents: np.ndarray | None = None) -> float:
    """The offset along the plane's normal that most pairs agree on (a consensus, so
    that one bad chain cannot move the plane and make the good pairs look bad).

    Each pair's midpoint along the normal votes for the offsets within ``tolerance`` of
    it, but a pair whose midpoint is its parent pair's (within ``tolerance``) moved with
    it or agrees with it and does not vote again: a chain counts once.  The winner is the
    midpoint with the most votes (ties: the most pairs, then the one nearest the
    origin).  The result is the median of every midpoint when that is within
    ``tolerance`` of the winner (a few stray pairs move it little), else the median of
    the midpoints within ``tolerance`` of the winner.

    Parameters
    ----------
    left, right : array-like, shape (K, 3)
    plane : Plane
    tolerance : float, optional
        Default: 1% of the pairs' :func:`rig_size`.
    parents : array-like of int, shape (K,), optional
        Per pair, the index of its parent pair, -1 for none
        (:func:`usd_xform.mirror.causes.parent_pairs`); default: none has one.
    """
    if len(left) == 0:
        return 0.0
    mid, votes, tolerance = _votes(left, right, plane, tolerance, parents)
    order = np.argsort(mid, kind="stable")
    mid, votes = mid[order], votes[order]
    if not np.isfinite(mid).all():
        finite = np.isfinite(mid)
        mid, votes = mid[finite], votes[finite]
        if not len(mid):
            return 0.0
    low = np.searchsorted(mid, mid - tolerance, side="left")
    high = np.searchsorted(mid, mid + tolerance, side="right")
    cumulative = np.concatenate([[0.0], np.cumsum(votes)])
    support = cumulative[high] - cumulative[low]
    best = np.lexsort((np.abs(mid), -(high - low), -support))[0]
    median = float(np.median(mid))
    if abs(median - mid[best]) <= tolerance:  # every pair's median agrees with the consensus: the median
        return median
    return float(np.median(mid[low[best]:high[best]]))


def _votes(left, right, plane: Plane, tolerance: float | None, parents) -> tuple[np.ndarray, np.ndarray, float]:
    """The pairs' midpoints along the normal (K,), their votes (K,), 1 or 0
    (:func:`fit_offset`), and the tolerance (its default filled in)."""
    a = Plane(plane).normal_axis
    left, right = np.asarray(left, dtype=np.float64).reshape(-1, 3), np.asarray(right, dtype=np.float64).reshape(-1, 3)
    mid = (left[:, a] + right[:, a]) / 2.0
    if tolerance is None:
        tolerance = 0.01 * rig_size(np.concatenate([left, right]))
    votes = np.ones(len(mid))
    if parents is not None:
        parents = np.asarray(parents, dtype=np.int64)
        below = parents >= 0
        votes[below] = np.abs(mid[below] - mid[parents[below]]) > tolerance
    return mid, votes, tolerance


def fit_plane(
    left: np.ndarray,
    right: np.ndarray,
    planes: Sequence[Plane] = tuple(Plane),
    tolerance: float | None = None,
    parents: np.ndarray | None = None,
) -> list[PlaneFit]:
    """Fit each candidate plane (axis and offset) to paired positions.

    Parameters
    ----------
    left, right : array-like, shape (K, 3)
        Positions of the left and right joint of each pair, in the mirroring space.
    planes : sequence of Plane
        Candidates (default all three).
    tolerance, parents :
        As :func:`fit_offset`: each plane's offset is the consensus of the pairs'
        votes, and a plane's support is the votes of the pairs it reflects within
        ``tolerance``.

    Returns
    -------
    list of PlaneFit
        Best first: the most support, then smallest residual, then smallest rms.
    """
    left = np.asarray(left, dtype=np.float64).reshape(-1, 3)
    right = np.asarray(right, dtype=np.float64).reshape(-1, 3)
    if tolerance is None:
        tolerance = 0.01 * rig_size(np.concatenate([left, right]))
    fits, support = [], {}
    for plane in planes:
        offset = fit_offset(left, right, plane, tolerance, parents)
        fit = PlaneFit(Plane(plane), offset, plane_errors(left, right, plane, offset))
        fits.append(fit)
        _, votes, _ = _votes(left, right, plane, tolerance, parents)
        support[fit.plane] = float(votes[fit.errors <= tolerance].sum())
    return sorted(fits, key=lambda f: (-support[f.plane], f.residual, f.rms))
