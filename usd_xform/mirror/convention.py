"""Which mirror convention a rig follows: measure each mode's fit per pair, pick one.

For a pair (source, target) and a mode, the expected target is
``mirror_matrix(source, plane, mode, offset)``; the fit is the angle between the
expected and the authored frame, both orthonormalised (so joint scale does not
count), in degrees.  Frames of different handedness (one determinant negative)
cannot be rotated into each other: such a pair does not fit that mode at all
(``handedness_mismatch``; its angle is reported as 180).

Every mode reflects the position, so the position error is the same for all modes
and is measured by :mod:`usd_xform.mirror.plane`.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from usd_xform.conventions import MirrorMode, Plane
from usd_xform.errors import UsageError
from usd_xform.xmath import mirror_matrix, nearest_rotation

#: Default: a pair follows a mode when its frames agree within this many degrees.
ANGLE_TOLERANCE_DEG = 1.0
#: Default: ``auto`` accepts a mode that fits at least this fraction of the pairs.
MIN_FIT_FRACTION = 0.6


def frame_angles(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angle between the orthonormalised frames of ``a`` and ``b``.

    Parameters
    ----------
    a, b : array-like, shape (..., 3, 3) or (..., 4, 4)
        Row-vector frames (basis rows); only the upper 3x3 is used.

    Returns
    -------
    angles : ndarray, shape (...)
        Degrees in [0, 180]; 180 where the handedness differs, NaN where a frame is
        singular.
    mismatch : ndarray of bool, shape (...)
        Where the two determinants have opposite signs.
    """
    return _angles_between(_Frames.of(a), _Frames.of(b))


@dataclass(frozen=True)
class _Frames:
    """Orthonormalised frames: ``rotation`` (..., 3, 3), the nearest rotation of the
    frame with its handedness taken out (identity where singular); ``det`` (...), the
    frame's determinant; ``singular`` (...)."""

    rotation: np.ndarray
    det: np.ndarray
    singular: np.ndarray

    @classmethod
    def of(cls, frames) -> "_Frames":
        a = np.asarray(frames, dtype=np.float64)[..., :3, :3]
        det = np.linalg.det(a)
        singular = np.abs(det) < 1e-12
        sign = np.where(det < 0, -1.0, 1.0)[..., None, None]
        return cls(nearest_rotation(np.where(singular[..., None, None], np.eye(3), a * sign)), det, singular)

    def mirrored(self, plane: Plane, mode: MirrorMode) -> "_Frames":
        """The frames of ``mirror_matrix(frames, plane, mode)``, without a new
        orthonormalisation: every mode maps the 3x3 to ``Q1 @ A @ Q2`` with ``Q1``,
        ``Q2`` orthogonal, whose nearest rotation (handedness taken out) is
        ``Q1 @ R @ Q2`` times the sign of ``det(Q1 @ Q2)``."""
        rotation = np.zeros((*self.rotation.shape[:-2], 4, 4))
        rotation[..., :3, :3] = self.rotation
        rotation[..., 3, 3] = 1.0
        mirrored = mirror_matrix(rotation, Plane(plane).value, MirrorMode(mode).value)[..., :3, :3]
        sign = np.where(np.linalg.det(mirrored) < 0, -1.0, 1.0)
        return _Frames(mirrored * sign[..., None, None], self.det * sign, self.singular)


