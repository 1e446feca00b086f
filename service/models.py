"""Request and response bodies of the service (pydantic; they make the OpenAPI document).

Each operation takes its options as one JSON object whose fields mirror the CLI
flags (``--shear-tolerance`` is ``shear_tolerance``).  The input is either a
``multipart/form-data`` upload (the file in ``file``, the options as JSON in
``options``) or a JSON body: the options plus ``path``, a file under the asset roots.

Results that are files (mirror, rewrite, check with ``fix``) come back as
:class:`OutputFile`: base64 in the JSON answer, or written to ``output.path`` under
the asset roots, or (with ``?download=true``) as the whole response body.
"""

from __future__ import annotations

from datetime import datetime
from enum import Enum
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from usd_xform.conventions import (
    DIFF_ANGLE_TOLERANCE,
    DIFF_SCALE_TOLERANCE,
    QUATERNION_TOLERANCE,
    SHEAR_TOLERANCE_DEG,
    SINGULAR_TOLERANCE,
    RotationOrder,
)


class OutputFormat(str, Enum):
    """Encoding of a resulting layer."""

    USDA = "usda"
    USDC = "usdc"
    USDZ = "usdz"
    USD = "usd"  #: the input's own encoding (text stays text, crate and packages give crate)


class OutputSpec(BaseModel):
    """Where and how the resulting layer goes."""

    model_config = ConfigDict(extra="forbid")

    format: OutputFormat | None = Field(
        default=None, description="usda, usdc or usdz; default: the input's own (or output path's extension)"
    )
    mode: Literal["output", "overlay"] = Field(
        default="output",
        description="output: the input with the edits in its root layer; overlay: only the edits, "
        "in a layer that sublayers the input (usda/usdc only)",
    )
    path: str | None = Field(
        default=None,
        description="write the result atomically to this path under the asset roots instead of returning it",
        examples=["shots/sh010/rig.fixed.usda"],
    )


class OutputFile(BaseModel):
    """A resulting layer: returned inline (base64) or written under the asset roots."""

    filename: str
    format: OutputFormat
    mode: Literal["output", "overlay"]
    size: int = Field(description="bytes")
    sha256: str
    path: str | None = Field(default=None, description="where it was written (output.path requests)")
    content_base64: str | None = Field(default=None, description="the file, base64 (inline answers)")


class OperationOptions(BaseModel):
    """Fields every operation accepts."""

    model_config = ConfigDict(extra="forbid")

    timeout: float | None = Field(
        default=None, gt=0, description="seconds this request may take in its worker (capped by the server's limit)"
    )


class PathInput(BaseModel):
    """A file under the asset roots (JSON requests)."""

    path: str = Field(description="relative to an asset root, or absolute under one", examples=["assets/rig.usda"])


class CheckOptions(OperationOptions):
    """The ``usd-xform check`` flags."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [{"select": ["sheared-local", "XF003"], "fail_on": "warning"}]},
    )

    select: list[str] | None = Field(
        default=None,
        description="rule slugs or codes to run, ALL for every rule (default: the default selection, "
        "the rules whose `default` is true in GET /v1/rules)",
    )
    extend_select: list[str] = Field(default_factory=list, description="rule slugs or codes added to the selection")
    ignore: list[str] = Field(default_factory=list, description="rule slugs or codes to skip")
    shear_tolerance: float = Field(default=SHEAR_TOLERANCE_DEG, ge=0, description="degrees")
    singular_tolerance: float = Field(default=SINGULAR_TOLERANCE, ge=0)
    quaternion_tolerance: float = Field(default=QUATERNION_TOLERANCE, ge=0)
    time: float | None = Field(default=None, description="check only this time code (default: every sample)")
    fail_on: Literal["error", "warning", "info", "never"] = Field(
        default="error", description="severity from which `failed` is true"
    )
    format: Literal["json", "sarif"] = Field(default="json", description="shape of `report`")
    fix: Literal["none", "safe", "unsafe"] = Field(
        default="none", description="apply the safe fixes (or also the unsafe ones) and return the fixed layer"
    )
    output: OutputSpec | None = Field(default=None, description="where the fixed layer goes (with fix)")


class CheckRequest(CheckOptions, PathInput):
    """``POST /v1/check`` as JSON."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [{"path": "assets/rig.usda", "select": ["sheared-world"]}]},
    )


class DecomposeOptions(OperationOptions):
    """The ``usd-xform decompose`` flags."""

    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"examples": [{"prims": ["/Rig/Hips"], "time": 12, "order": "ZXY"}]}
    )

    prims: list[str] | None = Field(default=None, description="prim paths to report (default: every Xformable)")
    time: float | None = Field(default=None, description="time code (default: the default time)")
    order: RotationOrder | None = Field(default=None, description="euler order of `rotate` (default: the prim's own)")


