"""The matrices of USD xformOps, and their composition, exactly as usd-core evaluates them.

``op_matrix`` mirrors ``UsdGeomXformOp::GetOpTransform`` for every op type and
``compose_ops`` mirrors ``UsdGeomXformable::GetLocalTransformation``: xformOpOrder
``[A, B, C]`` (outermost first) evaluates to ``C @ B @ A`` (row vectors; the last op
is the most local).  Values are taken as float64: a float or half attribute value
converts exactly, and usd-core computes in double from it too.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ._arrays import as_array, parse_order
from ._euler import axis_rotation
from ._quaternion import matrix_from_quaternion

#: ``GF_MIN_VECTOR_LENGTH``: an ``orient`` quaternion whose imaginary part is no
#: longer than this is the identity rotation (``GfRotation::SetQuat``).
ORIENT_MIN_IMAGINARY = 1e-10
#: The xformOpOrder prefix of an inverted op.
INVERT_PREFIX = "!invert!"
#: ``GfMatrix4d::GetInverse`` of an exactly singular matrix: ``SetScale(FLT_MAX)``.
_FLT_MAX = float(np.finfo(np.float32).max)

#: Every USD op type name (``UsdGeomXformOp.GetOpTypeToken``), with its value's
#: trailing shape.
OP_VALUE_SHAPES: dict[str, tuple[int, ...]] = {
    "translate": (3,),
    "translateX": (),
    "translateY": (),
    "translateZ": (),
    "scale": (3,),
    "scaleX": (),
    "scaleY": (),
    "scaleZ": (),
    "rotateX": (),
    "rotateY": (),
    "rotateZ": (),
    "rotateXYZ": (3,),
    "rotateXZY": (3,),
    "rotateYXZ": (3,),
    "rotateYZX": (3,),
    "rotateZXY": (3,),
    "rotateZYX": (3,),
    "orient": (4,),
    "transform": (4, 4),
}

_SINGLE_AXIS = {"X": 0, "Y": 1, "Z": 2}


_EYE4 = np.eye(4)
_EYE4.setflags(write=False)


def _identity(batch: tuple[int, ...]) -> np.ndarray:
    """Fresh (writable) identity matrices of shape ``batch + (4, 4)``."""
    if not batch:
        return _EYE4.copy()
    return np.broadcast_to(_EYE4, batch + (4, 4)).copy()


def _with_upper(R: np.ndarray) -> np.ndarray:
    """4x4 matrices with ``R`` (..., 3, 3) as the upper 3x3 and no translation."""
    M = _identity(R.shape[:-2])
    M[..., :3, :3] = R
    return M


def orient_matrix(q, inverse: bool = False) -> np.ndarray:
    """The matrix of an ``orient`` op, with usd-core's handling of non-unit quaternions.

    usd-core builds ``Gf.Rotation(q)``: the axis is the normalized imaginary part
    ``(x, y, z)`` and the angle is ``2 * acos(clamp(w, -1, 1))``; the length of ``q``
    is otherwise ignored (so ``(0.5, 0, 0, 0.5)`` rotates 120 degrees, not 90).  When
    ``|(x, y, z)| <= 1e-10`` the rotation is the identity, whatever ``w`` (the zero
    quaternion included).  For unit quaternions this is the usual rotation.

    Parameters
    ----------
    q : array-like, shape (..., 4)
        ``(w, x, y, z)``.
    inverse : bool
        ``!invert!``: the inverse rotation.

    Returns
    -------
    M : ndarray, shape (..., 4, 4)
    """
    q = as_array(q, (4,), "orient value")
    imaginary = q[..., 1:]
    length = np.linalg.norm(imaginary, axis=-1)
    rotates = length > ORIENT_MIN_IMAGINARY
    half_angle = np.arccos(np.clip(q[..., 0], -1.0, 1.0))
    axis = imaginary / np.where(rotates, length, 1.0)[..., None]
    unit = np.concatenate([np.cos(half_angle)[..., None], np.sin(half_angle)[..., None] * axis], axis=-1)
    unit = np.where(rotates[..., None], unit, np.array([1.0, 0.0, 0.0, 0.0]))
    R = matrix_from_quaternion(unit)
    if inverse:
        R = np.swapaxes(R, -1, -2)
    return _with_upper(R)


def _usd_matrix_inverse(M: np.ndarray) -> np.ndarray:
    """``GfMatrix4d::GetInverse``: a general inverse; an exactly singular matrix gives
    ``diag(FLT_MAX, FLT_MAX, FLT_MAX, 1)`` (usd-core also posts an error for it)."""
    det = np.linalg.det(M)
    singular = det == 0.0
    safe = np.where(singular[..., None, None], np.eye(4), M)
    out = np.linalg.inv(safe)
    return np.where(singular[..., None, None], np.diag([_FLT_MAX, _FLT_MAX, _FLT_MAX, 1.0]), out)


def op_matrix(op_type: str, values, inverse: bool = False) -> np.ndarray:
    """The 4x4 matrix of one xformOp from its value, as ``UsdGeomXformOp.GetOpTransform``.

    Parameters
    ----------
    op_type : str
        The USD op type name: ``translate``, ``translateX/Y/Z``, ``scale``,
        ``scaleX/Y/Z``, ``rotateX/Y/Z``, ``rotateXYZ`` ... ``rotateZYX``, ``orient``,
        ``transform``.
    values : array-like
        The op's values with any leading batch shape ``(...)``: shape ``(..., 3)`` for
        ``translate``, ``scale`` and the six ``rotateABC`` (angles in degrees, packed
        ``(x, y, z)`` whatever the order); ``(...)`` for the single-axis ops; ``(..., 4)``
        ``(w, x, y, z)`` for ``orient`` (non-unit quaternions as usd-core treats them, see
        :func:`orient_matrix`); ``(..., 4, 4)`` for ``transform``.
    inverse : bool, default False
        ``!invert!``: the op as usd-core inverts it.  Translations and angles are
        negated, ``scale`` inverted per component (``1/0`` gives inf), an ``orient``
        rotation reversed, and a ``transform`` inverted in general (an exactly
        singular one gives ``diag(FLT_MAX, FLT_MAX, FLT_MAX, 1)``, ``GfMatrix4d``'s
        answer).  Note that usd-core (26.11) negates the value of every single-axis
        op, so ``!invert!`` of ``scaleX(s)`` is ``scaleX(-s)``, not ``scaleX(1/s)``;
        this function agrees with usd-core.

    Returns
    -------
    M : ndarray, shape (..., 4, 4)
        Row-vector convention (translation in row 3).

    Raises
    ------
    ValueError
        For an unknown op type or values of the wrong shape.
    """
    if op_type not in OP_VALUE_SHAPES:
        raise ValueError(f"unknown xformOp type {op_type!r} (expected one of {', '.join(OP_VALUE_SHAPES)})")
    values = as_array(values, OP_VALUE_SHAPES[op_type], f"{op_type} value")
    if op_type == "transform":
        return _usd_matrix_inverse(values) if inverse else values.copy()
    if op_type == "orient":
        return orient_matrix(values, inverse)
    if op_type.startswith("translate"):
        vector = _as_vector(op_type, values, fill=0.0)
        M = _identity(vector.shape[:-1])
        M[..., 3, :3] = -vector if inverse else vector
        return M
    if op_type.startswith("scale"):
        if inverse and op_type != "scale":
            # usd-core negates every scalar op value for !invert!, scaleX/Y/Z included.
            values = -values
        vector = _as_vector(op_type, values, fill=1.0)
        if inverse and op_type == "scale":
            with np.errstate(divide="ignore"):
                vector = 1.0 / vector
        M = _identity(vector.shape[:-1])
        M[..., [0, 1, 2], [0, 1, 2]] = vector
        return M
    angles = np.radians(-values if inverse else values)
    if len(op_type) == len("rotateX"):
        return _with_upper(axis_rotation(_SINGLE_AXIS[op_type[-1]], angles))
    i, j, k = parse_order(op_type[len("rotate") :])
    Ri, Rj, Rk = (axis_rotation(a, angles[..., a]) for a in (i, j, k))
    # Inv(Ri Rj Rk) = Inv(Rk) Inv(Rj) Inv(Ri), each from the negated angle.
    return _with_upper(Rk @ Rj @ Ri if inverse else Ri @ Rj @ Rk)


def _as_vector(op_type: str, values: np.ndarray, fill: float) -> np.ndarray:
    """(..., 3) vector of a translate/scale op; a single-axis op fills the other axes."""
    if op_type[-1] not in _SINGLE_AXIS:
        return values
    vector = np.full(values.shape + (3,), fill)
    vector[..., _SINGLE_AXIS[op_type[-1]]] = values
    return vector


def cancelled_inverse_pairs(tokens: Sequence[str]) -> np.ndarray:
    """Which ops of an xformOpOrder usd-core leaves out as cancelling pairs.

    ``UsdGeomXformable::GetLocalTransformation`` walks xformOpOrder from the last
    (most local) entry to the first and skips two adjacent entries ``X`` and
    ``!invert!X`` (in either order) without evaluating them, e.g. the pivot pair of a
    pivot-less xformCommonAPI stack.  The pairs usually cancel anyway; they do not for
    ``scaleX/Y/Z`` (see :func:`op_matrix`) nor for a singular op.

    Parameters
    ----------
    tokens : sequence of str
        xformOpOrder entries, outermost first (``"xformOp:translate:pivot"``,
        ``"!invert!xformOp:translate:pivot"`` ...).

    Returns
    -------
    skipped : ndarray of bool, shape (len(tokens),)
    """
    skipped = np.zeros(len(tokens), dtype=bool)
    n = len(tokens) - 1
    while n >= 1:
        a, b = tokens[n], tokens[n - 1]
        if INVERT_PREFIX + a == b or INVERT_PREFIX + b == a:
            skipped[n - 1 : n + 1] = True
            n -= 2
        else:
            n -= 1
    return skipped


def compose_ops(matrices: Sequence, tokens: Sequence[str] | None = None) -> np.ndarray:
    """The local transform of an op stack: ``[A, B, C]`` (outermost first) is ``C @ B @ A``.

    Parameters
    ----------
    matrices : sequence of array-like, each shape (..., 4, 4)
        Op matrices in xformOpOrder order (see :func:`op_matrix`); batch shapes broadcast.
    tokens : sequence of str, optional
        The ops' xformOpOrder entries.  When given, the adjacent inverse pairs
        usd-core skips (:func:`cancelled_inverse_pairs`) are left out, so that the
        result is exactly ``GetLocalTransformation``'s.

    Returns
    -------
    M : ndarray, shape (..., 4, 4)
        The identity for an empty sequence.
    """
    skipped = np.zeros(len(matrices), dtype=bool) if tokens is None else cancelled_inverse_pairs(tokens)
    if len(skipped) != len(matrices):
        raise ValueError(f"{len(matrices)} op matrices but {len(skipped)} tokens")
    result = np.eye(4)
    for matrix, skip in zip(matrices, skipped):
        if not skip:
            result = as_array(matrix, (4, 4), "op matrix") @ result
    return result
