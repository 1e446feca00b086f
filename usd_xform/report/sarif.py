"""SARIF 2.1.0 rendering, for code-scanning services and IDEs.

One run; ``tool.driver.rules`` lists the rules that ran with their docs
(``help.markdown``); each result names its rule by code (``ruleId``, with
``ruleIndex``), the file as ``artifactLocation`` (a relative URI for a relative
path, ``file://`` otherwise), and the prim (and joint) as logical locations.
Measured values, time, attribute, layer and instance go to the result's ``properties``
(an instance is also a logical location, ``/Instancer.positions[7]``); what was
checked (:class:`~usd_xform.report.models.Checked`) goes to the run's ``properties``.
Unreadable files become ``toolExecutionNotifications`` of the invocation.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol
from urllib.parse import quote

from usd_xform.report.models import CheckReport, Finding, Severity

SARIF_SCHEMA = "https://docs.oasis-open.org/sarif/sarif/v2.1.0/errata01/os/schemas/sarif-schema-2.1.0.json"
INFORMATION_URI = "https://github.com/usd-xform/usd-xform"
_LEVEL = {Severity.ERROR: "error", Severity.WARNING: "warning", Severity.INFO: "note"}


class RuleLike(Protocol):
    """What SARIF needs of a rule (:class:`usd_xform.check.rules.Rule` satisfies it)."""

    code: str
    slug: str
    severity: Severity
    summary: str
    doc: str

    def metadata(self) -> dict[str, Any]: ...


def artifact_uri(file: str) -> str:
    """A URI reference for ``file``: relative paths stay relative (forward slashes)."""
    path = Path(file)
    if path.is_absolute():
        return path.as_uri()
    return quote(path.as_posix())


def _rule_descriptor(rule: RuleLike) -> dict[str, Any]:
    meta = rule.metadata()
    return {
        "id": rule.code,
        "name": rule.slug,
        "shortDescription": {"text": rule.summary},
        "fullDescription": {"text": rule.doc.strip().split("\n\n")[0]},
        "help": {"text": rule.doc.strip(), "markdown": rule.doc.strip()},
        "helpUri": f"{INFORMATION_URI}/blob/main/docs/rules.md#{rule.code.lower()}-{rule.slug}",
        "defaultConfiguration": {"level": _LEVEL[rule.severity]},
        "properties": {"fix": meta["fix"], "tags": ["transform"]},
    }


def _result(finding: Finding, rule_index: dict[str, int], artifact_index: dict[str, int]) -> dict[str, Any]:
    logical = [{"fullyQualifiedName": finding.prim, "name": finding.prim.rsplit("/", 1)[-1] or "/", "kind": "object"}]
    if finding.joint:
        logical.append(
            {
                "fullyQualifiedName": f"{finding.prim}.joints[{finding.joint}]",
                "name": finding.joint.rsplit("/", 1)[-1],
                "kind": "member",
                "parentIndex": 0,
            }
        )
    if finding.instance is not None:
        logical.append(
            {
                "fullyQualifiedName": f"{finding.prim}.{finding.attr or 'instances'}[{finding.instance}]",
                "name": f"{finding.attr or 'instances'}[{finding.instance}]",
                "kind": "member",
                "parentIndex": 0,
            }
        )
    properties: dict[str, Any] = {"rule": finding.rule, "time": finding.time, "data": finding.data}
    for key in ("attr", "joint", "layer", "instance"):
        if getattr(finding, key) is not None:
            properties[key] = getattr(finding, key)
    result: dict[str, Any] = {
        "ruleId": finding.code,
        "level": _LEVEL[finding.severity],
        "message": {"text": finding.message},
        "locations": [
            {
                "physicalLocation": {
                    "artifactLocation": {"uri": artifact_uri(finding.file), "index": artifact_index[finding.file]}
                },
                "logicalLocations": logical,
            }
        ],
        "properties": properties,
    }
    if finding.code in rule_index:
        result["ruleIndex"] = rule_index[finding.code]
    return result


def sarif_log(report: CheckReport, rules: Sequence[RuleLike], version: str) -> dict[str, Any]:
    """The SARIF log object for ``report``; ``rules`` are the rules that ran."""
    ordered = sorted(rules, key=lambda r: r.code)
    rule_index = {r.code: i for i, r in enumerate(ordered)}
    files = [r.file for r in report.files] or list(dict.fromkeys(f.file for f in report.findings))
    for f in report.findings:
        if f.file not in files:
            files.append(f.file)
    artifact_index = {f: i for i, f in enumerate(files)}
    notifications = [
        {
            "level": "error",
            "message": {"text": f"{e.file}: {e.message}"},
            "locations": [{"physicalLocation": {"artifactLocation": {"uri": artifact_uri(e.file)}}}],
        }
        for e in report.summary.errors
    ]
    return {
        "$schema": SARIF_SCHEMA,
        "version": "2.1.0",
        "runs": [
            {
                "tool": {
                    "driver": {
                        "name": "usd-xform",
                        "version": version,
                        "semanticVersion": version,
                        "informationUri": INFORMATION_URI,
                        "rules": [_rule_descriptor(r) for r in ordered],
                    }
                },
                "invocations": [
                    {"executionSuccessful": not report.summary.errors, "toolExecutionNotifications": notifications}
                ],
                "artifacts": [{"location": {"uri": artifact_uri(f)}} for f in files],
                "results": [_result(f, rule_index, artifact_index) for f in report.findings],
                "properties": {"checked": report.summary.checked.model_dump()},
            }
        ],
    }


def render_sarif(report: CheckReport, rules: Sequence[RuleLike], version: str | None = None) -> str:
    """The report as SARIF 2.1.0 JSON text (ends with a newline)."""
    if version is None:
        from usd_xform import __version__ as version
    return json.dumps(sarif_log(report, rules, version), indent=2) + "\n"
