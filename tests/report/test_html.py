"""The HTML reports: what they draw (against usd-core's matrices), how they group and cap,
what they escape, and the CLI's --format html / --report FILE."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom, UsdSkel

from tests.report.html_stages import HOSTILE_FILE, HOSTILE_TOKEN, write_problems, write_rig, write_targets
from usd_xform.check import check_file
from usd_xform.check.matrices import finding_matrices
from usd_xform.check.rules import all_rules
from usd_xform.report import CheckReport, Finding, Severity
from usd_xform.report import html as check_html
from usd_xform.report.html import render_html

CLI = [sys.executable, "-m", "usd_xform"]
MATRIX_RULES = {"sheared-local", "sheared-world", "negative-determinant", "singular", "non-finite", "projective-matrix"}


class _Tags(HTMLParser):
    """The tags, attributes and script/style bodies of a page."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[str] = []
        self.attrs: list[tuple[str, str, str | None]] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        self.attrs += [(tag, k, v) for k, v in attrs]


def parse(page: str) -> _Tags:
    parser = _Tags()
    parser.feed(page)
    return parser


@pytest.fixture(scope="module")
def problems(tmp_path_factory) -> Path:
    return write_problems(tmp_path_factory.mktemp("html") / HOSTILE_FILE)


@pytest.fixture(scope="module")
def checked(problems):
    return CheckReport.of([check_file(problems)])


def _usd_core_matrix(stage: Usd.Stage, f: Finding) -> np.ndarray:
    """The finding's matrix by other usd-core routes than finding_matrices takes."""
    code = Usd.TimeCode.Default() if f.time is None else Usd.TimeCode(f.time)
    prim = stage.GetPrimAtPath(f.prim)
    if f.joint is None:
        xf = UsdGeom.Xformable(prim)
        if f.rule == "sheared-world":
            return np.array(xf.ComputeLocalToWorldTransform(code))
        return np.array(xf.GetLocalTransformation(code))
    cache = UsdSkel.Cache()
    if prim.IsA(UsdSkel.Animation):
        skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/Rig/Skel"))
        query = cache.GetSkelQuery(skel)
        joints = [str(j) for j in skel.GetJointsAttr().Get()]
        return np.array(query.ComputeJointLocalTransforms(code)[joints.index(f.joint)])
    skel = UsdSkel.Skeleton(prim)
    joints = [str(j) for j in skel.GetJointsAttr().Get()]
    attr = skel.GetBindTransformsAttr() if f.attr == "bindTransforms" else skel.GetRestTransformsAttr()
    return np.array(attr.Get()[joints.index(f.joint)])


def test_every_matrix_finding_gets_the_matrix_usd_core_computes(problems, checked):
    matrix_findings = [f for f in checked.findings if f.rule in MATRIX_RULES]
    assert {f.rule for f in matrix_findings} == MATRIX_RULES
    assert {(f.prim, f.attr) for f in matrix_findings if f.joint} == {
        ("/Rig/Skel", "bindTransforms"), ("/Rig/Skel", "restTransforms"), ("/Rig/Anim", "scales")}
    got = finding_matrices(matrix_findings)
    stage = Usd.Stage.Open(str(problems))
    for f, M in zip(matrix_findings, got):
        assert M is not None and M.shape == (4, 4), f
        np.testing.assert_allclose(M, _usd_core_matrix(stage, f), atol=1e-6, equal_nan=True, err_msg=str(f))
    others = [f for f in checked.findings if f.rule not in MATRIX_RULES]
    assert finding_matrices(others) == [None] * len(others)


def test_findings_of_a_file_that_no_longer_opens_have_no_matrix(tmp_path, checked):
    moved = [f.model_copy(update={"file": str(tmp_path / "gone.usda")}) for f in checked.findings[:3]]
    assert finding_matrices(moved) == [None, None, None]


def _sections(page: str) -> dict[str, str]:
    parts = re.split(r"(?=<section id=')", page)
    return {re.match(r"<section id='([^']+)'", p).group(1): p for p in parts if p.startswith("<section id='")}


