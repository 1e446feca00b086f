"""SARIF 2.1.0 rendering, for code-scanning services and IDEs.

One run; ``tool.driver.rules`` lists the rules that ran with their docs
(``help.markdown``); each result names its rule by code (``ruleId``, with
``ruleIndex``), the file as ``artifactLocation`` (a relative URI for a relative
path, ``file://`` otherwise), and the prim (and joint) as logical locations.
Measured values, time, attribute, layer and instance go to the result's ``properties``
(an instance is also a logical location, ``/Instancer.positions[7]``); what was
checked (:class:`~usd_xform.report.models.Checked`) goes to the run's ``properties``.
Unreadable files become ``toolExecutionNotifications`` of the invocation.  With
``show_suppressed`` the findings suppressed in the asset follow the others, each with
``suppressions``: one of kind ``inSource``, status ``accepted``, located at the prim
holding the ``usdXform:ignore`` entry, the entry in its ``properties``.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol
from urllib.parse import quote

from usd_xform.report._jsontext import STDLIB, Slot, fill
from usd_xform.report.baseline import FINGERPRINT_KEY, Comparison, fingerprint_digest, partial_fingerprints
from usd_xform.report.columns import FindingBatch, Findings
from usd_xform.report.finding import SUPPRESSED_BY, SUPPRESSION, SUPPRESSION_KEY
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


def _suppression(prim: Any, entry: Any) -> dict[str, Any]:
    """The SARIF ``suppression`` of a finding that entry ``entry`` on ``prim`` suppresses."""
    return {"kind": "inSource", "status": "accepted",
            "location": {"logicalLocations": [{"fullyQualifiedName": prim, "kind": "object"}]},
            "properties": {"key": SUPPRESSION_KEY, "entry": entry}}


def _result(finding: Finding, rule_index: dict[str, int], artifact_index: dict[str, int], fingerprint: str,
            state: str | None = None) -> dict[str, Any]:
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
        "partialFingerprints": {FINGERPRINT_KEY: fingerprint},
        **({"baselineState": state} if state is not None else {}),
        "properties": properties,
    }
    if finding.code in rule_index:
        result["ruleIndex"] = rule_index[finding.code]
    if SUPPRESSED_BY in finding.data:
        result["suppressions"] = [_suppression(finding.data[SUPPRESSED_BY], finding.data[SUPPRESSION])]
    return result


def _shown(report: CheckReport, show_suppressed: bool) -> Findings:
    """The findings that become results: the report's, then with ``show_suppressed``
    the suppressed ones."""
    if not show_suppressed:
        return Findings.of(report.findings)
    return Findings.concat([Findings.of(report.findings), Findings.of(report.suppressed)])


def _artifacts(report: CheckReport, findings: Findings) -> list[str]:
    """The files of the run: the reports' files, else (and then) the findings'."""
    files = [r.file for r in report.files] or list(dict.fromkeys(b.file for b in findings.batches))
    for batch in findings.batches:
        if batch.file not in files:
            files.append(batch.file)
    return files


def _log(report: CheckReport, rules: Sequence[RuleLike], version: str, results: Any,
         findings: Findings) -> dict[str, Any]:
    """The SARIF log object for ``report``, with ``results`` (of ``findings``) as the run's results."""
    ordered = sorted(rules, key=lambda r: r.code)
    files = _artifacts(report, findings)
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
                "results": results,
                "properties": {"checked": report.summary.checked.model_dump()},
            }
        ],
    }


def _indices(report: CheckReport, rules: Sequence[RuleLike], findings: Findings) -> tuple[dict[str, int], dict[str, int]]:
    """Rule code -> ``ruleIndex``, file -> artifact ``index``."""
    ordered = sorted(rules, key=lambda r: r.code)
    files = _artifacts(report, findings)
    return {r.code: i for i, r in enumerate(ordered)}, {f: i for i, f in enumerate(files)}


def _states(baseline: Comparison | None, findings: Findings) -> list[str | None]:
    """Each shown finding's ``baselineState`` (report order; None: no baseline, or a
    suppressed finding, which the baseline does not track)."""
    known = baseline.states if baseline is not None else []
    return list(known) + [None] * (len(findings) - len(known))


def sarif_log(report: CheckReport, rules: Sequence[RuleLike], version: str, show_suppressed: bool = False,
              baseline: Comparison | None = None) -> dict[str, Any]:
    """The SARIF log object for ``report``; ``rules`` are the rules that ran; with
    ``show_suppressed`` the suppressed findings are results too (with ``suppressions``).
    Every result has ``partialFingerprints``; with ``baseline``, a ``baselineState`` too
    (``new``, ``unchanged``), and the baseline's gone findings follow as ``absent`` results."""
    findings = _shown(report, show_suppressed)
    rule_index, artifact_index = _indices(report, rules, findings)
    results = [_result(f, rule_index, artifact_index, fp, state)
               for f, fp, state in zip(findings, partial_fingerprints(findings), _states(baseline, findings))]
    return _log(report, rules, version, results + _absent_results(baseline, rule_index), findings)


