"""The transform check: rules over every prim, joint and time sample, and their fixes."""

from __future__ import annotations

from usd_xform.check.options import CheckOptions

__all__ = ["CheckOptions"]
