"""JSON rendering: ``{"findings": [...], "summary": {...}}`` (the pydantic dump)."""

from __future__ import annotations

from usd_xform.report.models import CheckReport


def render_json(report: CheckReport, indent: int | None = 2) -> str:
    """The report as JSON text (ends with a newline)."""
    return report.model_dump_json(indent=indent) + "\n"
