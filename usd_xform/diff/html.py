"""HTML rendering of a diff report: one self-contained page (:mod:`usd_xform.report.page`).

Each change is a card, as the rewrite report draws its targets: the old and the new
world frame drawn at one scale (basis rows as axes, :func:`usd_xform.report.svg.frame_svg`)
with the deltas written beside them and both world matrices.  The first
:data:`DRAWN_TOTAL` changes are cards, the others table rows; the restacked prims are
a table.
"""

from __future__ import annotations

import numpy as np

from usd_xform.diff.report import Change, DiffReport, change_subject, delta_lines, descendants_word
from usd_xform.report.page import document, esc, matrix_table, number, table
from usd_xform.report.svg import frame_extent, frame_svg

#: Changes drawn as cards; the rest are listed as table rows.
DRAWN_TOTAL = 200


def _card(c: Change) -> str:
    frames = [(np.asarray(m, dtype=np.float64), label) for m, label in ((c.old, "old world"), (c.new, "new world"))
              if m is not None]
    extent = max(frame_extent(m[:3, :3]) for m, _ in frames)
    pictures = "".join(frame_svg(m, extent, caption=label) for m, label in frames)
    numbers = "".join(matrix_table(m, label) for m, label in frames)
    facts = [esc(", ".join(c.kinds))] + [esc(line) for line in delta_lines(c)]
    if c.descendants:
        facts.append(f"{esc(c.descendants)} {descendants_word(c)}")
    notes = "".join(f"<div class='note'>{fact}</div>" for fact in facts)
    return (f"<div class='card'><div class='where'>{esc(change_subject(c))}</div>"
            f"<div class='pair'>{pictures}<div>{notes}{numbers}</div></div></div>")


def render_html(report: DiffReport) -> str:
    """The diff report as one self-contained HTML page."""
    t, n = report.tolerances, report.compared
    summary = table(["", ""], [
        ["old", f"<span class='mono'>{esc(report.old)}</span>"],
        ["new", f"<span class='mono'>{esc(report.new)}</span>"],
        ["changes", esc(len(report.changes))],
        ["restacked", esc(len(report.restacked))],
        ["compared", esc(f"{n.prims} prims, {n.joints} joints, {n.instances} instances at {len(n.times)} time(s)")],
        ["tolerances", esc(f"position {number(t.position, 3)} (scene size {number(t.scene_size)}), "
                           f"angle {number(t.angle)} deg, scale {number(t.scale)}")],
    ])
    sections = [f"<section id='summary'><h2>Summary</h2>{summary}</section>"]
    drawn, rest = report.changes[:DRAWN_TOTAL], report.changes[DRAWN_TOTAL:]
    body = "<section id='changes'><h2>Changes</h2>"
    if not report.changes:
        body += "<p class='note'>Nothing moved beyond the tolerances.</p>"
    else:
        body += ("<p class='note'>Each change's old and new world frames: basis rows as axes (X red, Y green, Z blue; "
                 "isometric, +Y up) at one scale, and the box they span; the deltas beside them.</p>")
        body += "<div class='cards'>" + "".join(_card(c) for c in drawn) + "</div>"
    if rest:
        body += f"<p class='note'>{len(rest)} more change(s) are listed without drawings (at most {DRAWN_TOTAL} drawn).</p>"
        body += table(["where", "kinds", "delta", "descendants"], [
            [f"<span class='mono'>{esc(change_subject(c))}</span>", esc(", ".join(c.kinds)),
             esc("; ".join(delta_lines(c))), esc(c.descendants)] for c in rest
        ])
    sections.append(body + "</section>")
    if report.restacked:
        sections.append("<section id='restacked'><h2>Restacked (same place, other ops: information)</h2>" + table(
            ["prim", "old ops", "new ops", "moved"],
            [[f"<span class='mono'>{esc(r.prim)}</span>", esc(", ".join(r.old_ops or []) or "(none)"),
              esc(", ".join(r.new_ops or []) or "(none)"), esc("yes" if r.moved else "no")] for r in report.restacked],
        ) + "</section>")
    return document("usd-xform diff", f"{report.old} \u2192 {report.new}", sections)
