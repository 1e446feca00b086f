"""usd-xform's rules in NVIDIA's validator: the real ``nvidia_usd_validate`` CLI, in
subprocesses, finds the ``UsdXform`` category through the entry point and reports what
``usd-xform check`` reports."""

from __future__ import annotations

import importlib.metadata
import json
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest

from tests.conftest import CORPUS
from usd_xform.check import all_rules, hosted

from .conftest import check_json, check_keys

CLI = Path(sys.executable).with_name("nvidia_usd_validate")
SEVERITIES = {"error": "FAILURE", "warning": "WARNING", "info": "INFO"}


def validate(asset: Path, tmp_path: Path, *extra: str, python: str | None = None) -> list[dict]:
    """The issues of one CLI run over ``asset`` (a file or a folder), from its JSON output;
    ``python`` runs the CLI's main from that code instead of the console script."""
    out_json = tmp_path / f"nvidia-{len(list(tmp_path.glob('nvidia-*.json')))}.json"
    args = ["--no-init-rules", "-c", "UsdXform", "--json-output", str(out_json), *extra, str(asset)]
    command = [str(CLI), *args] if python is None else [sys.executable, "-c", python, *args]
    run = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert run.returncode in (0, 1), run.stderr  # 1: issues found
    assert "Traceback" not in run.stderr, run.stderr
    report = json.loads(out_json.read_text())
    return [dict(issue, checker=group["rule"]["name"] if group["rule"] else None)
            for group in report["rules"] for issue in group["issues"]]


def issue_keys(issues: list[dict]) -> Counter:
    """``(slug, prim, severity, message)`` of each issue of a usd-xform checker, counted."""
    by_class = {f"UsdXform{hosted.host_name(r)}": r.slug for r in all_rules()}
    return Counter((by_class[i["checker"]], i["at"]["path"], i["severity"], i["message"]) for i in issues)


def expected_keys(findings: list[dict]) -> Counter:
    """The findings of ``usd-xform check`` as :func:`issue_keys` counts issues."""
    return Counter((k[1], k[2], SEVERITIES[k[3]], k[5]) for k in check_keys(findings, file=False, layer=False).elements())


def test_entry_point_names_the_plugin():
    (entry,) = [e for e in importlib.metadata.entry_points(group="omni.asset_validator") if e.name == "usd-xform"]
    assert entry.value == "usd_xform.nvidia:plugin"


def test_one_checker_per_rule_in_the_usd_xform_category(tmp_path):
    run = subprocess.run([str(CLI), "--help"], capture_output=True, text=True, timeout=300)
    listed = set(run.stdout.split())
    assert {f"UsdXform{hosted.host_name(r)}" for r in all_rules()} <= listed
    assert "UsdXform" in listed


def test_defective_stages_give_the_findings_of_check(defective, tmp_path):
    folder = defective[0].parent
    issues = validate(folder, tmp_path)
    assert all(i["checker"] for i in issues)
    expected = expected_keys(check_json([folder]))  # the folder: the sublayers are assets there too
    assert {k[0] for k in expected} == {r.slug for r in all_rules()}
    assert issue_keys(issues) == expected
    safe = {r.slug for r in all_rules() if r.fix.value == "safe"}
    by_class = {f"UsdXform{hosted.host_name(r)}": r.slug for r in all_rules()}
    assert {by_class[i["checker"]] for i in issues if i["suggestion"]} == safe
    assert all(i["suggestion"] for i in issues if by_class[i["checker"]] in safe)


def test_one_file_and_the_attribute_issues_are_at(defective, tmp_path):
    layered = next(p for p in defective if p.name == "layered.usda")
    issues = validate(layered, tmp_path)
    assert issue_keys(issues) == expected_keys(check_json([layered]))
    orient = [i["at"] for i in issues if i["checker"] == "UsdXformNonUnitQuaternion"]
    assert orient and all(at == {"type": "PROPERTY", "path": "/Spin", "name": "xformOp:orient"} for at in orient)


@pytest.mark.corpus
def test_corpus_findings_are_those_of_check(corpus, tmp_path):
    issues = validate(CORPUS, tmp_path)
    unopened = [i for i in issues if i["checker"] is None]  # the validator's own walk tries folders named *.usd
    assert all("Failed to Open" in i["message"] and Path(i["message"].split('"')[1]).is_dir() for i in unopened)
    expected = expected_keys(check_json([CORPUS]))
    assert sum(expected.values()) > 100
    assert issue_keys([i for i in issues if i["checker"]]) == expected


def test_fix_applies_the_safe_fixes_in_the_layer_holding_the_opinion(defective, tmp_path):
    src = tmp_path / "fix"
    shutil.copytree(defective[0].parent, src)
    layered, strong, base = src / "layered.usda", src / "strong.usda", src / "base.usda"
    untouched = base.read_text()
    before = Counter(f["rule"] for f in check_json([layered]))
    assert before["non-unit-quaternion"] == 2 and before["op-order-missing-op"] == 1
    validate(layered, tmp_path, "--fix")
    after = Counter(f["rule"] for f in check_json([layered]))
    assert after == Counter({k: v for k, v in before.items() if k not in ("non-unit-quaternion", "op-order-missing-op")})
    assert "(0, 0, 3, 0)" not in strong.read_text() and base.read_text() == untouched
    assert "xformOp:rotateX" not in layered.read_text()


def test_works_when_omni_asset_validator_was_imported_first(defective, tmp_path):
    layered = next(p for p in defective if p.name == "layered.usda")
    first = "import sys, omni.asset_validator\nfrom usd_validation_nvidia import cli_main\nsys.argv[0] = 'v'\ncli_main(sys.argv[1:])"
    assert issue_keys(validate(layered, tmp_path, python=first)) == expected_keys(check_json([layered]))
