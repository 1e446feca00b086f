"""The targets of a rewrite: where prims must be in the world (pydantic models).

The JSON (also the HTTP API's request body)::

    {"targets": [
        {"prim": "/World/A", "world": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [5, 0, 0, 1]]},
        {"prim": "/World/B", "match": "/World/C"},
        {"prim": "/World/D", "aim": {"at": "/World/E", "aim_axis": "+X", "up_axis": "+Y",
                                     "up": {"mode": "scene"}}, "time": [1, 24]}],
     "time": null}

* ``world``: a 4x4 matrix given by rows, USD's row-vector convention (translation in
  the last row); it must be finite and affine (last column ``0, 0, 0, 1``).
* ``match``: the world transform of another prim (at the same time).
* ``aim``: the prim keeps its world position and the lengths of its world basis rows
  and turns so that ``aim_axis`` points at ``at`` (a prim's world position or a
  point) and ``up_axis`` towards the world up of ``up.mode``: ``scene`` (the stage up
  axis), ``vector`` (``up.vector``), ``object`` (towards ``up.object``'s position),
  ``object-rotation`` (``up.vector``, default ``[0, 1, 0]``, in ``up.object``'s
  space) or ``none`` (the smallest turn from the current frame); see
  :func:`usd_xform.xmath.aim_matrix`.
* ``time``: ``null`` (the default time), a time code, a list of them, or ``"all"``
  (every authored transform sample time of the prim, of its ancestors and of the
  prims its target refers to, and of their ancestors; the default time when there
  are none).  A target's own ``time`` overrides the top-level one.
"""

from __future__ import annotations

import json
import math
import os
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from usd_xform.errors import UsageError

__all__ = ["AimSpec", "Target", "TargetsSpec", "TimeSpec", "UpSpec", "load_targets", "parse_targets"]

SignedAxis = Literal["+X", "-X", "+Y", "-Y", "+Z", "-Z"]
Vector3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Row4 = Annotated[list[float], Field(min_length=4, max_length=4)]
Matrix4 = Annotated[list[Row4], Field(min_length=4, max_length=4)]
#: ``None`` (default time) | a time code | a non-empty list of time codes | ``"all"``.
TimeSpec = Union[None, float, Annotated[list[float], Field(min_length=1)], Literal["all"]]


def _finite(values: list[float]) -> bool:
    """Whether every value is finite (a finite sum says so in one pass; a sum that
    overflows or is NaN is looked at value by value)."""
    return math.isfinite(sum(values)) or all(math.isfinite(v) for v in values)


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class UpSpec(_Model):
    """How the up axis of an aim is chosen (Maya aimConstraint's world-up modes)."""

    mode: Literal["scene", "vector", "object", "object-rotation", "none"] = "scene"
    vector: Vector3 | None = Field(None, description="world up (vector) or the up in object space (object-rotation)")
    object: str | None = Field(None, description="prim path (object, object-rotation)")

    @model_validator(mode="after")
    def _needs(self) -> UpSpec:
        if self.mode == "vector" and self.vector is None:
            raise ValueError("up mode 'vector' needs 'vector'")
        if self.mode in ("object", "object-rotation") and self.object is None:
            raise ValueError(f"up mode {self.mode!r} needs 'object' (a prim path)")
        if self.vector is not None and not _finite(self.vector):
            raise ValueError("up vector must be finite")
        return self


class AimSpec(_Model):
    """Aim one axis of the prim at a point or another prim."""

    at: str | Vector3 = Field(description="prim path or world point [x, y, z]")
    aim_axis: SignedAxis = "+X"
    up_axis: SignedAxis = "+Y"
    up: UpSpec = Field(default_factory=UpSpec)

    @model_validator(mode="after")
    def _axes(self) -> AimSpec:
        if self.aim_axis[1] == self.up_axis[1]:
            raise ValueError(f"aim_axis {self.aim_axis} and up_axis {self.up_axis} must be different axes")
        if not isinstance(self.at, str) and not _finite(self.at):
            raise ValueError("aim point must be finite")
        return self


