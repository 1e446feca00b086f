"""Input coercion shared by the math modules: float64 arrays of a checked trailing shape,
rotation orders and axis names."""

from __future__ import annotations

import numpy as np

from usd_xform.conventions import RotationOrder

#: Index of each axis letter.
AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}


def as_array(value, trailing: tuple[int, ...], name: str) -> np.ndarray:
    """Return ``value`` as a float64 array whose last dimensions are ``trailing``.

    Parameters
    ----------
    value : array-like, shape (..., *trailing)
    trailing : tuple of int
        The required trailing shape, e.g. ``(4, 4)``; ``()`` accepts any shape.
    name : str
        The argument's name, for the error message.

    Raises
    ------
    ValueError
        If the trailing shape differs, naming the argument and the shape received.
    """
    array = np.asarray(value, dtype=np.float64)
    n = len(trailing)
    if n and (array.ndim < n or array.shape[-n:] != tuple(trailing)):
        expected = "(..., " + ", ".join(str(t) for t in trailing) + ")"
        raise ValueError(f"{name} must have shape {expected}, got {array.shape}")
    return array


def parse_order(order) -> tuple[int, int, int]:
    """Axis indices ``(i, j, k)`` of a rotation order.

    Parameters
    ----------
    order : RotationOrder or str
        ``RotationOrder.XYZ`` or one of ``"XYZ" "XZY" "YXZ" "YZX" "ZXY" "ZYX"``
        (case-insensitive).

    Raises
    ------
    ValueError
        For anything else.
    """
    text = order.value if isinstance(order, RotationOrder) else str(order).upper()
    try:
        RotationOrder(text)
    except ValueError:
        names = ", ".join(o.value for o in RotationOrder)
        raise ValueError(f"unknown rotation order {order!r} (expected one of {names})") from None
    return AXIS_INDEX[text[0]], AXIS_INDEX[text[1]], AXIS_INDEX[text[2]]


def parse_signed_axis(axis, name: str) -> tuple[int, float]:
    """Index and sign of a signed axis name ``"+X" "-X" "X" "+Y" ... "-Z"``.

    Raises
    ------
    ValueError
        For anything else, naming the argument.
    """
    text = str(axis).strip().upper()
    sign = -1.0 if text.startswith("-") else 1.0
    letter = text.lstrip("+-")
    if letter not in AXIS_INDEX or len(text) - len(letter) > 1:
        raise ValueError(f"{name} must be one of +X, -X, +Y, -Y, +Z, -Z, got {axis!r}")
    return AXIS_INDEX[letter], sign
