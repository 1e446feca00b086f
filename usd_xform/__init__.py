"""usd-xform: validate and fix transforms in USD assets.

See :mod:`usd_xform.conventions` for the transform conventions (USD's: row vectors,
``world = local @ parent_world``) and ``docs/architecture.md`` for the layering.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
