"""The check's results as pydantic models: one :class:`Finding` per problem found,
grouped per file in a :class:`FileReport` and per run in a :class:`CheckReport`.

Their ``findings`` are a :class:`~usd_xform.report.columns.Findings`: columns, read
as a sequence of :class:`Finding` (made when read); the field validates from a list
of findings and dumps as one.  The JSON form of a :class:`CheckReport`
(``model_dump_json``, written from the columns by
:func:`usd_xform.report.json.render_json`) is what ``usd-xform check --format json``
prints and what the service returns.
"""

from __future__ import annotations

from collections import Counter

from pydantic import BaseModel, Field, model_serializer

from usd_xform.report.columns import Findings
from usd_xform.report.finding import Finding, Severity

__all__ = ["CheckReport", "Checked", "FileError", "FileReport", "Finding", "Findings", "Severity", "Summary"]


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


def _without_empty(data: dict, names: tuple[str, ...]) -> dict:
    """``data`` (a model's dump) without the fields of ``names`` that are empty or zero:
    a report of an asset without suppressions dumps as it did before they existed."""
    for name in names:
        if name in data and not data[name]:
            del data[name]
    return data


class FileReport(BaseModel):
    """The findings of one file (``error`` set when the file could not be read).

    ``suppressed``: the findings that ``usdXform:ignore`` entries of the asset suppress
    (:mod:`usd_xform.check.suppressions`), each with ``data["suppressed_by"]`` (the prim
    holding the entry) and ``data["suppression"]`` (the entry); left out of the dump when
    there are none.
    """

    file: str
    findings: Findings = Field(default_factory=Findings)
    error: str | None = None
    fixed: list[Finding] = Field(default_factory=list, description="findings whose fix was applied")
    output: str | None = Field(default=None, description="where the fixed stage was written")
    checked: Checked = Field(default_factory=Checked, description="what was checked (zero for an unreadable file)")
    suppressed: Findings = Field(default_factory=Findings, description="findings suppressed in the asset (usdXform:ignore)")

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        return _without_empty(handler(self), ("suppressed",))


class Summary(BaseModel):
    """Counts over a run: files checked, unreadable, findings per severity and rule.

    ``suppressed`` counts the findings suppressed in the assets (not in ``findings``),
    ``suppressed_by_file`` per file that has any; both are left out of the dump when
    zero, so that a run without suppressions dumps as before they existed.
    """

    files: int = 0
    files_with_findings: int = 0
    errors: list[FileError] = Field(default_factory=list)
    findings: int = 0
    by_severity: dict[str, int] = Field(default_factory=dict)
    by_rule: dict[str, int] = Field(default_factory=dict)
    fixed: int = 0
    checked: Checked = Field(default_factory=Checked, description="the files' checked counts, summed")
    suppressed: int = Field(default=0, description="findings suppressed in the assets (usdXform:ignore); left out when 0")
    suppressed_by_file: dict[str, int] = Field(default_factory=dict, description="suppressed findings per file that has any")

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        return _without_empty(handler(self), ("suppressed", "suppressed_by_file"))

    @classmethod
    def of(cls, files: list[FileReport]) -> "Summary":
        counts: Counter = sum((Findings.of(r.findings).counts() for r in files), Counter())
        severities: Counter = Counter()
        rules: Counter = Counter()
        for (rule, severity), n in counts.items():
            severities[severity.value] += n
            rules[rule] += n
        return cls(
            files=len(files),
            files_with_findings=sum(1 for r in files if len(r.findings)),
            errors=[FileError(file=r.file, message=r.error) for r in files if r.error is not None],
            findings=sum(counts.values()),
            by_severity={s.value: severities.get(s.value, 0) for s in reversed(Severity)},
            by_rule=dict(sorted(rules.items())),
            fixed=sum(len(r.fixed) for r in files),
            checked=sum((r.checked for r in files), Checked()),
            suppressed=sum(len(r.suppressed) for r in files),
            suppressed_by_file={r.file: len(r.suppressed) for r in files if len(r.suppressed)},
        )


class CheckReport(BaseModel):
    """A whole run: every finding (file order, then as found) and the summary;
    ``suppressed`` (not dumped: ``render_json(..., show_suppressed=True)`` writes it)
    the findings suppressed in the assets, in the same order."""

    findings: Findings = Field(default_factory=Findings)
    summary: Summary = Field(default_factory=Summary)
    files: list[FileReport] = Field(default_factory=list, exclude=True)
    suppressed: Findings = Field(default_factory=Findings, exclude=True)

    @classmethod
    def of(cls, files: list[FileReport]) -> "CheckReport":
        return cls(
            findings=Findings.concat([Findings.of(report.findings) for report in files]),
            summary=Summary.of(files),
            files=files,
            suppressed=Findings.concat([Findings.of(report.suppressed) for report in files]),
        )

    def worst(self) -> Severity | None:
        """The highest severity among the findings, ``None`` when there are none."""
        severities = {severity for _, severity in Findings.of(self.findings).counts()}
        return max(severities, key=lambda s: s.rank, default=None)