class Target(_Model):
    """One prim and where it must be: exactly one of ``world``, ``match``, ``aim``."""

    prim: str
    world: Matrix4 | None = None
    match: str | None = None
    aim: AimSpec | None = None
    time: TimeSpec = None

    @model_validator(mode="after")
    def _one_kind(self) -> Target:
        world = self.world
        if (world is None) + (self.match is None) + (self.aim is None) != 2:
            given = [k for k in ("world", "match", "aim") if getattr(self, k) is not None]
            raise ValueError(f"give exactly one of world, match, aim (got {', '.join(given) or 'none'})")
        if world is not None:
            r0, r1, r2, r3 = world
            if not _finite(r0 + r1 + r2 + r3):
                raise ValueError("world matrix must be finite")
            if (r0[3], r1[3], r2[3], r3[3]) != (0, 0, 0, 1):
                raise ValueError("world matrix must be affine (last column 0, 0, 0, 1; rows, row vectors)")
        return self

    @field_validator("time")
    @classmethod
    def _finite_time(cls, value):
        return _check_time(value)

    @property
    def kind(self) -> str:
        """``world``, ``match`` or ``aim``."""
        return "world" if self.world is not None else "match" if self.match is not None else "aim"

    def time_spec(self, default: TimeSpec) -> TimeSpec:
        """This target's time: its own ``time`` when given, else ``default``."""
        return self.time if "time" in self.model_fields_set else default


def _check_time(value):
    values = value if isinstance(value, list) else [value] if isinstance(value, float) else []
    if not _finite(values):
        raise ValueError("time codes must be finite")
    return value


class TargetsSpec(_Model):
    """A rewrite request: the targets and their default time."""

    targets: Annotated[list[Target], Field(min_length=1)]
    time: TimeSpec = None

    @field_validator("time")
    @classmethod
    def _finite_time(cls, value):
        return _check_time(value)


def _where(error: dict) -> str:
    return "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in error["loc"]).lstrip(".") or "(top level)"


def parse_targets(data: TargetsSpec | dict[str, Any], source: str = "targets") -> TargetsSpec:
    """Validate a targets mapping (the parsed JSON); a TargetsSpec is returned as is.

    Raises
    ------
    UsageError
        ``"<source>: <where>: <what>"`` for the first problem found.
    """
    if isinstance(data, TargetsSpec):
        return data
    try:
        return TargetsSpec.model_validate(data)
    except ValidationError as exc:
        raise _usage_error(exc, source) from None


def _usage_error(exc: ValidationError, source: str) -> UsageError:
    error = exc.errors()[0]
    message = error["msg"].removeprefix("Value error, ")
    return UsageError(f"{source}: {_where(error)}: {message}")


def load_targets(path: str | os.PathLike) -> TargetsSpec:
    """Read and validate a targets JSON file (parsed and validated in one pass by
    pydantic; a file that pass refuses as JSON or as an object is read again by the
    ``json`` module, which says where it is not JSON, and validated as
    :func:`parse_targets` validates it).

    Raises
    ------
    UsageError
        The file is missing or unreadable, not JSON, or not a valid targets document.
    """
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except FileNotFoundError:
        raise UsageError(f"{path}: no such targets file") from None
    except OSError as exc:
        raise UsageError(f"{path}: cannot read the targets file ({exc})") from None
    try:
        return TargetsSpec.model_validate_json(raw)
    except ValidationError as exc:
        if exc.errors()[0]["type"] not in ("json_invalid", "model_type"):  # not JSON, or not an object
            raise _usage_error(exc, str(path)) from None
    try:
        data = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise UsageError(f"{path}: cannot read the targets file ({exc})") from None
    except json.JSONDecodeError as exc:
        raise UsageError(f"{path}: not JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    return parse_targets(data, str(path))
