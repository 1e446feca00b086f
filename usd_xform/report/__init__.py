"""Findings as pydantic models, and their text, JSON and SARIF renderings."""

from __future__ import annotations

from usd_xform.report.models import CheckReport, FileError, FileReport, Finding, Severity, Summary

__all__ = ["CheckReport", "FileError", "FileReport", "Finding", "Severity", "Summary"]
