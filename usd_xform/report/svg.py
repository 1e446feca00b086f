"""Inline SVG drawings for the HTML reports: transform frames and point sets.

Pure numpy and strings; every text that reaches the SVG goes through
:func:`usd_xform.report.page.esc`.  Conventions are USD's: a frame is the three basis
rows of a matrix's upper 3x3 (row vectors, ``p' = p @ M``), drawn from the origin as
arrows, X red, Y green, Z blue, in an isometric view with +Y up (+X towards the lower
right, +Z towards the lower left).  The light parallelepiped spanned by the rows is the
image of the unit cube: a sheared frame shows as a slanted box, a reflected one swaps
the arrows' handedness, a singular one flattens.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from usd_xform.report.page import esc
from usd_xform.xmath import matrix_metrics

AXIS_COLORS = ("#d6336c", "#2f9e44", "#1c7ed6")  # X red, Y green, Z blue
AXIS_NAMES = ("X", "Y", "Z")
LEFT_COLOR = "#e8590c"
RIGHT_COLOR = "#1971c2"

_COS30 = math.cos(math.radians(30.0))
_SIN30 = 0.5
#: Isometric projection of row vectors: ``screen = p @ _ISO`` with screen y up.
_ISO = np.array([[_COS30, -_SIN30], [0.0, 1.0], [-_COS30, -_SIN30]])

#: The eight corners of the unit cube as weights of the three rows, and its twelve edges.
_CORNERS = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=np.float64)
_EDGES = [(a, b) for a in range(8) for b in range(a + 1, 8) if np.abs(_CORNERS[a] - _CORNERS[b]).sum() == 1]


def _num(x: float) -> str:
    return f"{x:.1f}"


def frame_extent(basis: np.ndarray) -> float:
    """The length of the longest basis row of ``basis`` (3, 3), for a common scale."""
    lengths = np.linalg.norm(np.asarray(basis, dtype=np.float64), axis=-1)
    return float(lengths.max()) if np.isfinite(lengths).all() else math.nan


#: Degrees of shear below which a drawn frame is labelled orthogonal.
DRAWN_SHEAR_TOLERANCE = 1e-3


def frame_note(basis) -> tuple[str, str]:
    """``(text, colour)`` naming what is wrong with a frame at a glance: its shear angle,
    a reflection, a singular or non-finite basis, or ``orthogonal``."""
    M = np.eye(4)
    M[:3, :3] = np.asarray(basis, dtype=np.float64)[:3, :3]
    m = matrix_metrics(M[None])
    if m.non_finite[0]:
        return "not finite", "#c92a2a"
    if m.singular[0]:
        return "singular (flat)", "#c92a2a"
    notes = []
    if m.shear_angle[0] > DRAWN_SHEAR_TOLERANCE:
        notes.append(f"shear {m.shear_angle[0]:.3g}\u00b0")
    if m.determinant[0] < 0:
        notes.append("reflected")
    return (", ".join(notes), "#c92a2a") if notes else ("orthogonal", "#2b8a3e")


def _arrow(x0: float, y0: float, x1: float, y1: float, color: str, label: str) -> str:
    dx, dy = x1 - x0, y1 - y0
    length = math.hypot(dx, dy)
    parts = [f'<line x1="{_num(x0)}" y1="{_num(y0)}" x2="{_num(x1)}" y2="{_num(y1)}" stroke="{color}" stroke-width="2.5"/>']
    if length < 1.0:
        parts.append(f'<circle cx="{_num(x1)}" cy="{_num(y1)}" r="3" fill="{color}"/>')
        ux, uy = 0.7, -0.7
    else:
        ux, uy = dx / length, dy / length
        head = min(8.0, length * 0.4)
        bx, by = x1 - ux * head, y1 - uy * head
        px, py = -uy * head * 0.45, ux * head * 0.45
        parts.append(
            f'<polygon points="{_num(x1)},{_num(y1)} {_num(bx + px)},{_num(by + py)} {_num(bx - px)},{_num(by - py)}" '
            f'fill="{color}"/>'
        )
    parts.append(
        f'<text x="{_num(x1 + ux * 9)}" y="{_num(y1 + uy * 9 + 4)}" fill="{color}" font-size="11" '
        f'text-anchor="middle" font-weight="bold">{esc(label)}</text>'
    )
    return "".join(parts)


def frame_svg(basis, extent: float | None = None, size: int = 150, caption: str = "") -> str:
    """An isometric drawing of the frame of ``basis`` (3, 3) (or the upper 3x3 of a 4x4).

    Parameters
    ----------
    basis : array-like, shape (3, 3) or (4, 4)
        Rows are the X, Y and Z basis vectors.
    extent : float, optional
        The row length drawn at the full radius (default: this frame's longest row), so
        that frames drawn side by side share one scale.
    size : int
        Width and height in pixels.
    caption : str
        Text under the drawing (escaped).
    """
    rows = np.asarray(basis, dtype=np.float64)[:3, :3]
    half = size / 2.0
    radius = size * 0.36
    head = f'<svg xmlns="http://www.w3.org/2000/svg" class="frame" width="{size}" height="{size + 30}" viewBox="0 0 {size} {size + 30}" role="img">'
    parts = [head, f"<title>{esc(caption or 'frame')}</title>"]
    parts.append(f'<rect x="0.5" y="0.5" width="{size - 1}" height="{size - 1}" fill="#fff" stroke="#dee2e6"/>')
    # faint world axes for orientation
    for k in range(3):
        x, y = _ISO[k] * radius * 0.55
        parts.append(f'<line x1="{half}" y1="{half}" x2="{_num(half + x)}" y2="{_num(half - y)}" stroke="#ced4da" stroke-dasharray="3 3"/>')
    note, color = frame_note(rows)
    parts.append(f'<text x="{half}" y="{size + 26}" text-anchor="middle" font-size="11" font-weight="bold" fill="{color}">{esc(note)}</text>')
    if np.isfinite(rows).all():
        scale = extent if extent is not None and math.isfinite(extent) and extent > 0 else frame_extent(rows)
        scale = radius / scale if scale > 0 else 0.0
        screen = rows @ _ISO * scale
        corners = _CORNERS @ screen
        for a, b in _EDGES:
            (xa, ya), (xb, yb) = corners[a], corners[b]
            parts.append(f'<line x1="{_num(half + xa)}" y1="{_num(half - ya)}" x2="{_num(half + xb)}" y2="{_num(half - yb)}" stroke="#adb5bd" stroke-width="1"/>')
        for k in range(3):
            x, y = screen[k]
            parts.append(_arrow(half, half, half + x, half - y, AXIS_COLORS[k], AXIS_NAMES[k]))
    if caption:
        parts.append(f'<text x="{half}" y="{size + 12}" text-anchor="middle" font-size="11" fill="#495057">{esc(caption)}</text>')
    parts.append("</svg>")
    return "".join(parts)


#: The three orthographic views: (name, screen-x axis, screen-y axis, axis looked along).
VIEWS = (("along X", 2, 1, 0), ("along Y", 0, 2, 1), ("along Z", 0, 1, 2))
_PLANE_NORMAL = {"yz": 0, "xz": 1, "xy": 2}


def pairs_views_svg(left, right, labels: Sequence[tuple[str, str]], plane: str, offset: float, size: int = 220) -> str:
    """Three orthographic views (along X, Y and Z) of left/right point pairs joined by
    lines, with the mirror plane: a dashed line where it is seen edge-on, a tinted
    background in the view along its normal.

    Parameters
    ----------
    left, right : array-like, shape (P, 3)
        Positions of each pair's left and right member.
    labels : sequence of (left name, right name)
        Shown as tooltips (escaped).
    plane : {"yz", "xz", "xy"}
        The mirror plane (its normal is X, Y or Z); ``offset`` its position along it.
    """
    left = np.asarray(left, dtype=np.float64).reshape(-1, 3)
    right = np.asarray(right, dtype=np.float64).reshape(-1, 3)
    normal = _PLANE_NORMAL.get(plane)
    both = np.concatenate([left, right])
    finite = both[np.isfinite(both).all(axis=1)]
    lo = finite.min(axis=0) if len(finite) else np.zeros(3)
    hi = finite.max(axis=0) if len(finite) else np.ones(3)
    if normal is not None and math.isfinite(offset):
        lo[normal], hi[normal] = min(lo[normal], offset), max(hi[normal], offset)
    span = float(max((hi - lo).max(), 1e-9))
    center = (lo + hi) / 2.0
    views = []
    for name, sx, sy, along in VIEWS:
        views.append(_view(name, sx, sy, along, left, right, labels, normal, offset, center, span, size))
    return '<div class="views">' + "".join(views) + "</div>"


def _view(name, sx, sy, along, left, right, labels, normal, offset, center, span, size) -> str:
    pad = 14.0
    scale = (size - 2 * pad) / span

    def at(p: np.ndarray) -> tuple[float, float]:
        return size / 2 + (p[sx] - center[sx]) * scale, size / 2 - (p[sy] - center[sy]) * scale

    head = f'<svg xmlns="http://www.w3.org/2000/svg" class="view" width="{size}" height="{size + 16}" viewBox="0 0 {size} {size + 16}" role="img">'
    face_on = normal == along
    fill = "#fff4e6" if face_on else "#fff"
    parts = [head, f"<title>{esc(name)}</title>", f'<rect x="0.5" y="0.5" width="{size - 1}" height="{size - 1}" fill="{fill}" stroke="#dee2e6"/>']
    if normal is not None and not face_on and math.isfinite(offset):
        p = center.copy()
        p[normal] = offset
        x, y = at(p)
        if normal == sx:
            parts.append(f'<line x1="{_num(x)}" y1="2" x2="{_num(x)}" y2="{size - 2}" stroke="#f08c00" stroke-width="1.5" stroke-dasharray="6 4"/>')
        else:
            parts.append(f'<line x1="2" y1="{_num(y)}" x2="{size - 2}" y2="{_num(y)}" stroke="#f08c00" stroke-width="1.5" stroke-dasharray="6 4"/>')
    for a, b, (la, lb) in zip(left, right, labels):
        if not (np.isfinite(a).all() and np.isfinite(b).all()):
            continue
        (xa, ya), (xb, yb) = at(a), at(b)
        parts.append(
            f'<g><title>{esc(la)} \u2194 {esc(lb)}</title>'
            f'<line x1="{_num(xa)}" y1="{_num(ya)}" x2="{_num(xb)}" y2="{_num(yb)}" stroke="#868e96" stroke-width="1"/>'
            f'<circle cx="{_num(xa)}" cy="{_num(ya)}" r="3" fill="{LEFT_COLOR}"/>'
            f'<circle cx="{_num(xb)}" cy="{_num(yb)}" r="3" fill="{RIGHT_COLOR}"/></g>'
        )
    names = "XYZ"
    caption = f"{name} ({names[sx]} right, {names[sy]} up)" + (" \u2014 plane face-on" if face_on else "")
    parts.append(f'<text x="{size / 2}" y="{size + 12}" text-anchor="middle" font-size="11" fill="#495057">{esc(caption)}</text>')
    parts.append("</svg>")
    return "".join(parts)
