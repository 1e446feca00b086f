"""The transform check: rules over every prim, joint and time sample, and their fixes.

>>> report = check_paths(["assets/"], CheckOptions(ignore=["unused-op"]))  # doctest: +SKIP
>>> print(render_text(report))                                            # doctest: +SKIP

Rules live in :mod:`usd_xform.check.rules` (one module each); the batched arrays they
share in :mod:`usd_xform.check.samples`; fixes in :mod:`usd_xform.check.fixes`.
"""

from __future__ import annotations

from usd_xform.check.engine import check_file, check_paths, check_stage, collect_files
from usd_xform.check.options import CheckOptions, FixOptions
from usd_xform.check.rules import ALL, Rule, all_rules, get_rule, select_rules, selected_rules

__all__ = [
    "ALL",
    "CheckOptions",
    "FixOptions",
    "Rule",
    "all_rules",
    "check_file",
    "check_paths",
    "check_stage",
    "collect_files",
    "get_rule",
    "select_rules",
    "selected_rules",
]
