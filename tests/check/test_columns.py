"""Findings as columns: the renderers write, from the columns, the bytes that the
materialized findings give through pydantic's dump and the per-finding renderers,
on every corpus file, every rule's bad stage and stages that flood each rule."""

from __future__ import annotations

import json
import pickle
import sys
from pathlib import Path

import pytest

from usd_xform.check import CheckOptions, check_file, check_paths
from usd_xform.check.rules import all_rules
from usd_xform.report import CheckReport, FileReport, Finding, render_json, render_sarif, render_text
from usd_xform.report.columns import Findings
from usd_xform.report.sarif import sarif_log
from usd_xform.report.text import GROUP_HEAD, format_file, format_finding, render_summary

from tests.conftest import corpus_params
from .cases import CASES, xform

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
from bench_read import build  # noqa: E402

ALL = CheckOptions(select=["ALL"])


def _reference_text(report: CheckReport) -> str:
    """The text report as it was written finding by finding (``format_finding``)."""
    lines, groups = [], {}
    for finding in report.findings:
        ancestor = finding.data.get("ancestor") if finding.rule == "sheared-world" else None
        if ancestor is None:
            lines.append(format_finding(finding))
            continue
        group = groups.setdefault((finding.file, ancestor), [])
        group.append(finding)
        if len(group) <= GROUP_HEAD:
            lines.append(format_finding(finding))
    for (file, ancestor), group in groups.items():
        if len(group) > GROUP_HEAD:
            lines.append(f"{format_file(file)}: ... and {len(group) - GROUP_HEAD} more sheared-world under {ancestor}")
    return "\n".join([*lines, *([""] if lines else []), render_summary(report)]) + "\n"


def _old_sort_key(f: Finding) -> tuple:
    return (f.prim, f.joint or "", float("-inf") if f.time is None else f.time, f.code, f.attr or "",
            float("inf") if f.instance is None else f.instance)


def assert_renders_as_materialized(files: list[FileReport], checked: bool = True) -> CheckReport:
    """Every rendering of ``files`` from the columns equals the materialized findings'
    one, also after a pickle round trip (the isolated worker's answer) and for the
    same findings given as a list of ``Finding`` objects; ``checked`` files are in the
    order of the engine's sort key as it was (a finding at a time)."""
    rules = all_rules()
    report = CheckReport.of(files)
    json_text = report.model_dump_json(indent=2) + "\n"
    sarif_text = json.dumps(sarif_log(report, rules, "9.9"), indent=2) + "\n"
    text = _reference_text(report)
    as_objects = CheckReport.of([r.model_copy(update={"findings": list(r.findings)}) for r in files])
    for candidate in (report, pickle.loads(pickle.dumps(report)), as_objects):
        assert render_json(candidate) == json_text
        assert render_json(candidate, indent=None) == report.model_dump_json() + "\n"
        assert render_sarif(candidate, rules, "9.9") == sarif_text
        assert render_text(candidate) == text
    for file in files if checked else ():
        findings = list(file.findings)
        assert findings == sorted(findings, key=_old_sort_key)
    assert CheckReport.model_validate_json(json_text).model_dump_json(indent=2) + "\n" == json_text
    return report


@pytest.mark.parametrize("path", corpus_params())
def test_corpus_renders_as_materialized(path):
    assert_renders_as_materialized([check_file(path), check_file(path, ALL)])


@pytest.mark.parametrize("case", CASES, ids=[c.slug for c in CASES])
def test_rule_stages_render_as_materialized(case, write_usda):
    bad = check_file(write_usda("bad.usda", case.bad), ALL)
    assert bad.findings
    assert_renders_as_materialized([bad, check_file(write_usda("clean.usda", case.clean), ALL)])


def _flood_usda(count: int) -> str:
    """``count`` prims of each flooding kind: sheared locals, reflections, zero scales,
    non-unit orients, euler flips (also incompatible with XformCommonAPI), rotated
    children of a non-uniform scale, a prototype with the same under instances, and
    names and values that the two JSON encoders write differently (UTF-8, tiny and
    huge floats)."""
    kinds = [
        'matrix4d xformOp:transform = ((1, 0.5, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))\n'
        'uniform token[] xformOpOrder = ["xformOp:transform"]',
        'float3 xformOp:scale = (-1e-5, 1, 1)\nuniform token[] xformOpOrder = ["xformOp:scale"]',
        'float3 xformOp:scale = (0, 1, 1)\nuniform token[] xformOpOrder = ["xformOp:scale"]',
        'quatf xformOp:orient = (2, 0.1, 0, 0)\nuniform token[] xformOpOrder = ["xformOp:orient"]',
        'float3 xformOp:rotateXYZ.timeSamples = { 0: (0, 0, 0), 1: (0, 0, 350), 2: (1e-7, 0, 0) }\n'
        'double3 xformOp:translate = (1, 2, 3)\n'
        'uniform token[] xformOpOrder = ["xformOp:rotateXYZ", "xformOp:translate"]',
    ]
    rotated = 'float3 xformOp:rotateXYZ = (0, 0, 30)\nuniform token[] xformOpOrder = ["xformOp:rotateXYZ"]'
    body = "".join(xform(f"k{k}_{i}", kind) for i in range(count) for k, kind in enumerate(kinds))
    children = "".join(xform(f"r{i}", rotated) for i in range(count))
    body += xform("Stretched", 'float3 xformOp:scale = (1, 3, 1)\nuniform token[] xformOpOrder = ["xformOp:scale"]',
                  children + xform("Ünïcødé", rotated))
    proto = xform("Proto", "", "".join(xform(f"p{k}", kind) for k, kind in enumerate(kinds)))
    instances = "".join(
        f'def Xform "Inst{i}" (\n    instanceable = true\n    references = </Proto>\n)\n{{\n}}\n' for i in range(7))
    return body + proto + instances


