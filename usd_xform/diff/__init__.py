"""What moved between two versions of an asset, in the world, by cause.

* :mod:`usd_xform.diff.sides`: one version read into arrays (in the process that opens it);
* :mod:`usd_xform.diff.compare`: the numpy comparison of aligned world batches (kinds, deltas, causes);
* :mod:`usd_xform.diff.engine`: matching by path, times, prims / joints / instances, :func:`diff_files`;
* :mod:`usd_xform.diff.report`: the pydantic report and its text; :mod:`usd_xform.diff.html`: its page.
"""

from __future__ import annotations

from usd_xform.diff.engine import (
    ANGLE_TOLERANCE,
    POSITION_TOLERANCE,
    SCALE_TOLERANCE,
    DiffOptions,
    diff_files,
    diff_sides,
    read_sides,
    scene_size,
)
from usd_xform.diff.report import Change, Delta, DiffReport, Restacked, render_text
from usd_xform.diff.sides import NULL_FILE, Side, read_side

__all__ = [
    "ANGLE_TOLERANCE",
    "NULL_FILE",
    "POSITION_TOLERANCE",
    "SCALE_TOLERANCE",
    "Change",
    "Delta",
    "DiffOptions",
    "DiffReport",
    "Restacked",
    "Side",
    "diff_files",
    "diff_sides",
    "read_side",
    "read_sides",
    "render_text",
    "scene_size",
]