def _absent_results(baseline: Comparison | None, rule_index: dict[str, int]) -> list[dict[str, Any]]:
    """The baseline's gone findings as ``absent`` results (their file, prim and rule)."""
    if baseline is None:
        return []
    out, seen = [], Counter()
    for entry in baseline.absent:
        key = tuple(entry[k] for k in ("prim", "code", "joint", "instance", "attr"))
        digest = fingerprint_digest(key)
        result: dict[str, Any] = {
            "ruleId": entry["code"],
            "message": {"text": entry.get("message") or f"{entry['code']} at {entry['prim']} (gone)"},
            "locations": [{"physicalLocation": {"artifactLocation": {"uri": artifact_uri(entry["file"])}},
                           "logicalLocations": [{"fullyQualifiedName": entry["prim"], "kind": "object"}]}],
            "partialFingerprints": {FINGERPRINT_KEY: f"{digest}:{seen[(entry['file'], key)]}"},
            "baselineState": "absent",
            "properties": {"rule": entry.get("rule")},
        }
        seen[(entry["file"], key)] += 1
        if entry["code"] in rule_index:
            result["ruleIndex"] = rule_index[entry["code"]]
        out.append(result)
    return out


#: Result fields in ``properties`` beside rule, time and data, when set.
_OPTIONAL = ("attr", "joint", "layer", "instance")


def _result_texts(batch: FindingBatch, rule_index: dict[str, int], artifact_index: dict[str, int],
                  fingerprints: list[str], states: list[str] | None) -> list[str]:
    """The text of every finding's :func:`_result` in the document, from the columns:
    one skeleton per shape (whether a finding has a joint location, an instance
    location, and which optional properties), filled for the findings of that shape."""
    columns: list[list] = []

    def slot(values: list) -> Slot:
        columns.append(values)
        return Slot(len(columns) - 1)

    prim = slot(batch.prim)
    name = slot([p.rsplit("/", 1)[-1] or "/" for p in batch.prim])
    message, time = slot(batch.messages), slot(batch.times())
    fingerprint = {FINGERPRINT_KEY: slot(fingerprints)}
    state = {"baselineState": slot(states)} if states is not None else {}
    data = {key: slot(values) for key, values in batch.data.items()}
    optional = {key: batch.column(key) for key in _OPTIONAL if getattr(batch, key) is not None}
    properties = {key: slot(values) for key, values in optional.items()}
    joints = optional.get("joint", [None] * len(batch))
    joint = instance = None  # the logical locations of a joint and an instance
    if "joint" in optional:
        joint = {"fullyQualifiedName": slot([f"{p}.joints[{j}]" for p, j in zip(batch.prim, joints)]),
                 "name": slot([j.rsplit("/", 1)[-1] if j else None for j in joints]), "kind": "member", "parentIndex": 0}
    if "instance" in optional:
        members = [f"{a or 'instances'}[{i}]" for a, i in zip(batch.column("attr"), batch.instances())]
        instance = {"fullyQualifiedName": slot([f"{p}.{m}" for p, m in zip(batch.prim, members)]), "name": slot(members),
                    "kind": "member", "parentIndex": 0}
    shapes: dict[tuple, list[int]] = {}
    for i, shape in enumerate(zip([bool(j) for j in joints], *([v is not None for v in values] for values in optional.values()))):
        shapes.setdefault(shape, []).append(i)
    out: list[str] = [""] * len(batch)
    for (has_joint, *present), rows in shapes.items():
        kept = {key: value for (key, value), is_set in zip(properties.items(), present) if is_set}
        logical = [{"fullyQualifiedName": prim, "name": name, "kind": "object"}]
        logical += [joint] if has_joint else []
        logical += [instance] if "instance" in kept else []
        result: dict[str, Any] = {
            "ruleId": batch.code,
            "level": _LEVEL[batch.severity],
            "message": {"text": message},
            "locations": [
                {
                    "physicalLocation": {
                        "artifactLocation": {"uri": artifact_uri(batch.file), "index": artifact_index[batch.file]}
                    },
                    "logicalLocations": logical,
                }
            ],
            "partialFingerprints": fingerprint,
            **state,
            "properties": {"rule": batch.rule, "time": time, "data": data, **kept},
        }
        if batch.code in rule_index:
            result["ruleIndex"] = rule_index[batch.code]
        if SUPPRESSED_BY in batch.data:
            result["suppressions"] = [_suppression(data[SUPPRESSED_BY], data[SUPPRESSION])]
        picked = columns if len(rows) == len(batch) else [[column[i] for i in rows] for column in columns]
        for i, text in zip(rows, fill(STDLIB, result, picked, len(rows), 2, " " * 8)):
            out[i] = text
    return out


def render_sarif(report: CheckReport, rules: Sequence[RuleLike], version: str | None = None,
                 show_suppressed: bool = False, baseline: Comparison | None = None) -> str:
    """The report as SARIF 2.1.0 JSON text (ends with a newline): ``json.dumps`` of
    :func:`sarif_log` with ``indent=2``, its results written from the findings' columns."""
    if version is None:
        from usd_xform import __version__ as version
    findings = _shown(report, show_suppressed)
    rule_index, artifact_index = _indices(report, rules, findings)
    fingerprints = dict(zip(map(id, findings.batches), findings.scatter(partial_fingerprints(findings))))
    states = {id(batch): rows for batch, rows in zip(findings.batches, findings.scatter(_states(baseline, findings)))
              if any(state is not None for state in rows)}
    texts = findings.in_order(lambda batch: _result_texts(batch, rule_index, artifact_index, fingerprints[id(batch)],
                                                          states.get(id(batch))))
    texts += [json.dumps(result, indent=2).replace("\n", "\n        ") for result in _absent_results(baseline, rule_index)]
    document = json.dumps(_log(report, rules, version, Slot(0), findings), indent=2)
    results = "[\n        " + ",\n        ".join(texts) + "\n      ]" if texts else "[]"
    return document.replace(_encode(Slot(0)), results, 1) + "\n"


def _encode(slot: Slot) -> str:
    return json.dumps(slot)
