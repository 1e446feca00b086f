"""What a rewrite did, as pydantic models (the CLI's ``--format json`` and the HTTP
API's response), and a text rendering."""

from __future__ import annotations

from pydantic import BaseModel, Field

__all__ = ["ChildResult", "RewriteReport", "TargetResult", "render_text"]

Matrix = list[list[float]]


class TargetResult(BaseModel):
    """One target at one time."""

    prim: str
    kind: str = Field(description="world, match or aim")
    time: float | None = Field(description="time code; null = the default time")
    requested_world: Matrix
    old_local: Matrix
    new_local: Matrix
    op_form: str = Field(description="preserve, common or matrix (what was written)")
    ops: list[str] = Field(description="xformOpOrder after the rewrite")
    fallback: str | None = Field(None, description="why a transform op was written instead (a single one, or one after "
                                   "the prim's ops where a weaker layer holds them: see ops)")
    float_error: float | None = Field(None, description="largest matrix error from float/half attributes")
    residual_world_error: float = Field(description="max |usd-core world - requested world|, elementwise")
    baked_times: list[float | None] = Field(default_factory=list)
    aim_fallback: bool = Field(False, description="the aim used its fallback (up parallel to aim, or no aim)")
    notes: list[str] = Field(default_factory=list)


class ChildResult(BaseModel):
    """A child of a target re-authored to keep its world transform (``keep_children``)."""

    prim: str
    parent_target: str
    time: float | None
    op_form: str
    fallback: str | None = None
    float_error: float | None = None
    residual_world_error: float = Field(description="max |world after - world before|, elementwise")


class RewriteReport(BaseModel):
    """The result of :func:`usd_xform.rewrite.rewrite_file`."""

    input: str
    output: str | None = Field(description="the file written (null when nothing was saved)")
    mode: str
    ops: str
    keep_children: bool
    targets: list[TargetResult]
    children: list[ChildResult] = Field(default_factory=list)
    max_residual_world_error: float = 0.0


def _time(time: float | None) -> str:
    return "default" if time is None else f"{time:g}"


def _matrix(M: Matrix, indent: str) -> list[str]:
    return [indent + "  ".join(f"{v:>12.6g}" for v in row) for row in M]


def render_text(report: RewriteReport) -> str:
    """A readable report: one block per target and time, then the children kept in place."""
    lines = [f"rewrite {report.input} -> {report.output or '(not written)'} "
             f"({report.mode}, ops {report.ops}{', keep children' if report.keep_children else ''})"]
    for t in report.targets:
        lines.append("")
        lines.append(f"{t.prim}  [{t.kind}]  time {_time(t.time)}  -> {t.op_form}: {', '.join(t.ops) or '(no ops)'}")
        lines.append(f"  residual world error {t.residual_world_error:.3g}"
                     + (f"  float error {t.float_error:.3g}" if t.float_error is not None else ""))
        if t.fallback:
            lines.append(f"  fallback: {t.fallback}")
        if t.aim_fallback:
            lines.append("  aim: fallback used (up parallel to the aim, or the target at the prim)")
        for note in t.notes:
            lines.append(f"  note: {note}")
        lines.append("  old local")
        lines += _matrix(t.old_local, "    ")
        lines.append("  new local")
        lines += _matrix(t.new_local, "    ")
    if report.children:
        lines.append("")
        lines.append(f"children kept in place: {len(report.children)}")
        for c in report.children:
            extra = f"  fallback: {c.fallback}" if c.fallback else ""
            lines.append(f"  {c.prim}  time {_time(c.time)}  -> {c.op_form}  "
                         f"world error {c.residual_world_error:.3g}{extra}")
    lines.append("")
    lines.append(f"max residual world error {report.max_residual_world_error:.3g}")
    return "\n".join(lines) + "\n"
