"""Solve the free op values of an op stack shape for a batch of local matrices:
:func:`solve_stack`.

One stack *shape* (op types, suffixes, ``!invert!`` flags, which ops are free) is
solved for M rows at once, each row with its own fixed-op matrices, current op
values and requested local matrix, in batched numpy over ``(M, 4, 4)``.
:func:`usd_xform.edits.author_local` solves one prim as a batch of one; the batched
writer (:mod:`usd_xform.edits.batch`) solves every prim of a shape together.  A row
the shape cannot hold is marked failed with the reason (and the free ops whose
absence is the reason), and the solve goes on for the other rows.

How a stack is solved (see :mod:`usd_xform.edits.author` for the forms):

* a free ``transform`` op takes ``inv(after) @ local @ inv(before)``;
* otherwise the linear part is split into the free rotation and scale around the
  fixed ops (``X = S @ B @ R`` with ``B`` the fixed ops between them), the scale's
  sign pattern chosen closest to the current rotation, and the free translate takes
  what the other ops leave of the translation.

Conventions: row vectors, xformOpOrder ``[A, B, C]`` evaluates to ``C @ B @ A``;
angles in degrees; quaternions ``(w, x, y, z)``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from usd_xform.xmath import (
    cancelled_inverse_pairs,
    euler_from_matrix,
    matrix_metrics,
    op_matrix,
    quaternion_from_matrix,
)

__all__ = ["EXACT_TOLERANCE", "Solution", "solve_stack"]

#: Relative tolerance for "exactly representable": the solved stack must evaluate to
#: the requested matrix within ``EXACT_TOLERANCE * max(1, max|local|)``.
EXACT_TOLERANCE = 1e-9

ROTATE_ABC = frozenset({"rotateXYZ", "rotateXZY", "rotateYXZ", "rotateYZX", "rotateZXY", "rotateZYX"})
ROTATE_AXIS = {"rotateX": 0, "rotateY": 1, "rotateZ": 2}
#: Op types whose value the solver can choose (when unsuffixed and named once).
FREE_TYPES = frozenset({"translate", "scale", "orient", "transform"} | ROTATE_ABC | set(ROTATE_AXIS))

_EYE3 = np.eye(3)
_EYE3.setflags(write=False)
_EYE4 = np.eye(4)
_EYE4.setflags(write=False)
_AFFINE_COLUMN = np.array([0.0, 0.0, 0.0, 1.0])
#: The eight sign patterns of a 3-vector, (8, 3).
_SIGN_PATTERNS = np.array(np.meshgrid([1, -1], [1, -1], [1, -1], indexing="ij")).reshape(3, -1).T.astype(np.float64)


def _patterns_of_parity(parity: float) -> tuple[np.ndarray, np.ndarray]:
    """The four sign patterns whose product is ``parity`` (4, 3), and each one's rank
    among them when the rotations tie: fewer negative components first, then the
    patterns as tuples in ascending order."""
    patterns = _SIGN_PATTERNS[np.prod(_SIGN_PATTERNS, axis=1) == parity]
    order = sorted(range(4), key=lambda k: (int(np.sum(patterns[k] < 0)), tuple(patterns[k].tolist())))
    rank = np.empty(4, dtype=np.int64)
    rank[order] = np.arange(4)
    return patterns, rank


#: ``[False]``: the patterns of a negative product, ``[True]``: of a positive one.
_PARITY_PATTERNS = {parity > 0: _patterns_of_parity(parity) for parity in (-1.0, 1.0)}


class Unrepresentable(Exception):
    """The form cannot hold the matrix; ``str()`` says why, ``missing`` names the free
    ops (``translate``, ``rotate``, ``scale``) whose absence is the reason."""

    def __init__(self, message: str, missing: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.missing = missing


@dataclass
class Solution:
    """The solved values of a batch.

    Attributes
    ----------
    values : dict
        Free op index -> values, shape (M, *value shape) (rows that failed hold
        meaningless numbers).
    failed : ndarray of bool, shape (M,)
    reasons : dict
        Failed row -> :class:`Unrepresentable` (the first reason found for it).
    """

    values: dict[int, np.ndarray]
    failed: np.ndarray
    reasons: dict[int, Unrepresentable] = field(default_factory=dict)

    def fail(self, rows: np.ndarray, why: str | Callable[[np.ndarray], list[Unrepresentable]],
             missing: tuple[str, ...] = ()) -> None:
        """Mark ``rows`` (bool (M,)) failed, unless they already are; ``why`` is the
        message, or a function of the newly failed rows (int (K,)) giving their
        exceptions (computed for all of them at once)."""
        new = np.asarray(rows, dtype=bool) & ~self.failed
        indices = np.flatnonzero(new)
        if not len(indices):
            return
        reasons = why(indices) if callable(why) else [Unrepresentable(why, missing) for _ in range(len(indices))]
        self.reasons.update(zip(indices.tolist(), reasons))
        self.failed |= new

    def raise_for(self, row: int) -> None:
        """Raise the reason of ``row`` if it failed."""
        if self.failed[row]:
            raise self.reasons[row]


def _max_abs(A: np.ndarray) -> np.ndarray:
    """Largest absolute element of each matrix, (M, ...) -> (M,)."""
    return np.abs(A.reshape(len(A), -1)).max(axis=1, initial=0.0)


def _tolerance(A: np.ndarray) -> np.ndarray:
    """Per row, ``EXACT_TOLERANCE * max(1, max|A|)``, shape (M,)."""
    return EXACT_TOLERANCE * np.maximum(1.0, _max_abs(A))


def _singular(A: np.ndarray) -> np.ndarray:
    """Per row, whether ``A`` (M, 3, 3) is singular relative to its size."""
    return np.abs(np.linalg.det(A)) <= 1e-12 * np.maximum(1.0, _max_abs(A)) ** 3


def _inv(A: np.ndarray, solution: Solution, why: str) -> np.ndarray:
    """Inverses of ``A`` (M, n, n); exactly singular rows fail with ``why`` (their
    inverse is taken of the identity)."""
    bad = np.linalg.det(A) == 0
    if np.any(bad):
        solution.fail(bad, why)
        A = np.where(bad[:, None, None], np.eye(A.shape[-1]), A)
    return np.linalg.inv(A)


def _compose(matrices: Sequence[np.ndarray]) -> np.ndarray | None:
    """``matrices`` (outermost first, each (M, n, n)) composed: last @ ... @ first;
    None for none."""
    if not matrices:
        return None
    result = matrices[0]
    for matrix in matrices[1:]:
        result = matrix @ result
    return result


def _or_eye(A: np.ndarray | None, size: int, m: int) -> np.ndarray:
    return np.broadcast_to(np.eye(size), (m, size, size)) if A is None else A


def solve_stack(stack: Sequence, matrices: np.ndarray, currents: Sequence[np.ndarray | None],
                local: np.ndarray) -> Solution:
    """Values of the free ops of one stack shape that make it evaluate to ``local``.

    Parameters
    ----------
    stack : sequence of op
        Objects with ``token``, ``op_type``, ``inverse`` and ``free`` (outermost first).
    matrices : ndarray, shape (M, n, 4, 4)
        Each op's matrix per row (fixed ops: their value; free ops: their current
        value, identity without one).
    currents : sequence of (ndarray or None), length n
        Each op's current value per row, shape (M, *value shape), or None when the
        op has no value (a continuity reference for the solve).
    local : ndarray, shape (M, 4, 4)
        The requested local matrices (affine).

    Returns
    -------
    Solution
    """
    with np.errstate(all="ignore"):  # failed rows may hold inf / NaN; they are marked
        return _solve(stack, np.asarray(matrices, dtype=np.float64), currents, np.asarray(local, dtype=np.float64))


def _solve(stack, matrices, currents, local) -> Solution:
    m = len(local)
    solution = Solution({}, np.zeros(m, dtype=bool))
    skipped = cancelled_inverse_pairs([op.token for op in stack])
    live = [i for i in range(len(stack)) if not skipped[i]]
    for i in live:
        if not stack[i].free:
            solution.fail(np.any(matrices[:, i, :, 3] != _AFFINE_COLUMN, axis=-1), f"the op {stack[i].token} is projective")
    free = [i for i in live if stack[i].free]
    transforms = [i for i in free if stack[i].op_type == "transform"]
    if transforms:
        _solve_sandwich(stack, matrices, live, transforms[0], local, solution)
        return solution
    translate = [i for i in free if stack[i].op_type == "translate"]
    scale = [i for i in free if stack[i].op_type == "scale"]
    rotate = [i for i in free if stack[i].op_type not in ("translate", "scale")]
    if len(rotate) > 1 and (any(stack[i].op_type not in ROTATE_AXIS for i in rotate)
                            or rotate != list(range(rotate[0], rotate[-1] + 1))
                            or any(skipped[rotate[0]:rotate[-1] + 1])):
        solution.fail(np.ones(m, dtype=bool), "the stack's rotate ops are not one rotation the solver knows "
                                              f"({', '.join(stack[i].token for i in rotate)})")
        return solution

    matrices = matrices.copy()
    R, S = _solve_linear(local[:, :3, :3], matrices, live, rotate, scale[0] if scale else None, stack, currents, solution)
    values = solution.values
    if rotate:
        for i, value in _rotation_values(stack, rotate, R, currents, solution).items():
            values[i] = value
            matrices[:, i] = op_matrix(stack[i].op_type, value, inverse=stack[i].inverse)
    if scale:
        i = scale[0]
        s = np.diagonal(S, axis1=-2, axis2=-1)
        values[i] = 1.0 / s if stack[i].inverse else s.copy()
        matrices[:, i] = op_matrix("scale", values[i], inverse=stack[i].inverse)
    if translate:
        i = translate[0]
        before = _compose([matrices[:, j] for j in live if j < i])
        after = _compose([matrices[:, j] for j in live if j > i])
        needed = local if after is None else _inv(after, solution, "the stack's fixed ops are singular") @ local
        if before is not None:
            needed = needed @ _inv(before, solution, "the stack's fixed ops are singular")
        values[i] = -needed[:, 3, :3] if stack[i].inverse else needed[:, 3, :3].copy()
        matrices[:, i] = op_matrix("translate", values[i], inverse=stack[i].inverse)
    result = _or_eye(_compose([matrices[:, i] for i in live]), 4, m)
    tolerance = _tolerance(local)
    error = _max_abs(result - local)
    if not translate:
        moved = np.abs(result[:, 3, :3] - local[:, 3, :3]).max(axis=-1) > tolerance
        solution.fail((error > tolerance) & moved, "the stack has no translate op for the translation", ("translate",))
    solution.fail(error > tolerance, lambda rows: [
        Unrepresentable(f"the stack cannot reach the matrix (residual {e:.3g})") for e in error[rows].tolist()])
    return solution


def _solve_sandwich(stack, matrices, live, i, local, solution: Solution) -> None:
    """A free transform op between fixed ops: it takes ``inv(after) @ local @ inv(before)``."""
    m = len(local)
    before = _or_eye(_compose([matrices[:, j] for j in live if j < i]), 4, m)
    after = _or_eye(_compose([matrices[:, j] for j in live if j > i]), 4, m)
    solution.fail(_singular(before[:, :3, :3]) | _singular(after[:, :3, :3]),
                  "the fixed ops around the transform op are singular")
    why = "the fixed ops around the transform op are singular"
    needed = _inv(after, solution, why) @ local @ _inv(before, solution, why)
    if stack[i].inverse:
        solution.fail(_singular(needed[:, :3, :3]), "an inverted transform op cannot hold a singular matrix")
        needed = _inv(needed, solution, "an inverted transform op cannot hold a singular matrix")
    # every matrix in the product is affine (the projective fixed ops have failed): the
    # inverses' round-off in the last column is not authored
    needed[:, :, 3] = _AFFINE_COLUMN
    solution.values[i] = needed


def _solve_linear(L, matrices, live, rotate, scale, stack, currents, solution) -> tuple[np.ndarray, np.ndarray]:
    """Rotations ``R`` and diagonal scales ``S`` (each (M, 3, 3)) such that the stack's
    linear part, with the free rotation and scale set to them, equals ``L`` (M, 3, 3)."""
    m = len(L)
    solution.fail(_singular(L), "the matrix is singular")
    free = {i for i in live if stack[i].free}
    linear = {i: matrices[:, i, :3, :3] for i in live if i not in free}

    def fixed_product(indices):
        return _compose([linear[i] for i in indices if i in linear])

    pivots = ([rotate[0], rotate[-1]] if rotate else []) + ([scale] if scale is not None else [])
    lo, hi = (min(pivots), max(pivots)) if pivots else (len(stack), len(stack))
    outer = fixed_product([i for i in live if i < lo])
    inner = fixed_product([i for i in live if i > hi])
    for part in (outer, inner):
        if part is not None:
            solution.fail(_singular(part), "the stack's fixed ops are singular")
    why = "the stack's fixed ops are singular"
    X = L if inner is None else _inv(inner, solution, why) @ L
    if outer is not None:
        X = X @ _inv(outer, solution, why)
    tolerance = _tolerance(L)
    eye = _or_eye(None, 3, m)
    current_R = _or_eye(_compose([matrices[:, i, :3, :3] for i in rotate]), 3, m)
    if not rotate and scale is None:

        def missing(rows: np.ndarray) -> list[Unrepresentable]:
            rotation, diagonal = _is_rotation(X[rows]).tolist(), _is_diagonal(X[rows], tolerance[rows]).tolist()
            return _missing(X[rows], [("rotate",) if r else ("scale",) if d else ("rotate", "scale")
                                      for r, d in zip(rotation, diagonal)])

        solution.fail(_max_abs(X - eye) > tolerance, missing)
        return eye, eye
    if not rotate:
        solution.fail(~_is_diagonal(X, tolerance), lambda rows: _missing(X[rows], [("rotate",)] * len(rows)))
        return eye, X * eye
    if scale is None:
        solution.fail(~_is_rotation(X), lambda rows: _missing(X[rows], [("scale",)] * len(rows)))
        return X, eye
    scale_inner = scale > rotate[-1]
    between = fixed_product([i for i in live if min(scale, rotate[0]) < i < max(scale, rotate[-1])
                             and not (rotate[0] <= i <= rotate[-1])])
    # X = S @ B @ R (scale more local) or X = R @ B @ S; the transpose turns the second
    # into the first.
    if not scale_inner:
        X, current_R = np.swapaxes(X, -1, -2), np.swapaxes(current_R, -1, -2)
        between = None if between is None else np.swapaxes(between, -1, -2)
    current_s = currents[scale]
    if current_s is not None and stack[scale].inverse:
        current_s = 1.0 / np.where(current_s == 0, 1.0, current_s)
    R, s = _scale_rotation(X, between, current_R, current_s, solution)
    return (R if scale_inner else np.swapaxes(R, -1, -2)), s[:, :, None] * _EYE3


def _scale_rotation(X, B, current_R, current_s, solution: Solution) -> tuple[np.ndarray, np.ndarray]:
    """Solve ``X = diag(s) @ B @ R`` (each (M, 3, 3)) for proper rotations ``R`` and
    scales ``s`` (M, 3) (``B=None``: the identity, no fixed op between the scale and
    the rotation).

    ``|s|`` follows from ``X X^T = S B B^T S``; of the sign patterns that give
    ``det(R) = +1``, the one whose rotation is closest to ``current_R`` wins (ties: the
    pattern of ``current_s``, then fewer negative components, then earlier axes).
    """
    m = len(X)
    rows = np.einsum("mij,mij->mi", X, X)
    if B is None:
        magnitude = np.sqrt(rows)
        parity = np.sign(np.linalg.det(X))
    else:
        magnitude = np.sqrt(rows / np.einsum("mij,mij->mi", B, B))
        parity = np.sign(np.linalg.det(X) * np.linalg.det(B))
    shear = lambda rows: [Unrepresentable(m) for m in _rotation_or_shear(X[rows], "the matrix needs shear")]  # noqa: E731
    solution.fail(~((parity > 0) | (parity < 0)), shear)
    positive = (parity > 0)[:, None, None]
    patterns = np.where(positive, _PARITY_PATTERNS[True][0], _PARITY_PATTERNS[False][0])  # (M, 4, 3)
    rank = np.where(positive[:, :, 0], _PARITY_PATTERNS[True][1], _PARITY_PATTERNS[False][1])  # (M, 4)
    scales = magnitude[:, None, :] * patterns
    R = X[:, None] / scales[:, :, :, None]  # (M, 4, 3, 3)
    if B is not None:
        R = _inv(B, solution, "the stack's fixed ops are singular")[:, None] @ R
    error = np.abs(R @ np.swapaxes(R, -1, -2) - _EYE3).max(axis=(-2, -1))
    valid = (error <= EXACT_TOLERANCE) & (np.linalg.det(R) > 0)
    solution.fail(~np.any(valid, axis=1), shear)
    if current_s is not None:
        other = np.any(patterns != np.sign(current_s)[:, None, :], axis=-1)
    else:
        other = np.ones((m, 4), dtype=bool)
    distance = np.round(np.sum((R - current_R[:, None]) ** 2, axis=(-2, -1)), 9)
    distance = np.where(valid, distance, np.inf)
    best = np.lexsort((rank, other, distance), axis=-1)[:, 0]
    rows_ = np.arange(m)
    return R[rows_, best], scales[rows_, best]


def _is_rotation(R: np.ndarray) -> np.ndarray:
    """Per row of (M, 3, 3): orthonormal within :data:`EXACT_TOLERANCE`, determinant > 0."""
    return (np.abs(R @ np.swapaxes(R, -1, -2) - _EYE3).max(axis=(-2, -1)) <= EXACT_TOLERANCE) & (np.linalg.det(R) > 0)


def _is_diagonal(X: np.ndarray, tolerance: np.ndarray) -> np.ndarray:
    return np.abs(X - X * _EYE3).max(axis=(-2, -1)) <= tolerance


def _rotation_or_shear(X: np.ndarray, otherwise: str) -> list[str]:
    """For each 3x3 of ``X`` (K, 3, 3): the shear message when it has shear, else ``otherwise``."""
    M = np.broadcast_to(np.eye(4), (len(X), 4, 4)).copy()
    M[:, :3, :3] = X
    return [f"the new local needs shear ({shear:.4g} degrees between basis rows), which the stack cannot hold"
            if shear > 1e-7 else otherwise for shear in matrix_metrics(M).shear_angle.tolist()]


def _missing(X: np.ndarray, missing: list[tuple[str, ...]]) -> list[Unrepresentable]:
    """Why each 3x3 part of ``X`` (K, 3, 3) cannot be held: shear, or its ``missing``
    free ops (one tuple per part)."""
    return [Unrepresentable(shear) if shear else
            Unrepresentable(f"the stack has no {' or '.join(names)} op for the matrix", names)
            for shear, names in zip(_rotation_or_shear(X, ""), missing)]


def _rotation_values(stack, rotate: list[int], R: np.ndarray, currents, solution: Solution) -> dict[int, np.ndarray]:
    """Op values (per row) of the rotate ops ``rotate`` (adjacent, outermost first)
    whose product is ``R`` (M, 3, 3)."""
    first = stack[rotate[0]]
    reference = currents[rotate[0]]
    if first.op_type in ROTATE_ABC or first.op_type == "orient":
        effective = np.swapaxes(R, -1, -2) if first.inverse else R
        if first.op_type == "orient":
            q = quaternion_from_matrix(effective)
            if reference is not None:
                q = np.where((np.einsum("mi,mi->m", q, reference) < 0)[:, None], -q, q)
            return {rotate[0]: q}
        return {rotate[0]: euler_from_matrix(effective, first.op_type[len("rotate"):], reference=reference)}
    # Single-axis rotates: ops listed g0..gk (outermost first) evaluate to Rk @ ... @ R0.
    axes = [ROTATE_AXIS[stack[i].op_type] for i in reversed(rotate)]
    angles = _axis_angles(R, axes)  # (M, k): effective angle per axis, multiplication order
    values = {}
    for i, angle in zip(reversed(rotate), angles.T):
        value = -angle if stack[i].inverse else angle
        if currents[i] is not None:
            value = value + 360.0 * np.round((currents[i] - value) / 360.0)
        values[i] = value
    check = _compose([op_matrix(stack[i].op_type, values[i], stack[i].inverse)[:, :3, :3] for i in rotate])
    names = "".join("XYZ"[a] for a in axes)
    solution.fail(_max_abs(check - R) > EXACT_TOLERANCE,
                  f"the rotation is not a rotation about {names} only "
                  f"(rotate ops {', '.join(stack[i].token for i in rotate)})")
    return values


def _axis_angles(R: np.ndarray, axes: list[int]) -> np.ndarray:
    """Angles (degrees, (M, len(axes))) about ``axes`` (multiplication order) whose
    product is closest to ``R`` (M, 3, 3)."""
    if len(axes) == 1:
        a = axes[0]
        j, k = (a + 1) % 3, (a + 2) % 3
        return np.degrees(np.arctan2(R[:, j, k], R[:, j, j]))[:, None]
    missing = [a for a in range(3) if a not in axes]
    order = "".join("XYZ"[a] for a in axes + missing)
    euler = euler_from_matrix(R, order)
    if missing:
        other = euler.copy()
        i, j, k = axes + missing
        other[:, i] += 180.0
        other[:, j] = 180.0 - euler[:, j]
        other[:, k] += 180.0

        def off(e):
            return np.abs((e[:, k] + 180.0) % 360.0 - 180.0)

        euler = np.where((off(other) < off(euler))[:, None], other, euler)
    return euler[:, axes]
