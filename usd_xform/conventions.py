"""The conventions usd-xform follows: USD's own, stated once.

* Row vectors.  A point transforms as ``p' = p @ M``; the basis vectors are rows
  0-2 of the upper 3x3 and the translation is ``M[3, :3]``.  Matrices are stored
  row-major as numpy arrays of shape ``(..., 4, 4)`` (float64 unless stated).
* ``world = local @ parent_world``, hence ``local = world @ inv(parent_world)``.
  With ``!resetXformStack!`` the parent is ignored: ``local == world``.
* xformOpOrder lists ops outermost first: ``[translate, rotateXYZ, scale]``
  evaluates to ``S @ R @ T``.  ``!invert!`` uses the inverse of that op.
* ``rotateXYZ(x, y, z) = Rx @ Ry @ Rz``: the first axis named is applied to points
  first.  The same rule holds for all six orders.  Angle triples are always packed
  ``(x, y, z)`` whatever the order, and angles are degrees on disk and in every
  public interface (functions take ``degrees=True`` by default).
* Quaternions are ``(w, x, y, z)`` (real part first, as ``Gf.Quatd``).
* Mirroring across a plane uses ``P`` (reflects the plane's normal axis) and
  ``F = diag(-P3, 1)``; see :mod:`usd_xform.xmath` for the four conventions.

Other software: numpy/scipy libraries mostly use column vectors (``M @ p``); a
matrix from them is the transpose of USD's.  Maya, like USD, uses row vectors.
"""

from __future__ import annotations

from enum import Enum


class RotationOrder(str, Enum):
    """The six USD ``rotateABC`` orders; ``XYZ`` means ``Rx @ Ry @ Rz``."""

    XYZ = "XYZ"
    XZY = "XZY"
    YXZ = "YXZ"
    YZX = "YZX"
    ZXY = "ZXY"
    ZYX = "ZYX"


class Plane(str, Enum):
    """A mirror plane through the origin (optionally offset along its normal)."""

    YZ = "yz"  # normal X
    XZ = "xz"  # normal Y
    XY = "xy"  # normal Z

    @property
    def normal_axis(self) -> int:
        """Index (0, 1, 2) of the axis the plane's normal points along."""
        return {"yz": 0, "xz": 1, "xy": 2}[self.value]


class MirrorMode(str, Enum):
    """Mirror conventions; exact definitions in :func:`usd_xform.xmath.mirror_matrix`."""

    BEHAVIOR = "behavior"
    ORIENTATION = "orientation"
    SYMMETRIC = "symmetric"
    REFLECTION = "reflection"


#: Default tolerance (degrees) for a basis-row pair to count as orthogonal.
SHEAR_TOLERANCE_DEG = 1e-3
#: |det| of the upper 3x3 below this counts as singular.
SINGULAR_TOLERANCE = 1e-9
#: | |q| - 1 | above this counts as a non-unit quaternion.
QUATERNION_TOLERANCE = 1e-4
#: ``diff``: a position change counts beyond this fraction of the scene size (its default),
#: a rotation beyond this many degrees, a scale factor or shear term beyond this (relative).
DIFF_POSITION_TOLERANCE = 1e-6
DIFF_ANGLE_TOLERANCE = 1e-4
DIFF_SCALE_TOLERANCE = 1e-6
