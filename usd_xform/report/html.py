"""HTML rendering of a check: one self-contained page (see :mod:`usd_xform.report.page`).

The summary comes first (files, findings per severity and per rule, unreadable files,
fixes), then the findings grouped by rule (errors first) and, within a rule, by cause:
the ancestor a ``sheared-world`` shear comes from (``data["ancestor"]``), else the
attribute responsible (``attr``).  In each group the first :data:`DRAWN_PER_GROUP`
matrix findings are cards: the frame of the matrix's basis rows as authored, beside
what the fix would make of it (:data:`IDEAL_FRAMES`), with the numbers; the other
findings of the group are table rows.  Drawings stop at :data:`DRAWN_TOTAL`, table rows
at :data:`LISTED_PER_GROUP` per group and :data:`LISTED_TOTAL` per page, so that a
100k-finding report stays a page a browser opens; the page says what it left out.

Findings are shown generically: every field of :class:`Finding` that is set (new fields
appear as columns without changes here), and every ``data`` key as text.  File paths
(the ``file`` and ``layer`` fields, data values, paths inside messages) are shown
relative to the checked files' common directory, the full path on hover
(:class:`usd_xform.report.paths.PathView`); text wraps between words and between a
path's names, never inside a word, so no column is narrower than its words and a
report of long absolute paths fits a 1280 px window.  A field with one value on every
row of a group's table (the file, often the layer) is said once above it, not repeated
as a column.  The summary's counts (what was
checked) are a list: ``663 prims · 2 joints · ...``.

The matrices are not in the findings: the caller passes ``matrices``, a function from
the findings to draw to their (4, 4) matrices (or None), e.g.
:func:`usd_xform.check.matrices.finding_matrices`, which reads them from the stage.
A finding whose data carries ``matrix`` (4x4) or ``quaternion`` (w, x, y, z) is drawn
from that.
"""

from __future__ import annotations

import os
from collections import defaultdict
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from usd_xform.report.corrective import corrective_html
from usd_xform.report.models import CheckReport, Finding, Severity
from usd_xform.report.page import (
    breakable,
    document,
    esc,
    matrix_table,
    number,
    severity_badge,
    table,
    value_html,
)
from usd_xform.report.paths import PathView
from usd_xform.report.svg import AXIS_COLORS, frame_extent, frame_svg
from usd_xform.xmath import matrix_from_quaternion, matrix_metrics, nearest_rotation, orthonormalize

#: Matrix findings drawn per (rule, cause) group, and on the whole page.
DRAWN_PER_GROUP = 8
DRAWN_TOTAL = 200
#: Findings listed as table rows per group, and on the whole page.
LISTED_PER_GROUP = 200
LISTED_TOTAL = 5_000
#: Cause groups shown per rule; the others are counted.
GROUPS_PER_RULE = 100

MatrixLookup = Callable[[Sequence[Finding]], Sequence[Any]]


def _proper_scaled(M: np.ndarray) -> np.ndarray:
    lengths = np.linalg.norm(M[:3, :3], axis=-1)
    out = nearest_rotation(M)
    out[:3, :3] *= lengths[:, None]
    return out


def _affine(M: np.ndarray) -> np.ndarray:
    out = M.copy()
    out[:, 3] = (0.0, 0.0, 0.0, 1.0)
    return out


#: Per rule slug: how the frame a fix aims at is computed from the matrix, and its caption.
IDEAL_FRAMES: dict[str, tuple[Callable[[np.ndarray], np.ndarray], str]] = {
    "sheared-local": (orthonormalize, "orthonormalized"),
    "sheared-world": (orthonormalize, "orthonormalized"),
    "negative-determinant": (_proper_scaled, "nearest rotation"),
    "singular": (nearest_rotation, "nearest rotation"),
    "non-finite": (lambda M: M, "no fix: not finite"),
    "projective-matrix": (_affine, "affine part"),
    "non-unit-quaternion": (nearest_rotation, "normalized"),
}

#: Rules whose findings have a matrix to draw (the lookup is asked for these).
MATRIX_RULES = frozenset(IDEAL_FRAMES) - {"non-unit-quaternion"}

