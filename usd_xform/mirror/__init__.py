"""Mirror left/right joints of UsdSkel skeletons and Xform hierarchies.

Entry points: :func:`mirror_file` (measure, mirror, write) and :func:`measure_file` /
:func:`measure_stage` (measure only: pairs, plane, every convention's fit).  The
steps live in their own modules: :mod:`~usd_xform.mirror.naming` (pairs by side
tokens), :mod:`~usd_xform.mirror.geometric` (pairs by mirrored position),
:mod:`~usd_xform.mirror.plane` (plane fit), :mod:`~usd_xform.mirror.convention`
(mode fit), :mod:`~usd_xform.mirror.skel` and :mod:`~usd_xform.mirror.xform` (apply).
"""

from __future__ import annotations

from usd_xform.mirror.api import (
    MirrorOptions,
    MirrorReport,
    PairReport,
    RigMeasure,
    RigReport,
    measure_file,
    measure_stage,
    mirror_file,
)
from usd_xform.mirror.naming import BUILTIN_PATTERNS, SidePattern, parse_pattern

__all__ = [
    "BUILTIN_PATTERNS",
    "MirrorOptions",
    "MirrorReport",
    "PairReport",
    "RigMeasure",
    "RigReport",
    "SidePattern",
    "measure_file",
    "measure_stage",
    "mirror_file",
    "parse_pattern",
]
