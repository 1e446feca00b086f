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
``|det L| = |det S| det R >= (smin / smax)^2 * largest^3 * (1 - 4 (1 + e) e)`` with
``e`` the band's half width, ``det R = 1 + 4 |v|^2 (|q|^2 - 1)`` for usd-core's
unnormalized matrix (:mod:`usd_xform.check.instances` states it): no zero or
negative scale, no singular instance (:meth:`Screens.scales_clear`).

World shear (:class:`ShearScreen`): instance ``i``'s world basis rows are
``s_j r_j W`` (``r_j`` the rows of its rotation matrix ``R``, ``W`` the instancer's
world 3x3); the angles between them do not depend on ``s`` and are those of the
Gram matrix ``H = R G R^T`` with ``G = W W^T``.  Writing ``G = l1 (I + d0 a0 a0^T
+ d2 a2 a2^T)`` from its eigenvalues ``l0 <= l1 <= l2`` (eigenvectors ``a_m``,
``d_m = l_m / l1 - 1``) and, for usd-core's matrix of ``q = (v, w)`` as authored
(``R = I - 2w[v]x + 2[v]x^2``, not normalized), ``R R^T = I + g (v v^T - |v|^2 I)``
with ``g = 4 (1 - |q|^2)``::

    H / l1 = R R^T + sign(d0) e0 e0^T + sign(d2) e2 e2^T,   e_m = R (sqrt|d_m| a_m)

exactly, for any ``q``; ``R a`` is the sum of ``R``'s columns weighted by ``a``
(one column when the world is scaled along its own axes).  Per chunk first
(:meth:`ShearScreen.clears`): off the diagonal ``|g v_j v_k| <= 2 | 1 - |q|^2 |
|q|^2`` and ``H_jj >= (l0 / l1) (1 - 2 | 1 - |q|^2 |)^2``, so the largest ``|sum
sign(d) e_j e_k|`` over the chunk decides for all of it (~15 elementwise operations
per instance for one stretch axis).  Where it does not (:meth:`ShearScreen.candidates`,
~40 operations, ~70 for three distinct scales), an instance is a candidate when
``H_jk^2 > t^2 H_jj H_kk`` for a pair of rows, ``t = sin(tolerance) - margin``; the
margin bounds the screen dtype's rounding: ``2 rho (64 u (1 + |d0| + d2) + left-out
|d|) / (l0 / l1)``, ``u`` the unit roundoff, ``rho = ((1 + 2 e) / (1 - 2 e))^2``
(about ``256 u`` times the condition number of ``G``).  Float32 is used where that
margin is below a quarter of ``sin(tolerance)`` (half orientations at their 0.448
deg tolerance, under worlds scaled up to ~100:1 per axis), float64 otherwise (float
orientations at the default 1e-3 deg).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Screens", "ShearScreen", "Workspace", "quaternion_columns"]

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
#: Unit roundoff of each screen dtype.
_UNIT_ROUNDOFF = {np.float32: 2.0**-24, np.float64: 2.0**-53}


class Workspace:
    """Arrays reused by every chunk of a scan.  Fresh chunk-sized arrays per chunk
    would be mapped and faulted in anew (measured with 32k-instance chunks: ten times
    the page faults of reading the arrays, and as much time as the screens)."""

    def __init__(self) -> None:
        self._arrays: dict[tuple, np.ndarray] = {}

    def get(self, name: str, shape: tuple[int, ...], dtype: type) -> np.ndarray:
        """An uninitialized array of ``shape`` and ``dtype``, the same memory on every
        call with that ``name`` (grown when a larger one is asked for)."""
        key = (name, shape[:-1], dtype)
        array = self._arrays.get(key)
        if array is None or array.shape[-1] < shape[-1]:
            array = self._arrays[key] = np.empty(shape, dtype=dtype)
        return array[..., :shape[-1]]