_DOT = " \u00b7 "

#: Finding fields shown in a group's header, not per row.
_GROUP_FIELDS = ("rule", "code", "severity")


def quaternion_frame(q: Sequence[float]) -> np.ndarray:
    """The 4x4 of the quaternion ``q`` (w, x, y, z) as written: the rotation of the
    unit quaternion scaled by ``|q|^2`` (what the unnormalized formula gives)."""
    q = np.asarray(q, dtype=np.float64)
    length2 = float(q @ q)
    out = np.eye(4)
    if length2 > 0:
        out[:3, :3] = matrix_from_quaternion(q / np.sqrt(length2)) * length2
    else:
        out[:3, :3] = 0.0
    return out


def _data_matrix(finding: Finding) -> np.ndarray | None:
    data = finding.data
    try:
        if "matrix" in data:
            M = np.asarray(data["matrix"], dtype=np.float64)
            return M if M.shape == (4, 4) else None
        if finding.rule == "non-unit-quaternion" and "quaternion" in data:
            return quaternion_frame(data["quaternion"])
    except (TypeError, ValueError):
        return None
    return None


def drawable(finding: Finding) -> bool:
    """Whether ``finding`` gets a picture (a matrix rule, or a matrix in its data)."""
    return finding.rule in MATRIX_RULES or "matrix" in finding.data or (
        finding.rule == "non-unit-quaternion" and "quaternion" in finding.data
    )


def cause_of(finding: Finding) -> str:
    """The cause a finding is grouped by within its rule."""
    ancestor = finding.data.get("ancestor")
    if ancestor:
        return f"inherited from {ancestor}"
    if finding.attr:
        return str(finding.attr)
    return "the matrix itself" if finding.rule in MATRIX_RULES else "\u2014"


# -- grouping -------------------------------------------------------------------


class _Group:
    """The findings of one rule and cause; ``candidates`` are the first drawable ones
    (at most :data:`DRAWN_PER_GROUP`), ``drawable`` counts them all."""

    def __init__(self, rule: str, cause: str) -> None:
        self.rule, self.cause = rule, cause
        self.findings: list[Finding] = []
        self.candidates: list[Finding] = []
        self.drawable = 0
        self.drawn: list[Finding] = []


def _groups(findings: Sequence[Finding]) -> dict[str, list[_Group]]:
    """Per rule (errors first, then by code), its cause groups (largest first); one pass."""
    by_rule: dict[str, dict[str, _Group]] = defaultdict(dict)
    first: dict[str, Finding] = {}
    for f in findings:
        causes = by_rule[f.rule]
        if not causes:
            first[f.rule] = f
        cause = cause_of(f)
        group = causes.get(cause)
        if group is None:
            group = causes[cause] = _Group(f.rule, cause)
        group.findings.append(f)
        if drawable(f):
            group.drawable += 1
            if len(group.candidates) < DRAWN_PER_GROUP:
                group.candidates.append(f)
    order = sorted(by_rule, key=lambda r: (-first[r].severity.rank, first[r].code))
    return {rule: sorted(by_rule[rule].values(), key=lambda g: -len(g.findings)) for rule in order}


def _choose_drawn(groups: dict[str, list[_Group]]) -> list[Finding]:
    """The findings to draw: each shown group's candidates, up to :data:`DRAWN_TOTAL`."""
    chosen: list[Finding] = []
    for rule_groups in groups.values():
        for group in rule_groups[:GROUPS_PER_RULE]:
            group.drawn = group.candidates[: max(0, DRAWN_TOTAL - len(chosen))]
            chosen += group.drawn
    return chosen


# -- pieces ---------------------------------------------------------------------


def _extra_fields(findings: Sequence[Finding]) -> list[str]:
    """The fields set on at least one finding, in model order (less the group's and
    ``message``/``data``, which have their own columns)."""
    names = [n for n in type(findings[0]).model_fields if n not in _GROUP_FIELDS and n not in ("message", "data")]
    return [n for n in names if any(getattr(f, n, None) is not None for f in findings)]


