"""usd-xform: validate and fix transforms in USD assets.

See :mod:`usd_xform.conventions` for the transform conventions (USD's: row vectors,
``world = local @ parent_world``) and ``docs/architecture.md`` for the layering.

The names below are the stable entry points; each is imported on first use, so that
``import usd_xform`` (and :mod:`usd_xform.errors`, which the HTTP server imports) loads
neither usd-core nor numpy.  The layers themselves are :mod:`usd_xform.xmath` (batched
numpy), :mod:`usd_xform.read`, :mod:`usd_xform.edits`, :mod:`usd_xform.check`,
:mod:`usd_xform.rewrite`, :mod:`usd_xform.mirror` and :mod:`usd_xform.diff`.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: Public name -> the module that defines it.
_EXPORTS = {
    "RotationOrder": "usd_xform.conventions",
    "Plane": "usd_xform.conventions",
    "MirrorMode": "usd_xform.conventions",
    "UsdXformError": "usd_xform.errors",
    "InputError": "usd_xform.errors",
    "UsageError": "usd_xform.errors",
    "TargetError": "usd_xform.errors",
    "OutputError": "usd_xform.errors",
    "ClusterError": "usd_xform.errors",
    "open_stage": "usd_xform.read",
    "read_stage": "usd_xform.read",
    "read_skeletons": "usd_xform.read",
    "EditSession": "usd_xform.edits",
    "author_local": "usd_xform.edits",
    "CheckOptions": "usd_xform.check",
    "check_file": "usd_xform.check",
    "check_paths": "usd_xform.check",
    "all_rules": "usd_xform.check",
    "TargetsSpec": "usd_xform.rewrite",
    "rewrite_file": "usd_xform.rewrite",
    "MirrorOptions": "usd_xform.mirror",
    "mirror_file": "usd_xform.mirror",
    "measure_file": "usd_xform.mirror",
    "decompose_stage": "usd_xform.decompose",
    "DiffOptions": "usd_xform.diff",
    "diff_files": "usd_xform.diff",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'usd_xform' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