def quaternion_columns(q: np.ndarray, dtype: type, work: Workspace | None = None) -> np.ndarray:
    """The columns of quaternions ``q`` (K, 4) float16 or float32, rows ``(x, y, z,
    w)``, as a (4, K) array of ``dtype`` (float32 or float64; float64 values stay
    float64) whose rows are contiguous.

    Half values convert exactly (zeros and subnormals included) by moving their bits:
    the int16 sign-extended and shifted left 13 puts sign, exponent and significand
    in float32's places, ``* 2**112`` rebases the exponent.  Half Inf and NaN come out
    as finite values of magnitude 65536 or more (so they fail every unit screen and
    reach the exact tests, which read the original array).  ``work``: where to put
    them.
    """
    def empty(dtype: type) -> np.ndarray:
        shape = (4, len(q))
        return np.empty(shape, dtype=dtype) if work is None else work.get("quaternions", shape, dtype)

    if q.dtype == np.float16:
        columns = empty(np.float32)
        bits = columns.view(np.int32)
        bits[...] = q.view(np.int16).T  # sign-extended
        np.left_shift(bits, 13, out=bits)
        np.bitwise_and(bits, _HALF_BITS_IN_FLOAT, out=bits)
        np.multiply(columns, _HALF_EXPONENT_REBASE, out=columns)
        if dtype == np.float32:
            return columns
        wide = empty(dtype)
        wide[...] = columns
        return wide
    columns = empty(np.result_type(dtype, q.dtype).type)  # float64 stays float64
    columns[...] = q.T
    return columns


def _rotated(q: np.ndarray, squares: np.ndarray, a: np.ndarray) -> tuple[list[np.ndarray], float]:
    """``R a`` for usd-core's matrix ``R`` of each quaternion column of ``q`` (4, K)
    ``(x, y, z, w)`` as authored (``squares`` = ``q * q``), ``a`` (3,): the sum of
    ``R``'s columns weighted by ``a``, only the columns with a nonzero weight computed
    (a world scaled along its own axes needs one or two).  Returns three (K,) arrays
    and a factor: ``R a = factor * arrays``."""
    x, y, z, w = q
    xx, yy, zz, _ = squares
    half = q.dtype.type(0.5)
    weights = [(m, weight) for m, weight in enumerate(a.tolist()) if weight != 0.0]
    total: list[np.ndarray] | None = None
    for m, weight in weights:
        if m == 0:    # column 0 / 2: (1/2 - (yy + zz), xy - wz, xz + wy)
            column = [half - (yy + zz), x * y - w * z, x * z + w * y]
        elif m == 1:  # column 1 / 2: (xy + wz, 1/2 - (xx + zz), yz - wx)
            column = [x * y + w * z, half - (xx + zz), y * z - w * x]
        else:         # column 2 / 2: (xz - wy, yz + wx, 1/2 - (xx + yy))
            column = [x * z - w * y, y * z + w * x, half - (xx + yy)]
        if len(weights) == 1:
            return column, 2.0 * weight
        scaled = [c * q.dtype.type(weight) for c in column]
        total = scaled if total is None else [t + c for t, c in zip(total, scaled)]
    return total, 2.0


