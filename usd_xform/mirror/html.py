"""HTML rendering of a mirror report: one self-contained page (:mod:`usd_xform.report.page`).

Per rig: the plane and mode facts, three orthographic views (along X, Y, Z) of the
pairs, left and right positions joined by lines, with the fitted plane, then the pairs
as a table (at most :data:`PAIRS_LISTED` rows; the JSON report has them all), center
and unpaired joints, the animation written and the notes.
"""

from __future__ import annotations

from usd_xform.mirror.api import MirrorReport, RigReport
from usd_xform.report.page import document, esc, number, table, value_text
from usd_xform.report.svg import LEFT_COLOR, RIGHT_COLOR, pairs_views_svg

#: Pairs listed per rig (all are drawn).
PAIRS_LISTED = 2000
_DASH = "\u2014"


def _mono(value) -> str:
    return f"<span class='mono'>{esc(value_text(value))}</span>"


def _rig_section(rig: RigReport) -> str:
    plane, mode = rig.plane, rig.mode
    facts = [
        ["space", esc(rig.space)],
        ["plane", f"{esc(plane.plane)} at offset {esc(number(plane.offset))} "
                  f"({'fitted' if plane.fitted else 'given'}; residual {esc(number(plane.residual, 4))}, "
                  f"rms {esc(number(plane.rms, 4))}, rig size {esc(number(plane.rig_size, 4))})"],
        ["mode", f"{esc(mode.mode or 'none fits')}{' (auto)' if mode.auto else ''}, tolerance {esc(number(mode.tolerance))}\u00b0"],
        ["direction", esc(rig.direction or "measured only")],
        ["pairs", esc(len(rig.pairs))],
    ]
    if rig.residual is not None:
        facts.append(["residual", esc(number(rig.residual, 4))])
    if rig.written:
        facts.append(["written", "<br>".join(_mono(w) for w in rig.written)])
    parts = [f"<section><h2>{esc(rig.kind)} <span class='mono'>{esc(rig.path)}</span></h2>", table(["", ""], facts)]
    fits = [
        [esc(f.mode), esc(f"{f.within}/{f.pairs}"), esc(number(f.max_angle, 4)), esc(number(f.median_angle, 4)),
         esc(f.other_handedness)]
        for f in mode.fits
    ]
    parts.append("<h3>Mode fits</h3>" + table(["mode", "within tolerance", "max angle", "median angle", "other handedness"], fits))
    located = [p for p in rig.pairs if p.left_position is not None and p.right_position is not None]
    if located:
        parts.append(
            "<h3>Pairs and plane</h3>"
            f"<p class='note legend'><span style='color:{LEFT_COLOR}'>\u25cf left</span>"
            f"<span style='color:{RIGHT_COLOR}'>\u25cf right</span> joined by grey lines; the dashed line is the "
            f"{esc(plane.plane)} plane seen edge-on, the tinted view looks along its normal. Hover a pair for its names.</p>"
        )
        parts.append(pairs_views_svg(
            [p.left_position for p in located], [p.right_position for p in located],
            [(p.left, p.right) for p in located], plane.plane, plane.offset,
        ))
    shown = rig.pairs[:PAIRS_LISTED]
    rows = [
        [_mono(p.left), _mono(p.right), esc(p.method), esc(number(p.position_error, 4)), esc(number(p.angle_error, 4)),
         esc(number(p.moved, 4)), esc(number(p.rotated, 4))]
        for p in shown
    ]
    parts.append("<h3>Pairs</h3>" + table(["left", "right", "found by", "position error", "angle error (\u00b0)",
                                            "moved", "rotated (\u00b0)"], rows))
    if len(shown) < len(rig.pairs):
        parts.append(f"<p class='note'>{len(rig.pairs) - len(shown)} more pairs are drawn but not listed "
                     "(the JSON report, <code>--format json</code>, has them all).</p>")
    center = ", ".join(_mono(c) for c in rig.center) or _DASH
    parts.append(f"<h3>Center ({len(rig.center)})</h3><p>{center}</p>")
    if rig.unpaired:
        parts.append(f"<h3>Unpaired ({len(rig.unpaired)})</h3>"
                     + table(["joint / prim", "why"], [[_mono(u.path), esc(u.reason)] for u in rig.unpaired]))
    if rig.animation is not None:
        a = rig.animation
        parts.append("<h3>Animation</h3>" + table(["", ""], [
            ["path", _mono(a.path)], ["samples written", esc(a.samples)], ["joints", esc(a.joints)],
            ["residual", esc(number(a.residual, 4))],
            ["not animated", ", ".join(_mono(j) for j in a.not_animated) or _DASH],
        ]))
    if rig.notes:
        parts.append("<h3>Notes</h3><ul>" + "".join(f"<li>{esc(n)}</li>" for n in rig.notes) + "</ul>")
    parts.append("</section>")
    return "".join(parts)


def render_html(report: MirrorReport) -> str:
    """The mirror report as one self-contained HTML page."""
    written = f" \u2192 {report.output} ({report.edit_mode})" if report.output else " (measured, nothing written)"
    summary = [
        ["file", _mono(report.file)],
        ["written", _mono(report.output) + f" ({esc(report.edit_mode)})" if report.output else "nothing (measured only)"],
        ["rigs", esc(len(report.rigs))],
        ["pairs", esc(sum(len(r.pairs) for r in report.rigs))],
    ]
    if report.skipped:
        summary.append(["skipped", esc(len(report.skipped))])
    sections = ["<section id='summary'><h2>Summary</h2>" + table(["", ""], summary)]
    if report.skipped:
        sections[0] += table(["rig", "why skipped"], [[_mono(s.path), esc(s.reason)] for s in report.skipped])
    sections[0] += "</section>"
    sections += [_rig_section(rig) for rig in report.rigs]
    return document("usd-xform mirror", report.file + written, sections)
