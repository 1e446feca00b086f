"""HTML rendering of a rewrite report: one self-contained page (:mod:`usd_xform.report.page`).

Each target (at each time) is a card: its old and new local frames drawn at one scale
(basis rows as axes, :func:`usd_xform.report.svg.frame_svg`), the two local matrices
and the requested world matrix, what was authored and how close it came.  The first
:data:`DRAWN_TOTAL` targets are cards, the others table rows; children kept in place
are a table.
"""

from __future__ import annotations

import numpy as np

from usd_xform.report.page import document, esc, matrix_table, number, table, value_text
from usd_xform.report.svg import frame_extent, frame_svg
from usd_xform.rewrite.report import RewriteReport, TargetResult

#: Targets drawn as cards; the rest are listed as table rows.
DRAWN_TOTAL = 200


def _time(time: float | None) -> str:
    return "default" if time is None else number(time)


def _mono(value) -> str:
    return f"<span class='mono'>{esc(value_text(value))}</span>"


def _facts(t: TargetResult) -> list[str]:
    facts = [f"{esc(t.kind)} target, time {esc(_time(t.time))}",
             f"authored as {esc(t.op_form)}: {_mono(', '.join(t.ops) or '(no ops)')}",
             f"residual world error {esc(number(t.residual_world_error, 3))}"]
    if t.float_error is not None:
        facts.append(f"float error {esc(number(t.float_error, 3))}")
    if t.fallback:
        facts.append(f"fallback: {esc(t.fallback)}")
    if t.aim_fallback:
        facts.append("aim: fallback used (up parallel to the aim, or the target at the prim)")
    if t.baked_times:
        facts.append(f"baked times {esc(value_text(t.baked_times))}")
    facts += [f"note: {esc(n)}" for n in t.notes]
    return facts


def _card(t: TargetResult) -> str:
    old, new = np.asarray(t.old_local, dtype=np.float64), np.asarray(t.new_local, dtype=np.float64)
    extent = max(frame_extent(old[:3, :3]), frame_extent(new[:3, :3]))
    pictures = frame_svg(old, extent, caption="old local") + frame_svg(new, extent, caption="new local")
    numbers = (matrix_table(old, "old local") + matrix_table(new, "new local")
               + matrix_table(np.asarray(t.requested_world), "requested world"))
    facts = "".join(f"<div class='note'>{f}</div>" for f in _facts(t))
    return (f"<div class='card'><div class='where'>{esc(t.prim)}</div>{facts}"
            f"<div class='pair'>{pictures}<div>{numbers}</div></div></div>")


def render_html(report: RewriteReport) -> str:
    """The rewrite report as one self-contained HTML page."""
    summary = table(["", ""], [
        ["input", _mono(report.input)],
        ["output", _mono(report.output or "(not written)") + f" ({esc(report.mode)})"],
        ["ops", esc(report.ops)],
        ["keep children", esc(value_text(report.keep_children))],
        ["targets", esc(len(report.targets))],
        ["children kept in place", esc(len(report.children))],
        ["max residual world error", esc(number(report.max_residual_world_error, 3))],
    ])
    sections = [f"<section id='summary'><h2>Summary</h2>{summary}</section>"]
    drawn, rest = report.targets[:DRAWN_TOTAL], report.targets[DRAWN_TOTAL:]
    body = "<section id='targets'><h2>Targets</h2>"
    body += "<p class='note'>Each target's old and new local frames: basis rows as axes (X red, Y green, Z blue; "
    body += "isometric, +Y up) at one scale, and the box they span.</p>"
    body += "<div class='cards'>" + "".join(_card(t) for t in drawn) + "</div>"
    if rest:
        body += f"<p class='note'>{len(rest)} more target(s) are listed without drawings (at most {DRAWN_TOTAL} drawn).</p>"
        body += table(["prim", "kind", "time", "op form", "residual world error", "fallback"], [
            [_mono(t.prim), esc(t.kind), esc(_time(t.time)), esc(t.op_form), esc(number(t.residual_world_error, 3)),
             esc(t.fallback or "")] for t in rest
        ])
    sections.append(body + "</section>")
    if report.children:
        sections.append("<section id='children'><h2>Children kept in place</h2>" + table(
            ["prim", "parent target", "time", "op form", "world error", "fallback"],
            [[_mono(c.prim), _mono(c.parent_target), esc(_time(c.time)), esc(c.op_form),
              esc(number(c.residual_world_error, 3)), esc(c.fallback or "")] for c in report.children],
        ) + "</section>")
    subtitle = f"{report.input} \u2192 {report.output or '(not written)'}"
    return document("usd-xform rewrite", subtitle, sections)
