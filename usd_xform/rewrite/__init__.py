"""World-space targets -> local transforms: put prims where a layout, a solver,
another prim or an aim says they must be, and author the locals cleanly.

Entry points: :func:`rewrite_file` (open, solve, write; used by the CLI and the
service) and :func:`rewrite_stage` (solve on an open stage).  Targets are
:class:`TargetsSpec` models (:func:`load_targets` reads the JSON file); results are
:class:`RewriteReport` models.
"""

from __future__ import annotations

from usd_xform.rewrite.engine import rewrite_file, rewrite_stage
from usd_xform.rewrite.report import ChildResult, RewriteReport, TargetResult, render_text
from usd_xform.rewrite.targets import AimSpec, Target, TargetsSpec, UpSpec, load_targets, parse_targets

__all__ = [
    "AimSpec",
    "ChildResult",
    "RewriteReport",
    "Target",
    "TargetResult",
    "TargetsSpec",
    "UpSpec",
    "load_targets",
    "parse_targets",
    "render_text",
    "rewrite_file",
    "rewrite_stage",
]
