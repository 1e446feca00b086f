"""Which mirror convention a rig follows: measure each mode's fit per pair, pick one.

For a pair (source, target) and a mode, the expected target is
``mirror_matrix(source, plane, mode, offset)``; the fit is the angle between the
expected and the authored frame, both orthonormalised (so joint scale does not
count), in degrees.  Frames of different handedness (one determinant negative)
cannot be rotated into each other: such a pair does not fit that mode at all
(``handedness_mismatch``; its angle is reported as 180).

Every mode reflects the position, so the position error is the same for all modes
and is measured by :mod:`usd_xform.mirror.plane`.

Two things are allowed for.  A pair's angle is taken less the symmetry of its gprims
(:attr:`ModeFit.shaped`, :mod:`usd_xform.mirror.shapes`: a capsule turned about its own
axis is the same capsule).  A pair off only because its parent pair is (its mirrored
local fits, :mod:`usd_xform.mirror.causes`) is *inherited* and does not vote: a chain
moved at its top counts once, against the mode, so the convention is the one most pairs
follow and one bad chain cannot outvote it (:attr:`ModeFit.inherited`).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace

import numpy as np

from usd_xform.conventions import MirrorMode, Plane
from usd_xform.errors import UsageError
from usd_xform.mirror.causes import inherited_frames, parent_pairs
from usd_xform.mirror.shapes import Symmetries, residual_angles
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
    shaped : ndarray, shape (K,), or None
        Per pair, ``angles`` less its shape's symmetry; None: the same as ``angles``.
    inherited : ndarray of bool, shape (K,), or None
        Per pair, off only as its parent pair is (its mirrored local fits): it votes
        with the pair it moved with, not again; None: none is, or not measured (only
        the modes with the most fitting pairs are, :func:`fit_modes`).
    """

    mode: MirrorMode
    angles: np.ndarray
    mismatch: np.ndarray
    tolerance: float
    shaped: np.ndarray | None = None
    inherited: np.ndarray | None = None

    @property
    def world(self) -> np.ndarray:
        """The angles less the pairs' shape symmetries (shape (K,))."""
        return self.angles if self.shaped is None else self.shaped

    @property
    def fits(self) -> np.ndarray:
        """Per pair, whether it follows the mode within tolerance (shape (K,))."""
        return self.world <= self.tolerance  # NaN (no frame to compare) is never within

    @property
    def count(self) -> int:
        return int(self.fits.sum())

    @property
    def voters(self) -> int:
        """The pairs that count: all but the inherited ones."""
        return len(self.angles) - (int(self.inherited.sum()) if self.inherited is not None else 0)

    @property
    def fraction(self) -> float:
        return self.count / self.voters if self.voters else 0.0

    def _voting(self) -> np.ndarray:
        return self.world if self.inherited is None else self.world[~self.inherited]

    @property
    def max(self) -> float:
        return float(np.nanmax(self._voting())) if self.voters else 0.0

    @property
    def median(self) -> float:
        return float(np.nanmedian(self._voting())) if self.voters else 0.0

    def describe(self) -> str:
        """``behavior 21/30 within 1 deg (max 180, median 0.00)``; inherited pairs, which
        do not vote, are not among the 30."""
        text = f"{self.mode.value} {self.count}/{self.voters} within {self.tolerance:g} deg"
        if self.voters:
            text += f" (max {self.max:.3g}, median {self.median:.3g}"
            mismatched = int(self.mismatch.sum())
            text += f", {mismatched} of other handedness" if mismatched else ""
            inherited = len(self.angles) - self.voters
            text += f", {inherited} moved with a parent pair)" if inherited else ")"
        return text


