"""Tolerances that follow the precision of the attribute holding a value.

A unit quaternion written as half floats (``quath``: 11-bit significands) is not unit
length any more: measured on a million random unit quaternions rounded to half, the
length is off by up to 0.84 units of roundoff (``u = 2**-11``), and by up to 2.3 u when
the exporter normalizes in half arithmetic; about half of them miss a 1e-4 tolerance.
Where usd-core builds a matrix from such a quaternion without normalizing it (a
PointInstancer's ``orientations``), the matrix is sheared by up to about four times
that length error, in radians (measured: 2.7 u and 8.3 u).

So the quaternion tolerance for a value of precision ``p`` is the larger of the user's
(``--quaternion-tolerance``) and :data:`ROUNDOFF_UNITS` units of roundoff of ``p``, and
the shear tolerance for matrices built from such quaternions is the larger of the
user's (``--shear-tolerance``) and four times that, in degrees:

=========  ===================  ==========================  ========================
precision  unit roundoff        quaternion tolerance floor  shear tolerance floor
=========  ===================  ==========================  ========================
half       2**-11 (4.9e-4)      1.95e-3                     0.448 deg
float      2**-24 (6.0e-8)      2.4e-7                      5.5e-5 deg
double     2**-53 (1.1e-16)     4.4e-16                     1.0e-13 deg
=========  ===================  ==========================  ========================

With the default tolerances (1e-4, 1e-3 deg) only half precision raises them.  A real
error (a quaternion 1% off unit length, a zero one) is far above every floor.
"""

from __future__ import annotations

import math

from usd_xform.check.options import CheckOptions

__all__ = ["ROUNDOFF_UNITS", "UNIT_ROUNDOFF", "quaternion_tolerance", "shear_tolerance"]

#: Unit roundoff (half the spacing of values near 1) per precision name.
UNIT_ROUNDOFF = {"half": 2.0**-11, "float": 2.0**-24, "double": 2.0**-53}
#: Units of roundoff a correctly normalized, then rounded, quaternion may be off by.
ROUNDOFF_UNITS = 4.0


def quaternion_tolerance(options: CheckOptions, precision: str) -> float:
    """Largest ``| |q| - 1 |`` of a unit quaternion stored at ``precision``."""
    return max(options.quaternion_tolerance, ROUNDOFF_UNITS * UNIT_ROUNDOFF[precision])


def shear_tolerance(options: CheckOptions, precision: str) -> float:
    """Largest shear (degrees) of a matrix usd-core builds, unnormalized, from a unit
    quaternion stored at ``precision``."""
    return max(options.shear_tolerance, math.degrees(4.0 * ROUNDOFF_UNITS * UNIT_ROUNDOFF[precision]))
