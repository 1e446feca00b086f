"""Findings as columns and pydantic models, and their text, JSON and SARIF renderings."""

from __future__ import annotations

from usd_xform.report.columns import FindingBatch, Findings
from usd_xform.report.json import render_json
from usd_xform.report.models import Checked, CheckReport, FileError, FileReport, Finding, Severity, Summary
from usd_xform.report.sarif import render_sarif, sarif_log
from usd_xform.report.text import format_finding, render_text

__all__ = [
    "CheckReport",
    "Checked",
    "FileError",
    "FileReport",
    "Finding",
    "FindingBatch",
    "Findings",
    "Severity",
    "Summary",
    "format_finding",
    "render_json",
    "render_sarif",
    "render_text",
    "sarif_log",
]