def _angles_between(a: _Frames, b: _Frames) -> tuple[np.ndarray, np.ndarray]:
    """:func:`frame_angles` of two orthonormalised frame sets."""
    rel = a.rotation @ np.swapaxes(b.rotation, -1, -2)
    cos = (np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0
    sin = np.linalg.norm(rel - np.swapaxes(rel, -1, -2), axis=(-2, -1)) / (2.0 * np.sqrt(2.0))
    angles = np.degrees(np.arctan2(sin, cos))  # accurate near 0 and 180, unlike arccos
    mismatch = (a.det < 0) != (b.det < 0)
    singular = a.singular | b.singular
    angles = np.where(mismatch, 180.0, angles)
    return np.where(singular, np.nan, angles), mismatch & ~singular


@dataclass(frozen=True)
class ModeFit:
    """How well one mode explains the pairs.

    Attributes
    ----------
    mode : MirrorMode
    angles : ndarray, shape (K,)
        Per pair, degrees between expected and authored target frames.
    mismatch : ndarray of bool, shape (K,)
        Handedness differs.
    tolerance : float
        Degrees.
    """

    mode: MirrorMode
    angles: np.ndarray
    mismatch: np.ndarray
    tolerance: float

    @property
    def fits(self) -> np.ndarray:
        """Per pair, whether it follows the mode within tolerance (shape (K,))."""
        return self.angles <= self.tolerance  # NaN (no frame to compare) is never within

    @property
    def count(self) -> int:
        return int(self.fits.sum())

    @property
    def fraction(self) -> float:
        return self.count / len(self.angles) if len(self.angles) else 0.0

    @property
    def max(self) -> float:
        return float(np.nanmax(self.angles)) if len(self.angles) else 0.0

    @property
    def median(self) -> float:
        return float(np.nanmedian(self.angles)) if len(self.angles) else 0.0

    def describe(self) -> str:
        """``behavior 21/30 within 1 deg (max 180, median 0.00)``."""
        text = f"{self.mode.value} {self.count}/{len(self.angles)} within {self.tolerance:g} deg"
        if len(self.angles):
            text += f" (max {self.max:.3g}, median {self.median:.3g}"
            mismatched = int(self.mismatch.sum())
            text += f", {mismatched} of other handedness)" if mismatched else ")"
        return text


def fit_modes(
    source: np.ndarray,
    target: np.ndarray,
    plane: Plane,
    offset: float = 0.0,
    tolerance: float = ANGLE_TOLERANCE_DEG,
    modes: Iterable[MirrorMode] = tuple(MirrorMode),
    rows: tuple[np.ndarray, np.ndarray] | None = None,
) -> list[ModeFit]:
    """Measure every mode on the pairs ``source[k] -> target[k]``.

    Parameters
    ----------
    source, target : array-like, shape (K, 4, 4)
        The pairs' matrices in the mirroring space (skeleton space, world, or the
        root's space).  Every mode is its own inverse, so the direction does not
        matter.  With ``rows``, any (N, 4, 4) arrays (a rig's matrices, twice).
    rows : pair of int arrays of shape (K,), optional
        The pairs' rows in ``source`` and in ``target``: the pairs are
        ``source[rows[0][k]] -> target[rows[1][k]]``, gathered a batch at a time.
    plane, offset : Plane, float
        The plane (frames do not depend on its offset).
    tolerance : float
        Degrees.

    Returns
    -------
    list of ModeFit
        Best first (most pairs within tolerance, then smallest median angle).
    """
    source = np.asarray(source, dtype=np.float64).reshape(-1, 4, 4)
    target = np.asarray(target, dtype=np.float64).reshape(-1, 4, 4)
    if rows is None:
        rows = (np.arange(len(source)), np.arange(len(target)))
    source_rows, target_rows = (np.asarray(r, dtype=np.int64) for r in rows)
    modes = [MirrorMode(mode) for mode in modes]
    parts: list[list[tuple[np.ndarray, np.ndarray]]] = [[] for _ in modes]
    for k in range(0, max(len(source_rows), 1), _PAIRS_CHUNK):  # bounded temporaries on a million-prim rig
        chunk = slice(k, k + _PAIRS_CHUNK)
        # orthonormalised once for every mode
        sources, targets = _Frames.of(source[source_rows[chunk]]), _Frames.of(target[target_rows[chunk]])
        for found, mode in zip(parts, modes):
            found.append(_angles_between(sources.mirrored(plane, mode), targets))
    fits = [ModeFit(mode, np.concatenate([a for a, _ in found]), np.concatenate([m for _, m in found]), tolerance)
            for found, mode in zip(parts, modes)]
    return sorted(fits, key=lambda f: (-f.count, np.nan_to_num(f.median, nan=np.inf)))


#: Pairs measured per batch in :func:`fit_modes` (its temporaries are a few (K, 4, 4)
#: arrays per mode).
_PAIRS_CHUNK = 1 << 14


def choose_mode(fits: list[ModeFit], min_fraction: float = MIN_FIT_FRACTION, where: str = "") -> MirrorMode:
    """The mode ``auto`` picks: the best of :func:`fit_modes` when it fits at least
    ``min_fraction`` of the pairs.

    Raises
    ------
    UsageError
        When there are no pairs, or no mode fits enough of them; the message lists
        every mode's fit.
    """
    prefix = f"{where}: " if where else ""
    if not fits or not len(fits[0].angles):
        raise UsageError(f"{prefix}--mode auto needs left/right pairs to measure; none were found")
    best = fits[0]
    if best.fraction >= min_fraction:
        return best.mode
    detail = "; ".join(f.describe() for f in fits)
    raise UsageError(
        f"{prefix}no mirror mode fits the rig's pairs (need {min_fraction:.0%} within {best.tolerance:g} deg): "
        f"{detail}; pass --mode behavior|orientation|symmetric|reflection"
    )