def test_the_page_has_the_summary_first_then_each_rule_with_its_pictures(checked):
    page = render_html(checked, all_rules(), matrices=finding_matrices)
    sections = _sections(page)
    assert list(sections)[0] == "summary"
    assert page.index("id='summary'") < page.index("id='rule-")
    # errors before warnings before info
    order = [name[5:] for name in sections if name.startswith("rule-")]
    severity = {f.rule: f.severity.rank for f in checked.findings}
    assert [severity[r] for r in order] == sorted((severity[r] for r in order), reverse=True)
    for rule in MATRIX_RULES | {"non-unit-quaternion"}:
        section = sections[f"rule-{rule}"]
        count = sum(1 for f in checked.findings if f.rule == rule)
        assert section.count('class="frame"') == 2 * count, rule  # as authored + what the fix makes
        assert section.count('class="matrix"') >= count
        assert "matrix not available" not in section
    assert 'class="frame"' not in sections["rule-unknown-op-token"]
    # the shear is named on the drawing, and the fix's frame is orthogonal
    sheared = sections["rule-sheared-local"]
    assert "shear 26.6\u00b0" in sheared and "orthogonal" in sheared
    assert "reflected" in sections["rule-negative-determinant"]
    assert "singular (flat)" in sections["rule-singular"]
    assert "not finite" in sections["rule-non-finite"]
    # grouped by cause: the ancestor of the inherited shear, the attribute elsewhere
    assert "inherited from /World" in sections["rule-sheared-world"]
    assert "<h3>xformOp:transform" in sheared and "<h3>bindTransforms" in sheared
    # the rule's summary and the counts per rule
    assert all_rules()[0].summary in page


def _hostile_strings_absent(page: str) -> None:
    assert HOSTILE_TOKEN not in page and HOSTILE_FILE not in page
    tags = parse(page)
    assert "script" not in tags.tags and "img" not in tags.tags and "b" not in tags.tags
    assert not [a for a in tags.attrs if a[1].startswith("on")]


def test_strings_from_the_file_are_escaped(problems, checked):
    page = render_html(checked, all_rules(), matrices=finding_matrices)
    _hostile_strings_absent(page)
    text = re.sub(r"<wbr>|<span class='nw'>|</span>", "", page)  # the line-break markup around words
    assert "xformOp:bogus&lt;script&gt;alert(&#x27;token&#x27;)&lt;/script&gt;&amp;amp;&quot;q&quot;" in text
    assert "report &lt;b&gt;&amp;amp; &#x27;x&#x27;&gt;.usda" in text  # the file, as the layer of findings too
    assert any(f.layer and "<b>" in f.layer for f in checked.findings)


def test_the_page_loads_nothing_and_runs_nothing(checked):
    page = render_html(checked, all_rules(), matrices=finding_matrices)
    tags = parse(page)
    assert "script" not in tags.tags and "link" not in tags.tags and "iframe" not in tags.tags
    refs = [(tag, k, v) for tag, k, v in tags.attrs if k in ("src", "href", "xlink:href", "action")]
    assert all(v.startswith("#") for _, _, v in refs), refs
    assert set(re.findall(r"https?://[^\s\"'<>]+", page)) == {"http://www.w3.org/2000/svg"}
    assert "default-src 'none'" in page


class _LaterFinding(Finding):
    """A Finding as a later version may have it (a new field)."""

    instance: int | None = None


def test_new_finding_fields_and_data_keys_are_shown_without_changes():
    findings = [
        _LaterFinding(file="a.usda", prim=f"/P/I{i}", rule="instancer-something", code="XF099", severity=Severity.ERROR,
                      message="bad <instance>", data={"counts": [1, 2.5], "what": "x<y", "nested": {"k": 0.125}},
                      instance=7 + i)
        for i in range(3)
    ]
    page = render_html(CheckReport.of([]).model_copy(update={"findings": findings}))
    assert "<th>instance</th>" in page and "<td><span class='mono'>9</span></td>" in page
    assert "[1, 2.5]" in page and "x&lt;y" in page and "{k: 0.125}" in page and "bad &lt;instance&gt;" in page