class DecomposeRequest(DecomposeOptions, PathInput):
    """``POST /v1/decompose`` as JSON."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"path": "assets/rig.usda"}]})


class MirrorOptions(OperationOptions):
    """The ``usd-xform mirror`` flags (fields of :class:`usd_xform.mirror.api.MirrorOptions`;
    a tolerance left null takes the library's default)."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [{"plane": "yz", "mode": "behavior", "source": "left"}, {"root": "/Robot", "plane": "xz"}]
        },
    )

    plane: Literal["yz", "xz", "xy", "auto"] = Field(default="auto", description="mirror plane (yz: normal X), or auto: fitted")
    offset: float | None = Field(default=None, description="plane position along its normal (default 0, or fitted)")
    mode: Literal["behavior", "orientation", "symmetric", "reflection", "auto"] = Field(
        default="auto", description="mirror convention, or auto: the one the rig's pairs follow"
    )
    source: Literal["left", "right"] = Field(default="left", description="the side copied onto the other (--from)")
    swap: bool = Field(default=False, description="exchange both sides (flip a pose) instead")
    skeleton: str | None = Field(default=None, description="mirror only this UsdSkel Skeleton prim")
    root: str | None = Field(default=None, description="mirror the Xform hierarchy below this prim, in its space")
    pair_patterns: list[str] = Field(default_factory=list, description="extra LEFT=RIGHT side tokens or pattern names")
    builtin_patterns: bool = Field(default=True, description="also use the built-in naming conventions")
    geometric: bool = Field(default=True, description="pair what names leave out by mirrored position")
    position_tolerance: float | None = Field(default=None, gt=0, description="geometric pairing tolerance, fraction of the rig size")
    angle_tolerance: float | None = Field(default=None, gt=0, description="degrees within which a pair follows a mode")
    min_fit_fraction: float | None = Field(default=None, gt=0, le=1, description="fraction of pairs a mode must fit for auto")
    ops: Literal["preserve", "common", "matrix"] = Field(default="preserve", description="how Xform op stacks are authored")
    time: float | None = Field(default=None, description="time at which Xform rigs are measured (default value)")
    dry_run: bool = Field(default=False, description="only measure (pairs, plane, every mode's fit); write nothing")
    output: OutputSpec | None = Field(default=None, description="where the mirrored layer goes (default: returned)")


class MirrorRequest(MirrorOptions, PathInput):
    """``POST /v1/mirror`` as JSON."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [{"path": "assets/rig.usda", "mode": "auto", "output": {"format": "usdc"}}]},
    )


_TARGET_EXAMPLE = [
    {"prim": "/World/A", "world": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [5, 0, 0, 1]]},
    {"prim": "/World/B", "match": "/World/C"},
    {"prim": "/World/D", "aim": {"at": "/World/E", "aim_axis": "+X", "up_axis": "+Y", "up": {"mode": "scene"}}},
]


class RewriteOptions(OperationOptions):
    """The ``usd-xform rewrite`` flags and the targets document (validated, in the
    worker, by :class:`usd_xform.rewrite.targets.TargetsSpec`)."""

    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"examples": [{"targets": _TARGET_EXAMPLE, "ops": "preserve"}]}
    )

    targets: list[dict[str, Any]] = Field(
        min_length=1,
        description="each {prim, and exactly one of world (4x4 rows, row vectors) | match (a prim) | "
        "aim {at, aim_axis, up_axis, up}}, optionally its own time",
        examples=[_TARGET_EXAMPLE],
    )
    time: float | list[float] | Literal["all"] | None = Field(
        default=None, description="default time of the targets: null (default time), a code, a list, or all"
    )
    ops: Literal["preserve", "common", "matrix"] = Field(default="preserve", description="op form written")
    keep_children: bool = Field(default=False, description="children keep their world transforms")
    output: OutputSpec | None = Field(default=None, description="where the rewritten layer goes (default: returned)")


class RewriteRequest(RewriteOptions, PathInput):
    """``POST /v1/rewrite`` as JSON."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [{"path": "layout/shot.usda", "targets": _TARGET_EXAMPLE[:1], "output": {"path": "layout/shot.placed.usda"}}]},
    )


class DiffOptions(OperationOptions):
    """The ``usd-xform diff`` flags."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"time": 12, "angle_tolerance": 0.01}]})

    time: float | None = Field(default=None, description="compare at this time only (default: the default time and "
                               "every time sample of either version)")
    position_tolerance: float | None = Field(
        default=None, ge=0, description="stage units (default: 1e-6 times the scene size, the largest extent of the "
        "prims' world translations of both versions)")
    angle_tolerance: float = Field(default=DIFF_ANGLE_TOLERANCE, ge=0, description="degrees")
    scale_tolerance: float = Field(default=DIFF_SCALE_TOLERANCE, ge=0, description="relative (scale factors, shear)")


class DiffRequest(DiffOptions):
    """``POST /v1/diff`` as JSON: two files under the asset roots."""

    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"examples": [{"old": "assets/rig.v1.usda", "new": "assets/rig.v2.usdc"}]})

    old: str = Field(description="the old version, relative to an asset root or absolute under one")
    new: str = Field(description="the new version, relative to an asset root or absolute under one")


class OperationResponse(BaseModel):
    """The answer of an operation: the CLI's JSON report, and the resulting layer if any."""

    file: str = Field(description="the input as the client named it")
    report: Any = Field(description="the same JSON as the CLI's --format json (or SARIF for check format=sarif)")
    output: OutputFile | None = None