@dataclass(frozen=True)
class ShearScreen:
    """Which instances under one instancer world 3x3 may have a sheared world matrix.

    Attributes
    ----------
    terms : tuple of (ndarray (3,), float)
        ``(sqrt|d_m| a_m, sign(d_m))`` for the eigen-directions that count.
    sine : float
        ``sin(tolerance)``.
    lowest : float
        ``l0 / l1``: ``H_jj >= lowest * sigma_min(R)^2``.
    rounding : float
        Bound on the screen dtype's rounding (and the left-out ``d``) in an entry of
        ``H / l1``, per unit of ``((1 + 2 e) / (1 - 2 e))^2``.
    threshold : float
        ``t``: a pair of rows whose ``|cos|`` exceeds it makes a candidate.
    dtype : type
        float32 or float64: the dtype of the columns :meth:`clears` and
        :meth:`candidates` take.
    """

    terms: tuple[tuple[np.ndarray, float], ...]
    sine: float
    lowest: float
    rounding: float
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
        if not np.isfinite(gram).all() or 2.0 * band >= 1.0:
            return True
        low, mid, _ = np.linalg.eigvalsh(gram)
        if not low > 0.0:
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
        lowest = float(values[0])
        for dtype in (np.float32, np.float64):
            rounding = _GRAM_ROUNDOFF * _UNIT_ROUNDOFF[dtype] * spread + skipped
            margin = 2.0 * rho * rounding / lowest
            if margin <= sine / 4.0:
                return cls(tuple(terms), sine, lowest, rounding, sine - margin, dtype)
        return True

    def in_dtype(self, dtype: type) -> ShearScreen:
        """The same screen on columns of ``dtype`` (its margins hold in a wider one)."""
        return ShearScreen(self.terms, self.sine, self.lowest, self.rounding, self.threshold, dtype)

    def clears(self, q: np.ndarray, squares: np.ndarray, n2_range: tuple[float, float],
               work: Workspace | None = None) -> bool:
        """Whether no instance of a chunk can have a sheared world: the cheap test,
        one bound for the chunk.

        ``q`` (4, K), ``squares`` as for :meth:`candidates`, every ``|q|^2`` in
        ``n2_range`` (float64 bounds); ``work`` holds the temporaries.  Off the diagonal, ``H / l1 = g v v^T +
        sum sign(d) e e^T`` with ``|g v_j v_k| <= 2 | 1 - |q|^2 | |q|^2``, and
        ``H_jj >= lowest (1 - 2 | 1 - |q|^2 |)^2``: the chunk is clear when the
        largest ``|sum sign(d) e_j e_k|`` leaves room for those bounds.
        """
        low, high = n2_range
        off = max(1.0 - low, high - 1.0)
        if not 2.0 * off < 1.0:
            return False
        largest = 0.0
        if self.terms:
            shape = (len(self.terms), 3, q.shape[1])
            pairs = np.empty(shape, dtype=self.dtype) if work is None else work.get("pairs", shape, self.dtype)
            scale = []
            for t, (a, sign) in enumerate(self.terms):
                e, factor = _rotated(q, squares, a)
                for p, (j, k) in enumerate(((0, 1), (0, 2), (1, 2))):
                    np.multiply(e[j], e[k], out=pairs[t, p])
                scale.append(self.dtype(sign * factor * factor))
            if len(self.terms) == 1:  # sum sign(d) e_j e_k = scale * pairs
                largest = abs(float(scale[0])) * max(float(pairs.max()), -float(pairs.min()))
            else:
                both = pairs[0] * scale[0] + pairs[1] * scale[1]
                largest = max(float(both.max()), -float(both.min()))
        rho = ((1.0 + 2.0 * off) / (1.0 - 2.0 * off)) ** 2
        room = self.sine * self.lowest * (1.0 - 2.0 * off) ** 2
        return largest + 2.0 * off * high + 2.0 * rho * self.rounding < room

    def candidates(self, q: np.ndarray, squares: np.ndarray, n2: np.ndarray) -> np.ndarray:
        """(K,) bool: the instances whose world may be sheared beyond the tolerance.

        ``q`` (4, K) quaternion columns ``(x, y, z, w)`` of :attr:`dtype`, ``squares``
        their squares (4, K), ``n2`` (K,) the sum of those.  Meaningful for rows
        holding finite quaternions with ``|q|^2`` in the band the screen was made for
        (the caller measures the others exactly).
        """
        x, y, z, _ = q
        xx, yy, zz, _ = squares
        g = 4.0 * (1.0 - n2)  # R R^T = I + g (v v^T - |v|^2 I)
        h01, h02, h12 = g * (x * y), g * (x * z), g * (y * z)
        h00, h11, h22 = 1.0 - g * (yy + zz), 1.0 - g * (xx + zz), 1.0 - g * (xx + yy)
        for a, sign in self.terms:
            e, factor = _rotated(q, squares, a)
            e0, e1, e2 = (c * self.dtype(factor) for c in e)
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
                _N2_ROUNDOFF * _UNIT_ROUNDOFF[np.float32] > (high - low) / 16.0:
            dtype = np.float64
        slack = _N2_ROUNDOFF * _UNIT_ROUNDOFF[dtype]
        if isinstance(shear, ShearScreen) and shear.dtype != dtype:
            shear = shear.in_dtype(dtype)
        return cls(dtype, (low * (1.0 + slack), high * (1.0 - slack)), band, singular_tolerance, shear)

    def n2_bounds(self, smallest: float, largest: float) -> tuple[float, float]:
        """Bounds on the exact ``|q|^2`` of instances whose ``|q|^2`` in ``dtype`` lies
        in ``[smallest, largest]``."""
        slack = _N2_ROUNDOFF * _UNIT_ROUNDOFF[self.dtype]
        return smallest * (1.0 - slack), largest * (1.0 + slack)

    def scales_clear(self, smallest, largest):
        """Whether instances whose scales lie in ``[smallest, largest]`` (floats for
        a chunk, or (K,) arrays per instance) and whose quaternions are in the band
        (or absent) are finite, not singular and not reflections: bool or (K,) bool."""
        e = self.band
        lowest_det_r = 1.0 - 4.0 * (1.0 + e) * e   # det R = 1 + 4 |v|^2 (|q|^2 - 1)
        row_bound = 1.0 + 2.0 * e                   # | 1 - |q|^2 | + |q|^2
        bound = self.singular_tolerance * row_bound**3 * (1.0 + 1e-6)
        if isinstance(smallest, float):
            return 0.0 < smallest and largest < math.inf and (smallest / largest) ** 2 * lowest_det_r > bound
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            ratio = smallest.astype(np.float64) / largest
            return (smallest > 0.0) & (largest < np.inf) & (ratio * ratio * lowest_det_r > bound)