def _data_text(data: dict, paths: PathView) -> str:
    return "<br>".join(f"<code>{esc(k)}</code>: {value_html(v, paths.path)}" for k, v in data.items())


#: Fields whose values are prim paths or joint names, and the length up to which such
#: a value is not wrapped between its names.
_NAME_FIELDS = ("prim", "joint")
_KEPT_NAME = 40


def _field_text(name: str, value: Any, paths: PathView) -> str:
    if name == "time":
        return esc("default" if value is None else number(value))
    if name in _NAME_FIELDS and isinstance(value, str):
        return f"<span class='mono'>{breakable(value, _KEPT_NAME)}</span>"
    return f"<span class='mono'>{value_html(value, paths.path)}</span>"


def _finding_rows(findings: Sequence[Finding], fields: Sequence[str], paths: PathView) -> list[list[str]]:
    return [
        [_field_text(n, getattr(f, n, None), paths) for n in fields] + [paths.text(f.message), _data_text(f.data, paths)]
        for f in findings
    ]


def _counts_list(counts: dict) -> str:
    """``{prims: 663, time_samples: 1}`` as a list: ``663 prims · 1 time sample``."""
    items = []
    for name, n in counts.items():
        words = name.replace("_", " ")
        words = words[:-1] if n == 1 and words.endswith("s") else words
        items.append(f"<li>{esc(f'{n:,}' if isinstance(n, int) else n)} {esc(words)}</li>")
    return f"<ul class='counts'>{''.join(items)}</ul>"


def _metrics_text(M: np.ndarray) -> str:
    m = matrix_metrics(M[None])
    return (
        f"shear {esc(number(round(float(m.shear_angle[0]), 9), 4))}\u00b0, det {esc(number(float(m.determinant[0]), 5))}"
    )


def _card(finding: Finding, matrix: Any, fields: Sequence[str], paths: PathView) -> str:
    where = [f"{esc(n)} <span class='mono'>{_field_text(n, getattr(finding, n, None), paths)}</span>"
             for n in fields if n != "prim"]
    head = (
        f"<div class='where'>{breakable(finding.prim, _KEPT_NAME)}</div>"
        f"<div class='note'>{_DOT.join(where)}</div>"
        f"<div>{paths.text(finding.message)}</div>"
    )
    drawing = corrective_html(finding)
    if drawing is not None:
        return f"<div class='card words'>{head}{drawing}<div class='note'>{_data_text(finding.data, paths)}</div></div>"
    M = None if matrix is None else np.asarray(matrix, dtype=np.float64)
    if M is None or M.shape != (4, 4):
        return f"<div class='card words'>{head}<p class='note'>matrix not available</p>{_data_text(finding.data, paths)}</div>"
    ideal_fn, caption = IDEAL_FRAMES.get(finding.rule, (orthonormalize, "orthonormalized"))
    finite = bool(np.isfinite(M).all())
    ideal = ideal_fn(M) if finite else M
    extent = max(frame_extent(M[:3, :3]), frame_extent(ideal[:3, :3])) if finite else None
    pictures = (
        frame_svg(M, extent, caption="as authored")
        + frame_svg(ideal, extent, caption=caption)
    )
    numbers = (
        matrix_table(M, "as authored" + (f" ({_metrics_text(M)})" if finite else ""))
        + (matrix_table(ideal, f"{caption} ({_metrics_text(ideal)})") if finite else "")
    )
    return (
        f"<div class='card words'>{head}<div class='pair'>{pictures}<div>{numbers}</div></div>"
        f"<div class='note'>{_data_text(finding.data, paths)}</div></div>"
    )


