"""Plain-text rendering: one line per finding, then a summary.

Line form: ``file: prim [(joint J)] [(instance I)] [@time]: CODE slug: message [(in N instances)]
[(on N prims)]``; the ``in`` part for a finding inside a native instance's prototype,
reported once on its first instance (``data["instances"]``), the ``on`` part for one
cause that many prims share, reported once on the first (``data["prims"]``, the layer
rules).  Findings of
``sheared-world`` are grouped by the ancestor their shear comes from (``data
["ancestor"]``): the first :data:`GROUP_HEAD` of a group are printed, then one
``... and N more under /Ancestor`` line, since a non-uniformly scaled root shears
nearly every descendant.  Unreadable files only count in the summary (the CLI names
each on stderr).  The lines are written from the findings' columns, each one
:func:`format_finding` of its finding.  Findings suppressed in the asset
(``usdXform:ignore``) are counted in the summary when there are any, and listed after
the others with ``show_suppressed``, each line ending ``(suppressed by ENTRY on PRIM)``.
"""

from __future__ import annotations

import re

import numpy as np

from usd_xform.report.baseline import Comparison
from usd_xform.report.columns import FindingBatch, Findings
from usd_xform.report.finding import SUPPRESSED_BY, SUPPRESSION
from usd_xform.report.models import Checked, CheckReport, Finding

#: Findings shown per sheared-world ancestor group before the "... and N more" line.
GROUP_HEAD = 3
_GROUPED_RULE = "sheared-world"
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


def format_file(file: str) -> str:
    """``file`` with control characters escaped (``\\n``, ``\\t``, ``\\x1b``): a newline in a
    file name must not split a report line."""
    return _CONTROL.sub(lambda m: repr(m.group())[1:-1], file)


def format_time(time: float | None) -> str:
    """``@12`` / ``@1.5`` for a time code, empty for the default value."""
    if time is None:
        return ""
    return f" @{time:g}"


def format_finding(finding: Finding) -> str:
    """One finding as one line."""
    where = finding.prim
    if finding.joint:
        where += f" (joint {finding.joint})"
    if finding.instance is not None:
        where += f" (instance {finding.instance})"
    shared = _shared(finding.data.get("instances"), finding.data.get("prims"))
    return (f"{format_file(finding.file)}: {where}{format_time(finding.time)}: {finding.code} {finding.rule}: "
            f"{finding.message}{shared}")


def _shared(instances: int | None, prims: int | None) -> str:
    """`` (in N instances)`` and `` (on N prims)``, for the counts a finding has."""
    text = f" (in {instances} instance{'' if instances == 1 else 's'})" if instances else ""
    return text + (f" (on {prims:,} prim{'' if prims == 1 else 's'})" if prims else "")


def _lines(batch: FindingBatch) -> list[str]:
    """:func:`format_finding` of every finding of ``batch``, from its columns."""
    where = batch.prim
    if batch.joint is not None:
        where = [f"{p} (joint {j})" if j else p for p, j in zip(where, batch.joint)]
    if batch.instance is not None:
        where = [w if i is None else f"{w} (instance {i})" for w, i in zip(where, batch.instances())]
    times = [""] * len(batch) if np.isnan(batch.time).all() else [format_time(t) for t in batch.times()]
    none = [None] * len(batch)
    shared = list(map(_shared, batch.data.get("instances", none), batch.data.get("prims", none)))
    head, rule = f"{format_file(batch.file)}: ", f": {batch.code} {batch.rule}: "
    return [f"{head}{w}{t}{rule}{m}{s}" for w, t, m, s in zip(where, times, batch.messages, shared)]


def _groups(batch: FindingBatch) -> list[tuple[str, str] | None]:
    """The (file, ancestor) group of each finding of ``batch``; None for an ungrouped one."""
    ancestors = batch.data.get("ancestor") if batch.rule == _GROUPED_RULE else None
    if ancestors is None:
        return [None] * len(batch)
    return [None if a is None else (batch.file, a) for a in ancestors]


def _suppressed_lines(batch: FindingBatch) -> list[str]:
    """:func:`_lines` of suppressed findings, with the entry that suppresses each."""
    by = zip(batch.data[SUPPRESSION], batch.data[SUPPRESSED_BY])
    return [f"{line} (suppressed by {entry} on {prim})" for line, (entry, prim) in zip(_lines(batch), by)]


def render_text(report: CheckReport, show_suppressed: bool = False, baseline: Comparison | None = None) -> str:
    """The report as text lines followed by a summary paragraph (ends with a newline);
    with ``show_suppressed`` the suppressed findings are listed after the others.
    With ``baseline``, only the new findings are listed, and the summary ends with
    ``N new, M known (baseline), K gone``."""
    findings = Findings.of(report.findings)
    if baseline is not None:
        findings = findings.take(np.flatnonzero(np.array(baseline.states, dtype=object) == "new"))
    lines: list[str] = []
    groups: dict[tuple[str, str], int] = {}
    for line, group in zip(findings.in_order(_lines), findings.in_order(_groups)):
        if group is None:
            lines.append(line)
            continue
        groups[group] = size = groups.get(group, 0) + 1
        if size <= GROUP_HEAD:
            lines.append(line)
    for (file, ancestor), size in groups.items():
        if size > GROUP_HEAD:
            lines.append(f"{format_file(file)}: ... and {size - GROUP_HEAD} more {_GROUPED_RULE} under {ancestor}")
    if show_suppressed:
        lines += Findings.of(report.suppressed).in_order(_suppressed_lines)
    if lines:
        lines.append("")
    lines.append(render_summary(report))
    if baseline is not None:
        lines.append(f"  {baseline.summary_line()}")
    return "\n".join(lines) + "\n"


def render_checked(checked: Checked) -> str:
    """``checked 1,204 prims, 88 joints, 1,000,000 instances, 48 time samples``."""
    counts = [(checked.prims, "prim"), (checked.joints, "joint"), (checked.instances, "instance"),
              (checked.time_samples, "time sample")]
    return "checked " + ", ".join(f"{n:,} {what}{'s' if n != 1 else ''}" for n, what in counts)


def render_summary(report: CheckReport) -> str:
    """``Checked N files: E errors, W warnings, I info (...)``, what was checked (so that
    an empty check shows), the suppressed findings per file (several files), then
    per-rule counts."""
    s = report.summary
    sev = s.by_severity
    head = (
        f"Checked {s.files} file{'s' if s.files != 1 else ''}: "
        f"{sev.get('error', 0)} error(s), {sev.get('warning', 0)} warning(s), {sev.get('info', 0)} info"
    )
    if s.errors:
        head += f"; {len(s.errors)} file(s) could not be read"
    if s.fixed:
        head += f"; {s.fixed} fixed"
    if s.suppressed:
        head += f"; {s.suppressed} suppressed in the asset"
    parts = [head, "  " + render_checked(s.checked)]
    if s.suppressed and s.files > 1:
        parts.append("  suppressed: " + ", ".join(f"{n} in {format_file(f)}" for f, n in s.suppressed_by_file.items()))
    if s.by_rule:
        parts.append("  " + ", ".join(f"{rule}: {n}" for rule, n in s.by_rule.items()))
    return "\n".join(parts)
