"""Shape symmetries: frames of a gprim that differ by a symmetry of its shape draw the same
shape, so a left/right pair of such gprims is a mirror image even when its frames are not.

A pair's *symmetry* is that of its two prims when both are the same gprim type with the
same ``axis`` (anything else has none):

- ``Sphere``: any rotation (:data:`ANY`);
- ``Capsule``, ``Cylinder``: turns about ``axis``, and half turns that reverse it (both
  ends are alike; :data:`AXIS_FLIP`);
- ``Cone``, ``Capsule_1``, ``Cylinder_1``: turns about ``axis`` only (the ends differ:
  an apex, or two radii; :data:`AXIS`);
- ``Cube``: the cube's 24 rotations, quarter turns about its axes (:data:`CUBE`);
- ``Mesh`` and everything else: none (:data:`NONE`).

Frames are row-vector bases (rows 0-2 are the prim's local X, Y, Z axes in the rig's
space, as everywhere in usd-xform).  For an expected frame ``E`` (the mirrored left) and
an authored frame ``T`` (the right), both rotations, the *residual* is the angle left once
the best symmetry is taken out: for an axis symmetry the angle between the two frames'
``axis`` rows (a tilt of the axis is still measured), for the cube the angle of
``T @ E.T`` to the nearest of its 24 rotations.  Only rotations count: frames of opposite
handedness are not forgiven (negative scale changes normals and winding).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import permutations, product

import numpy as np

#: Symmetry codes, one per pair (int8).
NONE, ANY, AXIS, AXIS_FLIP, CUBE = 0, 1, 2, 3, 4

#: The symmetry of each gprim type name that has one.
TYPE_SYMMETRY = {
    "Sphere": ANY,
    "Capsule": AXIS_FLIP,
    "Cylinder": AXIS_FLIP,
    "Cone": AXIS,
    "Capsule_1": AXIS,
    "Cylinder_1": AXIS,
    "Cube": CUBE,
}

#: Words for reports: what a pair's frames may differ by.
DESCRIPTION = {
    ANY: "any turn of the {type}",
    AXIS: "turns of the {type} about its {axis} axis",
    AXIS_FLIP: "turns of the {type} about its {axis} axis and end over end",
    CUBE: "quarter turns of the {type}",
}

_AXES = {"X": 0, "Y": 1, "Z": 2}


def _cube_rotations() -> np.ndarray:
    """The 24 proper signed permutation matrices, shape (24, 3, 3)."""
    found = []
    for perm, signs in product(permutations(range(3)), product((1.0, -1.0), repeat=3)):
        m = np.zeros((3, 3))
        m[range(3), perm] = signs
        if np.linalg.det(m) > 0:
            found.append(m)
    return np.array(found)


_CUBE = _cube_rotations()


@dataclass(frozen=True)
class Symmetries:
    """Per pair, the symmetry of its gprims.

    Attributes
    ----------
    kind : ndarray of int8, shape (P,)
        :data:`NONE`, :data:`ANY`, :data:`AXIS`, :data:`AXIS_FLIP` or :data:`CUBE`.
    axis : ndarray of int8, shape (P,)
        The ``axis`` attribute (0, 1, 2 for X, Y, Z) where ``kind`` is an axis symmetry.
    type_name : ndarray of object (str), shape (P,)
        The prims' type name where ``kind`` is not NONE, else ``""``.
    """

    kind: np.ndarray
    axis: np.ndarray
    type_name: np.ndarray

    @classmethod
    def none(cls, count: int) -> "Symmetries":
        return cls(np.zeros(count, dtype=np.int8), np.zeros(count, dtype=np.int8), np.full(count, "", dtype=object))

    def take(self, rows: np.ndarray) -> "Symmetries":
        return Symmetries(self.kind[rows], self.axis[rows], self.type_name[rows])

    def describe(self, k: int) -> str:
        """``turns of the Capsule about its X axis`` for pair ``k`` (``""`` for none)."""
        kind = int(self.kind[k])
        if kind == NONE:
            return ""
        return DESCRIPTION[kind].format(type=self.type_name[k], axis="XYZ"[int(self.axis[k])])


def _prim_symmetry(prim) -> tuple[int, int, str]:
    """``(kind, axis, type name)`` of one prim."""
    type_name = str(prim.GetTypeName())
    kind = TYPE_SYMMETRY.get(type_name, NONE)
    axis = 2
    if kind in (AXIS, AXIS_FLIP):
        value = prim.GetAttribute("axis").Get()  # the schema's fallback, "Z", when unauthored
        axis = _AXES.get(str(value), 2)
    return kind, axis, type_name


def pair_symmetries(left_prims: Sequence, right_prims: Sequence) -> Symmetries:
    """The :class:`Symmetries` of pairs of prims (two sequences of ``Usd.Prim``, one per
    pair): a pair's is its prims' when they agree on type and axis, else :data:`NONE`."""
    count = len(left_prims)
    result = Symmetries.none(count)
    for k, (left, right) in enumerate(zip(left_prims, right_prims)):
        a = _prim_symmetry(left)
        if a[0] != NONE and a == _prim_symmetry(right):
            result.kind[k], result.axis[k], result.type_name[k] = a
    return result


def residual_angles(expected: np.ndarray, target: np.ndarray, angles: np.ndarray, mismatch: np.ndarray,
                    symmetries: Symmetries) -> np.ndarray:
    """The angles left once each pair's symmetry is taken out.

    Parameters
    ----------
    expected, target : ndarray, shape (K, 3, 3)
        Rotations (row-vector bases): the mirrored left frames and the right frames.
    angles : ndarray, shape (K,)
        Degrees between them (NaN for a singular frame): kept where the pair has no
        symmetry, is of opposite handedness or NaN.
    mismatch : ndarray of bool, shape (K,)
        The frames' handedness differs.
    symmetries : Symmetries
        Shape (K,).

    Returns
    -------
    ndarray, shape (K,)
        Degrees, never more than ``angles``.
    """
    out = np.array(angles, dtype=np.float64, copy=True)
    kind = symmetries.kind
    judged = (kind != NONE) & np.isfinite(out) & ~np.asarray(mismatch, dtype=bool)
    out[judged & (kind == ANY)] = 0.0
    rows = np.flatnonzero(judged & ((kind == AXIS) | (kind == AXIS_FLIP)))
    if len(rows):
        axis = symmetries.axis[rows].astype(np.int64)
        a, b = expected[rows, axis], target[rows, axis]  # the axis rows, unit vectors
        cos = np.einsum("ki,ki->k", a, b)
        sin = np.linalg.norm(np.cross(a, b), axis=-1)
        tilt = np.degrees(np.arctan2(sin, cos))
        flip = kind[rows] == AXIS_FLIP
        tilt[flip] = np.minimum(tilt[flip], 180.0 - tilt[flip])
        out[rows] = np.minimum(out[rows], tilt)
    rows = np.flatnonzero(judged & (kind == CUBE))
    if len(rows):
        relative = target[rows] @ np.swapaxes(expected[rows], -1, -2)  # (K, 3, 3)
        best = np.einsum("kij,gij->kg", relative, _CUBE).argmax(axis=1)  # largest trace(relative @ g.T)
        rest = relative @ np.swapaxes(_CUBE[best], -1, -2)
        cos = (np.trace(rest, axis1=-2, axis2=-1) - 1.0) / 2.0
        sin = np.linalg.norm(rest - np.swapaxes(rest, -1, -2), axis=(-2, -1)) / (2.0 * np.sqrt(2.0))
        out[rows] = np.minimum(out[rows], np.degrees(np.arctan2(sin, cos)))  # accurate near 0, unlike arccos
    return out


def rig_symmetries(prims: Sequence, shape_rows: np.ndarray, left_rows: np.ndarray, right_rows: np.ndarray) -> Symmetries:
    """The :class:`Symmetries` of pairs given as rows of a stage's Xformables.

    Parameters
    ----------
    prims : sequence of Usd.Prim
        ``StageXforms.prims``.
    shape_rows : ndarray of int
        ``StageXforms.shape_rows``: only pairs of two such rows are read (one type name
        and ``axis`` per prim), so a stage without symmetric gprims costs nothing.
    left_rows, right_rows : ndarray of int, shape (P,)
    """
    result = Symmetries.none(len(left_rows))
    if not len(shape_rows) or not len(left_rows):
        return result
    shaped = np.zeros(len(prims), dtype=bool)
    shaped[shape_rows] = True
    both = np.flatnonzero(shaped[left_rows] & shaped[right_rows])
    if len(both):
        found = pair_symmetries([prims[r] for r in left_rows[both].tolist()], [prims[r] for r in right_rows[both].tolist()])
        result.kind[both], result.axis[both], result.type_name[both] = found.kind, found.axis, found.type_name
    return result