def _group_html(group: _Group, matrices: dict[int, Any], budget: list[int], paths: PathView) -> str:
    findings = group.findings
    drawn_ids = {id(f) for f in group.drawn}
    parts = [f"<h3>{esc(group.cause)} <span class='note'>({len(findings)} finding{'s' if len(findings) != 1 else ''})</span></h3>"]
    rest = [f for f in findings if id(f) not in drawn_ids] if drawn_ids else findings
    shown = rest[: max(0, min(LISTED_PER_GROUP, budget[0]))]
    budget[0] -= len(shown)
    fields = _extra_fields([*group.drawn, *shown]) if group.drawn or shown else []
    if group.drawn:
        cards = "".join(_card(f, matrices.get(id(f)), fields, paths) for f in group.drawn)
        parts.append(f"<div class='cards'>{cards}</div>")
    if rest:
        if shown:
            columns = [n for n in fields if len({repr(getattr(f, n, None)) for f in shown}) > 1]
            said = [f"{esc(n)} {_field_text(n, getattr(shown[0], n, None), paths)}" for n in fields if n not in columns]
            if said:  # one value on every row: said once, not a column
                parts.append(f"<p class='note words'>{_DOT.join(said)}</p>")
            parts.append(table([*columns, "message", "data"], _finding_rows(shown, columns, paths), "words"))
        if len(shown) < len(rest):
            parts.append(
                f"<p class='note'>{len(rest) - len(shown)} more finding(s) of this group are not listed "
                f"(at most {LISTED_PER_GROUP} rows per group and {LISTED_TOTAL} per page); "
                "the JSON report (<code>--format json</code>) has every finding.</p>"
            )
    return "".join(parts)


def _rule_section(rule: str, groups: list[_Group], matrices: dict[int, Any], budget: list[int], docs: dict,
                  paths: PathView) -> str:
    first = groups[0].findings[0]
    count = sum(len(g.findings) for g in groups)
    summary = docs.get(rule, "")
    parts = [
        f"<section id='rule-{esc(rule)}'><h2>{severity_badge(first.severity.value)} {esc(first.code)} "
        f"{esc(rule)} <span class='note'>\u2014 {count} finding{'s' if count != 1 else ''} in {len(groups)} "
        f"group{'s' if len(groups) != 1 else ''}</span></h2>"
    ]
    if summary:
        parts.append(f"<p class='note'>{esc(summary)}</p>")
    for group in groups[:GROUPS_PER_RULE]:
        parts.append(_group_html(group, matrices, budget, paths))
    if len(groups) > GROUPS_PER_RULE:
        hidden = groups[GROUPS_PER_RULE:]
        parts.append(
            f"<p class='note'>{len(hidden)} more cause group(s) with {sum(len(g.findings) for g in hidden)} "
            f"finding(s) are not shown (at most {GROUPS_PER_RULE} groups per rule).</p>"
        )
    parts.append("</section>")
    return "".join(parts)


def _summary_section(report: CheckReport, groups: dict[str, list[_Group]], drawn: int, docs: dict,
                     paths: PathView) -> str:
    s = report.summary
    badges = " ".join(f"{severity_badge(sev)} {s.by_severity.get(sev, 0)}" for sev in (v.value for v in reversed(Severity)))
    facts = [
        ["files checked", esc(s.files)],
        ["files with findings", esc(s.files_with_findings)],
        ["findings", f"{esc(s.findings)} &nbsp; {badges}"],
    ]
    if s.fixed:
        facts.append(["fixed", esc(s.fixed)])
    if s.errors:
        facts.append(["could not be read", esc(len(s.errors))])
    extra = {k: v for k, v in s.model_dump(mode="json").items()
             if k not in {"files", "files_with_findings", "errors", "findings", "by_severity", "by_rule", "fixed"}}
    facts += [[esc(k.replace("_", " ")), _counts_list(v) if isinstance(v, dict) else value_html(v)]
              for k, v in extra.items()]
    if paths.base:
        facts.insert(0, ["files in", f"<span class='mono'>{breakable(paths.base)}</span>"])
    parts = ["<section id='summary'><h2>Summary</h2>", table(["", ""], facts, "words")]
    if groups:
        rows = []
        for rule, rule_groups in groups.items():
            first = rule_groups[0].findings[0]
            rows.append([
                severity_badge(first.severity.value),
                f"<a href='#rule-{esc(rule)}'>{esc(first.code)} {esc(rule)}</a>",
                f"<span class='n'>{sum(len(g.findings) for g in rule_groups)}</span>",
                esc(len(rule_groups)),
                esc(docs.get(rule, "")),
            ])
        parts.append(table(["severity", "rule", "findings", "causes", "what it means"], rows, "words"))
    else:
        parts.append(f"<p>{severity_badge('ok')} no findings.</p>")
    if s.errors:
        parts.append("<h3>Files that could not be read</h3>")
        parts.append(table(["file", "why"], [[f"<span class='mono'>{paths.path(e.file)}</span>", paths.text(e.message)]
                                             for e in s.errors], "words"))
    matrix_count = sum(g.drawable for rule_groups in groups.values() for g in rule_groups)
    if matrix_count:
        legend = "".join(f"<span style='color:{c}'>\u25a0 {n} row</span>" for c, n in zip(AXIS_COLORS, "XYZ"))
        parts.append(
            f"<p class='note'>Pictures: {drawn} of {matrix_count} matrix finding(s) are drawn (at most "
            f"{DRAWN_PER_GROUP} per cause group and {DRAWN_TOTAL} in all); each shows the basis rows of the "
            "matrix as axes (isometric view, +Y up) and the box they span, beside the frame the fix aims at. "
            f"The others are table rows. <span class='legend'>{legend}</span></p>"
        )
    parts.append("</section>")
    return "".join(parts)


