"""The check's results as pydantic models: one :class:`Finding` per problem found,
grouped per file in a :class:`FileReport` and per run in a :class:`CheckReport`.

The JSON form of a :class:`CheckReport` (``model_dump_json``) is what
``usd-xform check --format json`` prints and what the service returns.
"""

from __future__ import annotations

from collections import Counter
from enum import Enum
from typing import Any

from pydantic import BaseModel, Field


class Severity(str, Enum):
    """How bad a finding is; ordered ``info < warning < error``."""

    INFO = "info"
    WARNING = "warning"
    ERROR = "error"

    @property
    def rank(self) -> int:
        """0 for info, 1 for warning, 2 for error (for ``--fail-on`` comparisons)."""
        return _RANK[self]


_RANK = {Severity.INFO: 0, Severity.WARNING: 1, Severity.ERROR: 2}


class Finding(BaseModel):
    """One problem at one prim (or joint), at one time.

    ``time`` is ``None`` for the default value.  ``data`` carries the measured
    values (shear angle in degrees, determinant, quaternion length, ...) and, for
    fixes, what they need.  ``attr`` names the offending attribute where one can
    be named, ``joint`` the UsdSkel joint path for skeleton findings, ``layer`` the
    identifier of the layer holding the strongest opinion for ``attr`` (the file
    to edit), filled in by the check engine.  ``instance`` is the index into a
    PointInstancer's arrays (``prim`` is the instancer, ``attr`` the array) for a
    finding on one instance.
    """

    file: str
    prim: str
    rule: str
    code: str
    severity: Severity
    time: float | None = None
    message: str
    data: dict[str, Any] = Field(default_factory=dict)
    joint: str | None = None
    attr: str | None = None
    layer: str | None = None
    instance: int | None = None


class Checked(BaseModel):
    """What a check looked at: Xformable prims, skeleton joints, PointInstancer
    instances, and distinct authored time codes (a file's count; summed over files)."""

    prims: int = 0
    joints: int = 0
    instances: int = 0
    time_samples: int = 0

    def __add__(self, other: "Checked") -> "Checked":
        return Checked(**{name: getattr(self, name) + getattr(other, name) for name in Checked.model_fields})


class FileError(BaseModel):
    """An input that could not be checked, with the one-line reason."""

    file: str
    message: str


class FileReport(BaseModel):
    """The findings of one file (``error`` set when the file could not be read)."""

    file: str
    findings: list[Finding] = Field(default_factory=list)
    error: str | None = None
    fixed: list[Finding] = Field(default_factory=list, description="findings whose fix was applied")
    output: str | None = Field(default=None, description="where the fixed stage was written")
    checked: Checked = Field(default_factory=Checked, description="what was checked (zero for an unreadable file)")


class Summary(BaseModel):
    """Counts over a run: files checked, unreadable, findings per severity and rule."""

    files: int = 0
    files_with_findings: int = 0
    errors: list[FileError] = Field(default_factory=list)
    findings: int = 0
    by_severity: dict[str, int] = Field(default_factory=dict)
    by_rule: dict[str, int] = Field(default_factory=dict)
    fixed: int = 0
    checked: Checked = Field(default_factory=Checked, description="the files' checked counts, summed")

    @classmethod
    def of(cls, files: list[FileReport]) -> "Summary":
        findings = [f for report in files for f in report.findings]
        severities = Counter(f.severity.value for f in findings)
        return cls(
            files=len(files),
            files_with_findings=sum(1 for r in files if r.findings),
            errors=[FileError(file=r.file, message=r.error) for r in files if r.error is not None],
            findings=len(findings),
            by_severity={s.value: severities.get(s.value, 0) for s in reversed(Severity)},
            by_rule=dict(sorted(Counter(f.rule for f in findings).items())),
            fixed=sum(len(r.fixed) for r in files),
            checked=sum((r.checked for r in files), Checked()),
        )


class CheckReport(BaseModel):
    """A whole run: every finding (file order, then as found) and the summary."""

    findings: list[Finding] = Field(default_factory=list)
    summary: Summary = Field(default_factory=Summary)
    files: list[FileReport] = Field(default_factory=list, exclude=True)

    @classmethod
    def of(cls, files: list[FileReport]) -> "CheckReport":
        return cls(
            findings=[f for report in files for f in report.findings],
            summary=Summary.of(files),
            files=files,
        )

    def worst(self) -> Severity | None:
        """The highest severity among the findings, ``None`` when there are none."""
        return max((f.severity for f in self.findings), key=lambda s: s.rank, default=None)
