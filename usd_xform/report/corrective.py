"""The drawing of a units or up-axis corrective (``layer-units-mismatch``,
``layer-up-axis-mismatch``) on the HTML report's cards.

Two frames side by side: the referenced asset's axes as the arc's prim composes them
(``X = inv(asset_root) @ local``, the asset's own root transform taken out) and as the
fix makes them (``inv(asset_root) @ C @ local``), each captioned with its scale and the
direction the asset's up axis points to.  Each frame is drawn at its own scale (a factor
of 100 would shrink one to a dot): the captions carry the sizes.  Reads the finding's
``data`` only (``matrix``, ``corrective_matrix``, ``asset_root``, the up axes).
"""

from __future__ import annotations

import numpy as np

from usd_xform.report.models import Finding
from usd_xform.report.page import esc
from usd_xform.report.svg import frame_svg

#: The rules whose cards show the corrective.
CORRECTIVE_RULES = frozenset({"layer-units-mismatch", "layer-up-axis-mismatch"})

_AXES = "XYZ"


def _up_text(frame: np.ndarray, up_axis: str) -> str:
    v = np.zeros(3)
    v[_AXES.index(up_axis)] = 1.0
    v = v @ frame
    length = float(np.linalg.norm(v))
    if not np.isfinite(length) or length == 0:
        return "up axis lost"
    v = v / length
    k = int(np.argmax(np.abs(v)))
    if abs(abs(v[k]) - 1.0) < 1e-9:
        return f"its {up_axis} points {'-' if v[k] < 0 else '+'}{_AXES[k]}"
    return f"its {up_axis} points ({v[0]:.3g}, {v[1]:.3g}, {v[2]:.3g})"


def _scale_text(frame: np.ndarray) -> str:
    det = float(np.linalg.det(frame))
    return f"scale {np.cbrt(det):.6g}" if np.isfinite(det) and det > 0 else "not a scaled rotation"


def corrective_frames(finding: Finding) -> tuple[np.ndarray, np.ndarray] | None:
    """``(before, after)`` (3, 3): the asset's axes as composed and as corrected, or None
    when the finding has no corrective to draw."""
    data = finding.data
    if finding.rule not in CORRECTIVE_RULES or "matrix" not in data or "corrective_matrix" not in data:
        return None
    try:
        local = np.asarray(data["matrix"], dtype=np.float64)[:3, :3]
        C = np.asarray(data["corrective_matrix"], dtype=np.float64)
        root = np.asarray(data.get("asset_root", np.eye(4)), dtype=np.float64)[:3, :3]
        before = np.linalg.solve(root, local)
        after = np.linalg.solve(root, C @ local)
    except (TypeError, ValueError, np.linalg.LinAlgError):
        return None
    if before.shape != (3, 3) or not (np.isfinite(before).all() and np.isfinite(after).all()):
        return None
    return before, after


def corrective_html(finding: Finding) -> str | None:
    """The two frames with their captions (HTML), or None (see :func:`corrective_frames`)."""
    frames = corrective_frames(finding)
    if frames is None:
        return None
    up = str(finding.data.get("target_up_axis", "Y"))
    stack_up = str(finding.data.get("introducing_up_axis", "Y"))
    drawn = []
    for frame, title in zip(frames, ("as composed", "corrected")):
        caption = f"{title}: {_scale_text(frame)}, {_up_text(frame, up)}"
        drawn.append(frame_svg(frame, caption=caption) + f"<div class='note'>{esc(caption)}</div>")
    factor = finding.data.get("factor")
    note = (f"the asset's axes in the layer stack that brings it in ({stack_up}-up"
            + (f"; the corrective scales by {float(factor):g}" if factor is not None else "") + ")")
    return f"<div class='pair'>{''.join(f'<div>{d}</div>' for d in drawn)}</div><p class='note'>{esc(note)}</p>"


__all__ = ["CORRECTIVE_RULES", "corrective_frames", "corrective_html"]