def _fixed_section(report: CheckReport, paths: PathView) -> str:
    fixed = [f for r in report.files for f in r.fixed]
    if not fixed:
        return ""
    shown = fixed[:LISTED_PER_GROUP]
    fields = _extra_fields(shown)
    outputs = [(r.file, r.output) for r in report.files if r.fixed]
    parts = ["<section id='fixed'><h2>Fixed</h2>"]
    parts.append(table(["file", "written to"], [[f"<span class='mono'>{paths.path(a)}</span>",
                                                  f"<span class='mono'>{value_html(b, paths.path)}</span>"]
                                                 for a, b in outputs], "words"))
    rows = [[f"{esc(f.code)} {esc(f.rule)}", *row] for f, row in zip(shown, _finding_rows(shown, fields, paths))]
    parts.append(table(["rule", *fields, "message", "data"], rows, "words"))
    if len(shown) < len(fixed):
        parts.append(f"<p class='note'>{len(fixed) - len(shown)} more fixed finding(s) are not listed.</p>")
    parts.append("</section>")
    return "".join(parts)


def render_html(report: CheckReport, rules: Sequence[Any] = (), matrices: MatrixLookup | None = None,
                title: str = "usd-xform check") -> str:
    """The report as one self-contained HTML page.

    Parameters
    ----------
    report : CheckReport
    rules : sequence of rules, optional
        Rules (with ``slug`` and ``summary``) whose one-line summaries the page shows.
    matrices : callable, optional
        ``matrices(findings) -> [4x4 or None, ...]`` for the findings to draw (called
        once); without it, only findings whose data carries a matrix are drawn.
    """
    docs = {r.slug: r.summary for r in rules}
    groups = _groups(report.findings)
    drawn = _choose_drawn(groups)
    looked_up = list(matrices(drawn)) if matrices is not None and drawn else [None] * len(drawn)
    by_id = {}
    for f, m in zip(drawn, looked_up):
        carried = _data_matrix(f)
        by_id[id(f)] = carried if carried is not None else m
    files = [r.file for r in report.files] or sorted({f.file for f in report.findings})
    paths = PathView(files)
    budget = [LISTED_TOTAL]
    sections = [_summary_section(report, groups, sum(1 for m in by_id.values() if m is not None), docs, paths)]
    sections += [_rule_section(rule, rule_groups, by_id, budget, docs, paths) for rule, rule_groups in groups.items()]
    fixed = _fixed_section(report, paths)
    if fixed:
        sections.append(fixed)
    shown = [paths.relative(f) for f in files[:5]]
    subtitle = (f"{paths.base}{os.sep}: " if paths.base else "") + ", ".join(shown) + (
        f" and {len(files) - 5} more" if len(files) > 5 else "")
    return document(title, subtitle, sections)
