"""Text, JSON and SARIF renderings of check reports."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest

from usd_xform.report import Checked, CheckReport, FileReport, Finding, Severity, render_json, render_sarif, render_text
from usd_xform.report.sarif import artifact_uri

SCHEMA = Path("/work/shared/schemas/sarif-schema-2.1.0.json")


class _Rule:
    def __init__(self, code, slug, severity):
        self.code, self.slug, self.severity = code, slug, severity
        self.summary = f"{slug} summary"
        self.doc = f"## What it does\nFinds {slug}.\n\n## Why is this bad?\nBecause."

    def metadata(self):
        return {"code": self.code, "slug": self.slug, "fix": "none"}


RULES = [_Rule("XF002", "sheared-world", Severity.WARNING), _Rule("XF003", "negative-determinant", Severity.ERROR)]


def _finding(prim, rule="negative-determinant", code="XF003", severity=Severity.ERROR, **kw):
    return Finding(file=kw.pop("file", "a.usda"), prim=prim, rule=rule, code=code, severity=severity,
                   message=kw.pop("message", "det -1"), **kw)


def _report():
    sheared = [
        _finding(f"/A/c{i}", "sheared-world", "XF002", Severity.WARNING, data={"ancestor": "/A"}, time=float(i))
        for i in range(5)
    ]
    files = [
        FileReport(file="a.usda", findings=[_finding("/R", time=None, attr="xformOp:transform", layer="a.usda"), *sheared],
                   checked=Checked(prims=1200, joints=0, instances=1_000_000, time_samples=48)),
        FileReport(file="dir with space/b.usdc", findings=[
            _finding("/Skel", joint="Hips/LLeg", attr="bindTransforms", time=2.5, file="dir with space/b.usdc"),
            _finding("/Inst", attr="scales", instance=7, time=1.0, file="dir with space/b.usdc")],
            checked=Checked(prims=4, joints=88, instances=0, time_samples=1)),
        FileReport(file="missing.usda", error="no such file"),
    ]
    return CheckReport.of(files)


def test_text_one_line_per_finding_groups_sheared_world_and_summarizes():
    text = render_text(_report())
    lines = text.splitlines()
    assert lines[0] == "a.usda: /R: XF003 negative-determinant: det -1"
    assert "a.usda: /A/c1 @1: XF002 sheared-world: det -1" in lines
    assert not any("/A/c3" in line for line in lines)
    assert "a.usda: ... and 2 more sheared-world under /A" in lines
    assert "dir with space/b.usdc: /Skel (joint Hips/LLeg) @2.5: XF003 negative-determinant: det -1" in lines
    assert "dir with space/b.usdc: /Inst (instance 7) @1: XF003 negative-determinant: det -1" in lines
    assert not any("no such file" in line for line in lines)
    summary = lines[lines.index("Checked 3 files: 3 error(s), 5 warning(s), 0 info; 1 file(s) could not be read"):]
    assert summary[1] == "  checked 1,204 prims, 88 joints, 1,000,000 instances, 49 time samples"
    assert summary[2] == "  negative-determinant: 3, sheared-world: 5"


def test_text_shows_an_empty_check():
    text = render_text(CheckReport.of([FileReport(file="empty.usda")]))
    assert text == "Checked 1 file: 0 error(s), 0 warning(s), 0 info\n  checked 0 prims, 0 joints, 0 instances, 0 time samples\n"


def test_json_has_findings_and_summary():
    data = json.loads(render_json(_report()))
    assert set(data) == {"findings", "summary"}
    assert len(data["findings"]) == 8
    assert data["findings"][0] == {
        "file": "a.usda", "prim": "/R", "rule": "negative-determinant", "code": "XF003", "severity": "error",
        "time": None, "message": "det -1", "data": {}, "joint": None, "attr": "xformOp:transform", "layer": "a.usda",
        "instance": None,
    }
    assert data["findings"][-1]["instance"] == 7
    assert data["summary"]["by_severity"] == {"error": 3, "warning": 5, "info": 0}
    assert data["summary"]["by_rule"] == {"negative-determinant": 3, "sheared-world": 5}
    assert data["summary"]["checked"] == {"prims": 1204, "joints": 88, "instances": 1_000_000, "time_samples": 49}
    assert data["summary"]["errors"] == [{"file": "missing.usda", "message": "no such file"}]
    assert CheckReport.model_validate(data).findings[1].time == 0.0


def test_sarif_validates_against_the_schema_and_carries_locations():
    log = json.loads(render_sarif(_report(), RULES, version="9.9"))
    jsonschema.validate(log, json.loads(SCHEMA.read_text()))
    run = log["runs"][0]
    assert [r["id"] for r in run["tool"]["driver"]["rules"]] == ["XF002", "XF003"]
    assert run["tool"]["driver"]["rules"][1]["help"]["markdown"].startswith("## What it does")
    assert run["properties"]["checked"] == {"prims": 1204, "joints": 88, "instances": 1_000_000, "time_samples": 49}
    inst = run["results"][-1]
    assert inst["properties"]["instance"] == 7
    assert inst["locations"][0]["logicalLocations"][1]["fullyQualifiedName"] == "/Inst.scales[7]"
    skel = run["results"][-2]
    assert skel["ruleId"] == "XF003" and skel["ruleIndex"] == 1 and skel["level"] == "error"
    loc = skel["locations"][0]
    assert loc["physicalLocation"]["artifactLocation"]["uri"] == "dir%20with%20space/b.usdc"
    assert [l["fullyQualifiedName"] for l in loc["logicalLocations"]] == ["/Skel", "/Skel.joints[Hips/LLeg]"]
    assert skel["properties"]["time"] == 2.5 and skel["properties"]["attr"] == "bindTransforms"
    assert run["results"][1]["level"] == "warning"
    assert run["invocations"][0]["executionSuccessful"] is False
    assert [a["location"]["uri"] for a in run["artifacts"]] == ["a.usda", "dir%20with%20space/b.usdc", "missing.usda"]


@pytest.mark.parametrize("path, uri", [("x/y.usda", "x/y.usda"), ("/abs/p q.usd", "file:///abs/p%20q.usd")])
def test_artifact_uri(path, uri):
    assert artifact_uri(path) == uri


def test_worst_severity():
    assert _report().worst() is Severity.ERROR
    assert CheckReport.of([FileReport(file="x")]).worst() is None