def test_a_matrix_carried_in_the_data_is_drawn_without_a_lookup():
    M = [[1, 0.4, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    f = Finding(file="a.usda", prim="/P", rule="some-new-rule", code="XF099", severity=Severity.WARNING,
                message="m", data={"matrix": M})
    page = render_html(CheckReport(findings=[f]))
    assert page.count('class="frame"') == 2 and "shear 21.8\u00b0" in page


def test_a_100k_finding_report_is_capped_grouped_and_says_so():
    sheared = np.array([[1, 0.5, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)
    findings = [
        Finding(file="big.usdc", prim=f"/Root/G{i % 50}/P{i}", rule="sheared-world", code="XF002",
                severity=Severity.WARNING, message="world matrix is sheared", data={"ancestor": f"/Root/G{i % 50}"},
                time=None)
        for i in range(90_000)
    ] + [
        Finding(file="big.usdc", prim=f"/Other/P{i}", rule="unused-op", code="XF012", severity=Severity.INFO,
                message="unused", attr="xformOp:translate:extra")
        for i in range(10_000)
    ]
    report = CheckReport(findings=findings)
    asked = []

    def lookup(batch):
        asked.append(len(batch))
        return [sheared] * len(batch)

    start = time.perf_counter()
    page = render_html(report, matrices=lookup)
    elapsed = time.perf_counter() - start
    assert asked == [min(check_html.DRAWN_TOTAL, 50 * check_html.DRAWN_PER_GROUP)]  # one batched lookup
    assert page.count('class="frame"') == 2 * asked[0]
    rows = page.count("<tr>")
    assert rows <= check_html.LISTED_TOTAL + 200
    assert "more finding(s) of this group are not listed" in page
    assert f"{asked[0]} of 90000 matrix finding(s) are drawn" in page
    assert len(page) < 20_000_000 and elapsed < 60, (len(page), elapsed)


# -- the CLI ----------------------------------------------------------------------


def _cli(*args, cwd=None):
    return subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True, cwd=cwd)


def test_check_writes_the_html_report_atomically_and_keeps_its_exit_status(problems, tmp_path):
    out = tmp_path / "report.html"
    out.write_text("old")
    result = _cli("check", problems, "--report", out)
    assert result.returncode == 1 and result.stdout == ""  # findings at error: exit 1, report in the file
    page = out.read_text()
    assert page.startswith("<!DOCTYPE html>") and 'class="frame"' in page
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.html"]  # no work file left
    _hostile_strings_absent(page)
    stdout = _cli("check", problems, "--format", "html")
    assert stdout.returncode == 1 and stdout.stdout.startswith("<!DOCTYPE html>")
    as_json = _cli("check", problems, "--format", "json", "--report", tmp_path / "r.json")
    assert json.loads((tmp_path / "r.json").read_text())["summary"]["findings"] > 10 and as_json.stdout == ""


def test_check_html_with_fixes_lists_what_was_fixed(problems, tmp_path):
    result = _cli("check", problems, "--fix", "-o", tmp_path / "fixed.usda", "--report", tmp_path / "r.html")
    assert result.returncode == 1, result.stderr
    page = (tmp_path / "r.html").read_text()
    assert "<section id='fixed'>" in page and "non-unit-quaternion" in _sections(page)["fixed"]


def test_check_o_without_fix_says_where_the_report_goes(problems, tmp_path):
    result = _cli("check", problems, "--format", "html", "-o", tmp_path / "report.html")
    assert result.returncode == 2 and not (tmp_path / "report.html").exists()
    assert result.stderr.strip().splitlines() == [
        "usd-xform check: -o/--overlay/--in-place/--unsafe-fixes need --fix (they say where the fixed layer goes); "
        "the report goes to standard output or to --report FILE"
    ]


def test_a_report_into_a_missing_directory_is_a_one_line_error(problems, tmp_path):
    result = _cli("check", problems, "--report", tmp_path / "nowhere" / "r.html")
    assert result.returncode == 2
    assert result.stderr.strip() == f"usd-xform check: --report {tmp_path / 'nowhere' / 'r.html'}: directory {tmp_path / 'nowhere'} does not exist"


def test_mirror_report_draws_the_pairs_at_their_bind_positions(tmp_path):
    rig = write_rig(tmp_path / "rig.usda")
    result = _cli("mirror", rig, "-o", tmp_path / "out.usda", "--report", tmp_path / "mirror.html")
    assert result.returncode == 0, result.stderr
    page = (tmp_path / "mirror.html").read_text()
    assert page.count('class="view"') == 3 and "plane face-on" in page
    assert page.count("\u2194") == 3 * 2  # each pair's tooltip in each view
    report = json.loads(_cli("mirror", rig, "--dry-run", "--format", "json").stdout)
    stage = Usd.Stage.Open(str(rig))
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/Rig/Skel"))
    bind = {str(j): np.array(m)[3, :3] for j, m in zip(skel.GetJointsAttr().Get(), skel.GetBindTransformsAttr().Get())}
    for pair in report["rigs"][0]["pairs"]:
        np.testing.assert_allclose(pair["left_position"], bind[pair["left"]])
        np.testing.assert_allclose(pair["right_position"], bind[pair["right"]])


def test_rewrite_report_draws_old_and_new_frames_per_target(problems, tmp_path):
    targets = write_targets(tmp_path / "targets.json")
    result = _cli("rewrite", problems, "--targets", targets, "-o", tmp_path / "out.usda", "--report", tmp_path / "rw.html")
    assert result.returncode == 0, result.stderr
    page = (tmp_path / "rw.html").read_text()
    assert page.count("class='card'") == 2 and page.count('class="frame"') == 4
    assert page.count("old local") >= 4 and "requested world" in page
    _hostile_strings_absent(page)