def fit_modes(
    source: np.ndarray,
    target: np.ndarray,
    plane: Plane,
    offset: float = 0.0,
    tolerance: float = ANGLE_TOLERANCE_DEG,
    modes: Iterable[MirrorMode] = tuple(MirrorMode),
    rows: tuple[np.ndarray, np.ndarray] | None = None,
    symmetries: Symmetries | None = None,
    parent_index: np.ndarray | None = None,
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
    symmetries : Symmetries, optional
        Per pair (shape (K,)), the symmetry of its gprims, allowed for in ``shaped``.
    parent_index : array-like of int, shape (N,), optional
        With ``rows`` into one rig's matrices (``source is target``): the rig's parents,
        so that the pairs off only below an off parent pair are found (:attr:`ModeFit.inherited`),
        for the modes with the most fitting pairs (the others' would change no ranking).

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
    parts: list[list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = [[] for _ in modes]
    for k in range(0, max(len(source_rows), 1), _PAIRS_CHUNK):  # bounded temporaries on a million-prim rig
        chunk = slice(k, k + _PAIRS_CHUNK)
        # orthonormalised once for every mode
        sources, targets = _Frames.of(source[source_rows[chunk]]), _Frames.of(target[target_rows[chunk]])
        shapes = symmetries.take(np.arange(len(source_rows))[chunk]) if symmetries is not None else None
        for found, mode in zip(parts, modes):
            expected = sources.mirrored(plane, mode)
            angles, mismatch = _angles_between(expected, targets)
            shaped = angles if shapes is None else residual_angles(expected.rotation, targets.rotation, angles, mismatch, shapes)
            found.append((angles, mismatch, shaped))
    fits = []
    for found, mode in zip(parts, modes):
        angles, mismatch, shaped = (np.concatenate(column) for column in zip(*found))
        fits.append(ModeFit(mode, angles, mismatch, tolerance, None if symmetries is None else shaped))
    if parent_index is not None and fits:
        # inherited pairs change no count, only the voters and the median a tie is broken by: they are found
        # for the modes with the most fitting pairs (a mode that fits few would find most pairs inherited)
        parents = parent_pairs(parent_index, source_rows, target_rows)
        best = max(f.count for f in fits)
        fits = [replace(f, inherited=_inherited(source, parent_index, source_rows, target_rows, parents, f.angles,
                                                f.world, plane, f.mode, offset, tolerance, symmetries))
                if f.count == best else f for f in fits]
    return sorted(fits, key=lambda f: (-f.count, np.nan_to_num(f.median, nan=np.inf)))


def inherited_errors(matrices: np.ndarray, parent_index: np.ndarray, left: np.ndarray, right: np.ndarray,
                     plane: Plane, mode: MirrorMode, offset: float = 0.0,
                     symmetries: Symmetries | None = None) -> tuple[np.ndarray, np.ndarray]:
    """How far the right joints are from the frames their mirrored locals give
    (:func:`usd_xform.mirror.causes.inherited_frames`), for pairs with a parent pair.

    Parameters
    ----------
    matrices : ndarray, shape (N, 4, 4)
    parent_index : ndarray of int, shape (N,)
    left, right : ndarray of int, shape (K,)
    symmetries : Symmetries, optional
        Shape (K,): allowed for in the angles.

    Returns
    -------
    angles : ndarray, shape (K,)
        Degrees (as :func:`frame_angles`, less the pair's shape symmetry).
    position_errors : ndarray, shape (K,)
        Distances in the rig's space.
    """
    angles, errors = [np.zeros(0)], [np.zeros(0)]
    for k in range(0, len(left), _PAIRS_CHUNK):
        chunk = slice(k, k + _PAIRS_CHUNK)
        inherited = inherited_frames(matrices, parent_index, left[chunk], right[chunk], plane, mode, offset)
        authored = matrices[right[chunk]]
        expected, targets = _Frames.of(inherited), _Frames.of(authored)
        found, mismatch = _angles_between(expected, targets)
        if symmetries is not None:
            found = residual_angles(expected.rotation, targets.rotation, found, mismatch,
                                    symmetries.take(np.arange(len(left))[chunk]))
        angles.append(found)
        errors.append(np.linalg.norm(inherited[:, 3, :3] - authored[:, 3, :3], axis=-1))
    return np.concatenate(angles), np.concatenate(errors)


def _inherited(matrices, parent_index, left, right, parents, angles, shaped, plane, mode, offset, tolerance,
               symmetries) -> np.ndarray | None:
    """:attr:`ModeFit.inherited` under ``mode``: the pairs off below a parent pair whose
    frames are off, whose mirrored locals fit (:func:`inherited_errors`); None for none."""
    moved = np.flatnonzero((parents >= 0) & ~(shaped <= tolerance))
    moved = moved[~(angles[parents[moved]] <= tolerance)]  # the parent pair's frames are off (NaN: off)
    if not len(moved):
        return None
    local, _ = inherited_errors(matrices, parent_index, left[moved], right[moved], plane, mode, offset,
                                symmetries.take(moved) if symmetries is not None else None)
    inherited = np.zeros(len(angles), dtype=bool)
    inherited[moved] = local <= tolerance
    return inherited if inherited.any() else None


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