class CheckResponse(OperationResponse):
    failed: bool = Field(description="a finding is at or above fail_on")


#: The operations a job may run, and the model of each one's options.
JOB_OPTIONS: dict[str, type[OperationOptions]] = {
    "check": CheckOptions,
    "mirror": MirrorOptions,
    "rewrite": RewriteOptions,
    "decompose": DecomposeOptions,
    "diff": DiffOptions,
}
JobOperation = Literal["check", "mirror", "rewrite", "decompose", "diff"]


class JobRequest(BaseModel):
    """``POST /v1/jobs`` as JSON: an operation on a file under the asset roots (for
    ``check``, also a directory: every USD file below it); ``diff`` names its two files
    in ``old`` and ``new`` instead of ``path``."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {"operation": "check", "path": "library/props", "options": {"fail_on": "warning"}},
                {"operation": "mirror", "path": "assets/rig.usda", "options": {"output": {"path": "assets/rig.mirrored.usda"}}},
                {"operation": "diff", "old": "assets/rig.v1.usda", "new": "assets/rig.v2.usda"},
            ]
        },
    )

    path: str | None = Field(default=None, description="the input, relative to an asset root or absolute under one "
                             "(every operation but diff)", examples=["assets/rig.usda"])
    old: str | None = Field(default=None, description="diff: the old version")
    new: str | None = Field(default=None, description="diff: the new version")
    operation: JobOperation = Field(description="what to run: the synchronous endpoint of that name")
    options: dict[str, Any] = Field(
        default_factory=dict,
        description="the operation's options, as the synchronous endpoint takes them (without `path`)",
        json_schema_extra={"anyOf": [{"$ref": f"#/components/schemas/{model.__name__}"} for model in JOB_OPTIONS.values()]},
    )


    @model_validator(mode="after")
    def _inputs(self) -> "JobRequest":
        if self.operation == "diff":
            if self.old is None or self.new is None or self.path is not None:
                raise ValueError("a diff job names its two files in 'old' and 'new' (not 'path')")
        elif self.path is None or self.old is not None or self.new is not None:
            raise ValueError(f"a {self.operation} job names its input in 'path' ('old' and 'new' are diff's)")
        return self


class JobProgress(BaseModel):
    """How far a job is: files done of the total (a directory check), else 0 or 1 of 1."""

    done: int
    total: int | None = Field(description="null until known (a directory is being listed)")
    unit: Literal["files"] = "files"


class JobFailure(BaseModel):
    """Why a job failed: what the synchronous endpoint would have answered."""

    status: int = Field(description="the HTTP status of the failure (422 unreadable input, 504 timeout, 413 result too large, ...)")
    error: str = Field(description="kind of error, e.g. InputError, JobTimeout, ResultTooLarge")
    detail: str = Field(description="one line naming what went wrong and where")


class Job(BaseModel):
    """A job: what it runs, where it is, and when."""

    id: str
    operation: JobOperation
    file: str = Field(description="the input as the client named it (upload name or path)")
    state: Literal["queued", "running", "succeeded", "failed", "cancelled"]
    progress: JobProgress
    created: datetime
    started: datetime | None = Field(description="when it last started running (a job interrupted by a restart runs again)")
    finished: datetime | None
    expires: datetime | None = Field(description="when a finished job and its result are removed (USD_XFORM_JOB_TTL)")
    attempts: int = Field(description="times it was started")
    error: JobFailure | None = Field(default=None, description="why it failed (state failed)")
    result: str | None = Field(default=None, description="where its result is (state succeeded)")


class JobList(BaseModel):
    """The caller's jobs, newest first."""

    jobs: list[Job]


class RuleInfo(BaseModel):
    """One rule of the registry (``usd-xform rules --format json``)."""

    model_config = ConfigDict(extra="allow")

    code: str
    slug: str
    severity: str
    summary: str
    default: bool = Field(description="in the default selection (runs without `select`)")


class Health(BaseModel):
    status: Literal["ok"] = "ok"
    version: str


class Readiness(BaseModel):
    ready: bool
    workers: int = Field(description="configured worker processes")
    alive: int
    busy: int
    waiting: int = Field(description="requests queued for a worker")
    restarts: dict[str, int] = Field(description="workers replaced, per reason (crash, timeout, memory, exit, cancel)")
