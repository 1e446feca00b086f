"""The diff report (pydantic: the JSON of ``usd-xform diff --format json`` and of
``POST /v1/diff``) and its text rendering.

Matrices are 4x4 lists of rows (USD row vectors).  A change is one prim, joint pose or
instance at one time (``time`` null: the default time, or no time for ``added`` /
``removed``).  ``delta`` is the world change, decomposed as ``usd-xform decompose``
decomposes (:func:`usd_xform.xmath.decompose_matrix`): translation difference,
the angle (degrees) and axis of the world rotation taking the old frame to the new,
the scale factors (new / old) and the shear difference.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field

Kind = Literal["translated", "rotated", "scaled", "sheared", "reflected", "added", "removed"]
Matrix = list[list[float]]


class Delta(BaseModel):
    """The world change of one change (see the module docstring)."""

    translation: list[float] = Field(description="new world translation - old, stage units")
    rotation_angle: float = Field(description="degrees of the world rotation from the old frame to the new")
    rotation_axis: list[float] = Field(description="its unit axis, world space ((0, 0, 0) for none)")
    scale: list[float] = Field(description="scale factors, |new| / |old| per axis")
    shear: list[float] = Field(description="new shear (xy, xz, yz) - old")


class Change(BaseModel):
    """One thing that moved (of its own), appeared or disappeared."""

    prim: str = Field(description="the prim (for a joint, its skeleton; for an instance, its PointInstancer)")
    joint: str | None = Field(default=None, description="the joint token, for a skeleton joint")
    pose: Literal["bind", "rest", "animation"] | None = Field(
        default=None, description="for a joint: its bindTransforms, rest pose or animated pose")
    instance: int | None = Field(default=None, description="for a PointInstancer instance: its id (ids authored) or index")
    time: float | None = Field(default=None, description="time code; null: the default time")
    kinds: list[Kind]
    descendants: int = Field(default=0, description="prims (joints, for a joint) that moved with it")
    delta: Delta | None = Field(default=None, description="the world change (null for added / removed)")
    old: Matrix | None = Field(default=None, description="old world matrix (null when added)")
    new: Matrix | None = Field(default=None, description="new world matrix (null when removed)")


class Restacked(BaseModel):
    """A prim whose xformOpOrder changed (information: not a movement)."""

    prim: str
    old_ops: list[str] | None = Field(description="old xformOpOrder (null: not authored)")
    new_ops: list[str] | None = Field(description="new xformOpOrder (null: not authored)")
    moved: bool = Field(description="its world also changed of its own (listed among the changes)")


class Tolerances(BaseModel):
    position: float = Field(description="stage units (the relative default times the scene size)")
    position_relative: bool = Field(description="position was given relative to the scene size (the default)")
    scene_size: float = Field(description="the largest extent, along X, Y or Z, of the prims' world translations "
                              "of both versions at the default time (1 for a scene of one point)")
    angle: float = Field(description="degrees")
    scale: float = Field(description="relative (scale factors and shear terms)")


class Compared(BaseModel):
    prims: int = Field(description="Xformable prims, of either version")
    joints: int = Field(description="skeleton joints, of either version")
    instances: int = Field(description="PointInstancer instances at the default time, of either version")
    times: list[float | None] = Field(description="times compared (null: the default time)")


class DiffReport(BaseModel):
    """What moved between two versions of an asset."""

    old: str
    new: str
    changed: bool = Field(description="a change beyond the tolerances (the CLI's exit code 1)")
    tolerances: Tolerances
    compared: Compared
    changes: list[Change]
    restacked: list[Restacked]


def _num(x: float) -> str:
    return f"{0.0 if abs(x) < 1e-12 else x:.6g}"


def _vec(values) -> str:
    return "(" + ", ".join(_num(v) for v in values) + ")"


def change_subject(c: Change) -> str:
    """Where a change is, in one line: ``/Rig/Skel joint Hips/Spine (bind) @12``."""
    where = c.prim
    if c.joint is not None:
        where += f" joint {c.joint}" + (f" ({c.pose})" if c.pose else "")
    if c.instance is not None:
        where += f" instance {c.instance}"
    return where + (f" @{c.time:g}" if c.time is not None else "")


def descendants_word(c: Change) -> str:
    """What a change's ``descendants`` are: below an added or removed one, else moved with it."""
    return "below it" if c.delta is None else "moved with it"


def delta_lines(c: Change) -> list[str]:
    """The delta of a change, one fact a line."""
    d = c.delta
    if d is None:
        return []
    lines = []
    if "translated" in c.kinds:
        lines.append(f"translation {_vec(d.translation)}")
    if "rotated" in c.kinds:
        lines.append(f"rotation {_num(d.rotation_angle)} deg about {_vec(d.rotation_axis)}")
    if "scaled" in c.kinds:
        lines.append(f"scale x{_vec(d.scale)}")
    if "sheared" in c.kinds:
        lines.append(f"shear {_vec(d.shear)}")
    if "reflected" in c.kinds:
        lines.append("reflected (determinant changed sign)")
    return lines


def render_text(report: DiffReport) -> str:
    """The report as text: one block per change, then the restacked prims, then totals."""
    lines = [f"usd-xform diff {report.old} {report.new}"]
    for c in report.changes:
        more = f"  (+{c.descendants} {descendants_word(c)})" if c.descendants else ""
        lines.append(f"{change_subject(c)}: {', '.join(c.kinds)}{more}")
        lines += [f"    {line}" for line in delta_lines(c)]
    for r in report.restacked:
        old, new = (", ".join(ops) if ops is not None else "(none)" for ops in (r.old_ops, r.new_ops))
        lines.append(f"{r.prim}: restacked [{old}] -> [{new}]" + ("" if r.moved else " (same place)"))
    t, n = report.tolerances, report.compared
    lines.append(f"{len(report.changes)} change(s), {len(report.restacked)} restacked; compared {n.prims} prims, "
                 f"{n.joints} joints, {n.instances} instances at {len(n.times)} time(s); tolerances position "
                 f"{t.position:.3g} (scene size {t.scene_size:.6g}), angle {t.angle:g} deg, scale {t.scale:g}")
    return "\n".join(lines) + "\n"
