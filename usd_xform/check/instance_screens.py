"""Cheap, conservative screens of PointInstancer arrays in their own precision.

:mod:`usd_xform.check.instances` checks millions of instances.  The exact tests
(float64, :mod:`usd_xform.xmath` matrices) run only on the rows these screens cannot
vouch for; a screen may flag a row that is fine (the exact test then clears it) but
never clears a row the exact test would flag, so the findings are the exact tests'.

Quaternion columns: a chunk of ``orientations`` (K, 4) half or ``orientationsf``
(K, 4) float, rows ``(x, y, z, w)``, becomes four contiguous columns (4, K) in the
screen's dtype (:func:`quaternion_columns`; half goes through an exact bit-level
conversion, ~3x faster than numpy's cast).

Unit length: ``|q|^2`` in that dtype, inside :attr:`Screens.n2_band` (the exact band
narrowed by 8 units of roundoff), vouches for a finite, unit-enough quaternion.

Scales and determinants: for instances whose quaternions are in the band and whose
scales are all positive (``smin > 0``, ``smax`` finite over the chunk),
``|det L| = |det S| det R >= (smin / smax)^2 * largest^3 * (1 - 4 n2 e)`` with
``e`` the band's half width, ``det R = 1 + 4 |v|^2 (|q|^2 - 1)`` for usd-core's
unnormalized matrix (:func:`usd_xform.check.instances` states it): no zero or
negative scale, no singular instance (:meth:`Screens.scales_clear`).

World shear (:class:`ShearScreen`): instance ``i``'s world basis rows are
``s_j r_j W`` (``r_j`` the rows of its rotation matrix ``R``, ``W`` the instancer's
world 3x3); the angles between them do not depend on ``s`` and are those of the
Gram matrix ``H = R G R^T`` with ``G = W W^T``.  Writing ``G = l1 (I + d0 a0 a0^T
+ d2 a2 a2^T)`` from its eigenvalues ``l0 <= l1 <= l2`` (eigenvectors ``a_m``,
``d_m = l_m / l1 - 1``) and, for usd-core's matrix of ``q = (v, w)`` as authored
(``R = I - 2w[v]x + 2[v]x^2``, not normalized), ``R R^T = I + 4 (1 - |q|^2)
(v v^T - |v|^2 I)``::

    H / l1 = R R^T + sign(d0) e0 e0^T + sign(d2) e2 e2^T,   e_m = R (sqrt|d_m| a_m)

exactly, for any ``q``; ``R a = a - w u + v x u`` with ``u = 2 v x a``.  So the six
entries of ``H`` cost ~40 elementwise operations per instance (~70 when the world
scales along three distinct axes, ~20 fewer when two of its scales are equal: one
``d`` is zero), without forming ``R``.  An instance is a candidate when
``H_jk^2 > t^2 H_jj H_kk`` for a pair of rows, ``t = sin(tolerance) - margin``; the
margin bounds the screen dtype's rounding: ``2 rho (64 u (1 + |d0| + d2) + skipped
|d|) / (l0 / l1)``, ``u`` the unit roundoff, ``rho`` the band's bound on ``|r_j|^2``
ratios (about ``256 u`` times the condition number of ``G``).  Float32 is used where
that margin is below a quarter of ``sin(tolerance)`` (half orientations at their
0.448 deg tolerance, under worlds scaled up to ~100:1 per axis), float64 otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Screens", "ShearScreen", "quaternion_columns"]

#: Units of roundoff of the screen dtype allowed in ``|q|^2`` (4 squares, 3 sums).
_N2_ROUNDOFF = 8.0
#: Rounding bound factor of the shear screen's Gram entries (see the module docstring).
_GRAM_ROUNDOFF = 64.0
#: ``d`` below this (relative to the middle eigenvalue) is left out, its size added to the margin.
_NEGLIGIBLE_D = 1e-9
#: Half's exponent and significand bits moved into float32's, sign kept (``0x8FFFE000``).
_HALF_BITS_IN_FLOAT = np.int32(np.uint32(0x8FFFE000).view(np.int32))
#: 2**112 rebases half's exponent (bias 15) on float32's (bias 127).
_HALF_EXPONENT_REBASE = np.float32(2.0**112)


def quaternion_columns(q: np.ndarray, dtype: type) -> np.ndarray:
    """The columns of quaternions ``q`` (K, 4) float16 or float32, rows ``(x, y, z,
    w)``, as one contiguous (4, K) array of ``dtype`` (float32 or float64; float64
    values stay float64).

    Half values convert exactly (zeros and subnormals included) by moving their bits:
    the int16 sign-extended and shifted left 13 puts sign, exponent and significand
    in float32's places, ``* 2**112`` rebases the exponent.  Half Inf and NaN come out
    as finite values of magnitude 65536 or more (so they fail every unit screen and
    reach the exact tests, which read the original array).
    """
    if q.dtype == np.float16:
        columns = np.empty((4, len(q)), dtype=np.float32)
        bits = columns.view(np.int32)
        np.left_shift(q.view(np.int16).T, 13, out=bits, dtype=np.int32)
        np.bitwise_and(bits, _HALF_BITS_IN_FLOAT, out=bits)
        np.multiply(columns, _HALF_EXPONENT_REBASE, out=columns)
        return columns if dtype == np.float32 else columns.astype(dtype)
    columns = np.empty((4, len(q)), dtype=np.result_type(dtype, q.dtype))  # float64 stays float64
    columns[...] = q.T
    return columns


def _unit_roundoff(dtype: type) -> float:
    return float(np.finfo(dtype).eps) / 2.0


@dataclass(frozen=True)
class ShearScreen:
    """Which instances under one instancer world 3x3 may have a sheared world matrix.

    Attributes
    ----------
    terms : tuple of (ndarray (3,), float)
        ``(sqrt|d_m| a_m, sign(d_m))`` for the eigen-directions that count.
    threshold : float
        ``t``: a pair of rows whose ``|cos|`` exceeds it makes a candidate.
    dtype : type
        float32 or float64: the dtype of the columns :meth:`candidates` takes.
    """

    terms: tuple[tuple[np.ndarray, float], ...]
    threshold: float
    dtype: type

    @classmethod
    def of(cls, world3: np.ndarray, tolerance_deg: float, band: float) -> ShearScreen | bool:
        """The screen for instancer world 3x3 ``world3`` (rows), shear tolerance
        ``tolerance_deg``, and quaternions whose ``| |q|^2 - 1 |`` is at most
        ``band``; or True when every instance must be measured exactly (a singular
        world, a tolerance too fine for float64), False when none can be sheared
        (a tolerance of 90 degrees or more)."""
        if tolerance_deg >= 90.0:
            return False
        gram = world3 @ world3.T
        low, mid, high = np.linalg.eigvalsh(gram)
        if not (np.isfinite(gram).all() and low > 0.0 and 2.0 * band < 1.0):
            return True
        values, vectors = np.linalg.eigh(gram / mid)
        terms, skipped, spread = [], 0.0, 1.0
        for m in (0, 2):
            d = float(values[m] - 1.0)
            spread += abs(d)
            if abs(d) <= _NEGLIGIBLE_D:
                skipped += abs(d)
            else:
                terms.append((math.sqrt(abs(d)) * vectors[:, m], math.copysign(1.0, d)))
        rho = ((1.0 + 2.0 * band) / (1.0 - 2.0 * band)) ** 2
        sine = math.sin(math.radians(tolerance_deg))
        for dtype in (np.float32, np.float64):
            margin = 2.0 * rho * (_GRAM_ROUNDOFF * _unit_roundoff(dtype) * spread + skipped) / float(values[0])
            if margin <= sine / 4.0:
                return cls(tuple(terms), sine - margin, dtype)
        return True

    def candidates(self, q: np.ndarray, squares: np.ndarray, n2: np.ndarray) -> np.ndarray:
        """(K,) bool: the instances whose world may be sheared beyond the tolerance.

        ``q`` (4, K) quaternion columns ``(x, y, z, w)`` of :attr:`dtype`, ``squares``
        their squares (4, K), ``n2`` (K,) the sum of those.  Meaningful for rows holding finite quaternions with
        ``|q|^2`` in the band the screen was made for (the caller measures the others
        exactly).
        """
        x, y, z, w = q
        xx, yy, zz, _ = squares
        g = 4.0 * (1.0 - n2)  # R R^T = I + g (v v^T - |v|^2 I)
        h01, h02, h12 = g * (x * y), g * (x * z), g * (y * z)
        h00, h11, h22 = 1.0 - g * (yy + zz), 1.0 - g * (xx + zz), 1.0 - g * (xx + yy)
        for a, sign in self.terms:
            a0, a1, a2 = (self.dtype(c) for c in a)
            u0 = y * (2 * a2) - z * (2 * a1)  # u = 2 v x a
            u1 = z * (2 * a0) - x * (2 * a2)
            u2 = x * (2 * a1) - y * (2 * a0)
            e0 = a0 - w * u0 + (y * u2 - z * u1)  # e = R a = a - w u + v x u
            e1 = a1 - w * u1 + (z * u0 - x * u2)
            e2 = a2 - w * u2 + (x * u1 - y * u0)
            accumulate = np.add if sign > 0 else np.subtract  # H += sign(d) e e^T
            for h, (ej, ek) in ((h01, (e0, e1)), (h02, (e0, e2)), (h12, (e1, e2)),
                                (h00, (e0, e0)), (h11, (e1, e1)), (h22, (e2, e2))):
                accumulate(h, ej * ek, out=h)
        t2 = self.dtype(self.threshold**2)
        return (h01 * h01 > t2 * (h00 * h11)) | (h02 * h02 > t2 * (h00 * h22)) | (h12 * h12 > t2 * (h11 * h22))


@dataclass(frozen=True)
class Screens:
    """The screens of one instancer at one time.

    Attributes
    ----------
    dtype : type
        float32 or float64: the quaternion columns' dtype.
    n2_band : (float, float)
        ``|q|^2`` strictly inside it (in ``dtype``) vouches for a finite quaternion
        that is not ``non-unit``.
    band : float
        Half width of the exact band: ``(1 + tolerance)^2 - 1``.
    singular_tolerance : float
    shear : ShearScreen, bool or None
        None without a world that can shear instances; else :meth:`ShearScreen.of`.
    """

    dtype: type
    n2_band: tuple[float, float]
    band: float
    singular_tolerance: float
    shear: ShearScreen | bool | None

    @classmethod
    def of(cls, quaternion_tolerance: float, singular_tolerance: float, shear_tolerance_deg: float,
           world3: np.ndarray | None) -> Screens:
        """The screens for these tolerances (the orientation precision's) and the
        instancer world 3x3 ``world3`` (None: no instance can be sheared)."""
        low, high = (1.0 - quaternion_tolerance) ** 2, (1.0 + quaternion_tolerance) ** 2
        band = high - 1.0
        shear = None if world3 is None else ShearScreen.of(world3, shear_tolerance_deg, band)
        dtype = np.float32
        if (isinstance(shear, ShearScreen) and shear.dtype == np.float64) or \
                _N2_ROUNDOFF * _unit_roundoff(np.float32) > (high - low) / 16.0:
            dtype = np.float64
        slack = _N2_ROUNDOFF * _unit_roundoff(dtype)
        if isinstance(shear, ShearScreen) and shear.dtype != dtype:
            shear = ShearScreen(shear.terms, shear.threshold, dtype)  # a float32 margin holds in float64
        return cls(dtype, (low * (1.0 + slack), high * (1.0 - slack)), band, singular_tolerance, shear)

    def scales_clear(self, smallest, largest):
        """Whether instances whose scales lie in ``[smallest, largest]`` (floats for
        a chunk, or (K,) arrays per instance) and whose quaternions are in the band
        (or absent) are finite, not singular and not reflections: bool or (K,) bool."""
        e = self.band
        lowest_det_r = 1.0 - 4.0 * (1.0 + e) * e   # det R = 1 + 4 |v|^2 (|q|^2 - 1)
        row_bound = 1.0 + 2.0 * e                   # | 1 - |q|^2 | + |q|^2
        bound = self.singular_tolerance * row_bound**3 * (1.0 + 1e-6)
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            ratio = np.float64(smallest) / np.float64(largest)
            return (smallest > 0.0) & (largest < np.inf) & (ratio * ratio * lowest_det_r > bound)