def test_generated_floods_render_as_materialized(write_usda, tmp_path):
    flood = write_usda("flood % é.usda", _flood_usda(40))
    report = assert_renders_as_materialized([check_file(flood, ALL), check_file(flood)])
    assert not report.summary.errors
    rules = set(report.summary.by_rule)
    assert {"sheared-local", "sheared-world", "negative-determinant", "singular", "non-unit-quaternion",
            "euler-discontinuity", "xform-common-api-incompatible"} <= rules
    assert any("instances" in f.data for f in report.findings)  # folded per prototype
    build(str(tmp_path / "mixed.usdc"), 3000)
    mixed = check_file(tmp_path / "mixed.usdc")
    assert mixed.findings
    assert_renders_as_materialized([mixed, check_file(flood)])


def test_isolated_workers_answer_the_in_process_report(write_usda):
    files = [write_usda(f"f{i}.usda", _flood_usda(5 + i)) for i in range(3)]
    here = check_paths(files, ALL)
    isolated = check_paths(files, ALL, jobs=2)
    assert render_json(isolated) == render_json(here)
    assert render_sarif(isolated, all_rules()) == render_sarif(here, all_rules())
    assert render_text(isolated) == render_text(here)


def test_findings_is_a_sequence_of_findings(write_usda):
    report = check_file(write_usda("f.usda", _flood_usda(2)), ALL)
    findings = report.findings
    assert isinstance(findings, Findings)
    listed = list(findings)
    assert len(listed) == len(findings) == report.model_dump()["findings"].__len__()
    assert findings[0] == listed[0] and findings[-1] == listed[-1] and findings[1:3] == listed[1:3]
    assert findings == listed and findings != listed[1:]
    assert FileReport(file=report.file, findings=[f.model_dump() for f in listed]).findings == listed
    listed[0].message = "edited"  # a made finding is a copy of its row
    assert findings[0].message != "edited"


def test_values_the_encoders_write_differently_render_as_materialized():
    odd = "tab\t nl\n quote\" back\\ é ✓ \u2028 \x7f \x00 %s %d {}"
    values = [1e16, 1e-5, -9.999999747378752e-6, float("nan"), float("inf"), float("-inf"), -0.0, 2**70, True, None,
              {"nested": [1.5, {"x": []}], "empty": {}}, [], {}, [[1.0, 2.0], []], odd]
    findings = [
        Finding(file=f"%s {odd}.usda", prim=f"/W/é{i}", rule="sheared-world", code="XF002", severity="warning",
                time=None if i % 3 else float(i) / 7, message=f"{odd} {i}",
                data={"value": value, "ancestor": "/W" if i % 2 else None, "name": odd},
                joint=None if i % 4 else odd, attr=None if i % 5 else "xformOp:transform",
                layer=None if i % 5 else odd, instance=None if i % 6 else i)
        for i, value in enumerate(values * 2)
    ]
    report = FileReport(file=f"%s {odd}.usda", findings=findings)
    assert isinstance(report.findings, Findings) and len(report.findings.batches) == 1
    assert_renders_as_materialized([report, FileReport(file="b.usda", findings=findings[3:9])], checked=False)


@pytest.mark.parametrize("positions", [[], [0], [1, 0], [0, 2, 3]], ids=["none", "first", "reversed", "some"])
def test_a_selection_of_the_findings_renders_only_those(write_usda, positions):
    # what --fix keeps (the findings not fixed) is a take of the engine's findings
    report = check_file(write_usda("f.usda", _flood_usda(2)), ALL)
    for findings in (report.findings, Findings.of(list(report.findings)[:4])):
        kept = findings.take(positions)
        assert list(kept) == [list(findings)[k] for k in positions]
        rendered = assert_renders_as_materialized([report.model_copy(update={"findings": kept})], checked=False)
        assert len(json.loads(render_json(rendered))["findings"]) == len(positions)


def test_fixed_findings_are_not_rendered(write_usda, tmp_path):
    bad = write_usda("q.usda", xform("Spin", 'quatf xformOp:orient = (2, 0, 0, 0)\nuniform token[] xformOpOrder = ["xformOp:orient"]'))
    from usd_xform.check.engine import FixOptions

    report = check_file(bad, CheckOptions(), FixOptions(mode="output", output=str(tmp_path / "q.fixed.usda")))
    assert [f.code for f in report.fixed] == ["XF006"] and not report.findings
    assert json.loads(render_json(CheckReport.of([report])))["findings"] == []
