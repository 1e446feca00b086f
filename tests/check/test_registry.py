"""The rule registry: stable codes and slugs, docs, discovery, selection, docs/rules.md."""

from __future__ import annotations

from pathlib import Path

import pytest

from usd_xform.check import CheckOptions, all_rules, get_rule, select_rules, selected_rules
from usd_xform.check.docs import rules_markdown
from usd_xform.check.rules import DOC_SECTIONS, FixSafety, Rule, Severity, register
from usd_xform.errors import UsageError

REPO = Path(__file__).resolve().parents[2]

#: Public interface: these codes and slugs never change meaning.
STABLE = {
    "XF001": "sheared-local",
    "XF002": "sheared-world",
    "XF003": "negative-determinant",
    "XF004": "singular",
    "XF005": "non-finite",
    "XF006": "non-unit-quaternion",
    "XF007": "projective-matrix",
    "XF008": "op-order-missing-op",
    "XF009": "misplaced-reset-xform-stack",
    "XF010": "unknown-op-token",
    "XF011": "invert-missing-op",
    "XF012": "unused-op",
    "XF013": "xform-common-api-incompatible",
    "XF014": "euler-discontinuity",
    "XF015": "op-wrong-value-type",
    "XF016": "skel-array-mismatch",
    "XF017": "instancer-array-mismatch",
    "XF018": "instancer-proto-index",
    "XF019": "unresolved-layer",
    "XF020": "asymmetric-pair",
    "XF021": "layer-units-mismatch",
    "XF022": "layer-up-axis-mismatch",
    "XF023": "invalid-stage-metrics",
    "XF024": "unavailable-file-format",
    "XF025": "unused-suppression",
}


def test_codes_and_slugs_are_stable_unique_and_discovered():
    rules = all_rules()
    assert {r.code: r.slug for r in rules} == STABLE
    assert [r.code for r in rules] == sorted(STABLE)
    assert all_rules() == rules  # discovery runs once, no duplicates


@pytest.mark.parametrize("rule", all_rules(), ids=lambda r: r.code)
def test_each_rule_is_documented_and_consistent(rule):
    positions = [rule.doc.index(s) for s in DOC_SECTIONS]
    assert positions == sorted(positions), "sections out of order"
    assert "```usda" in rule.doc
    assert rule.summary and not rule.summary.endswith(".")
    assert isinstance(rule.severity, Severity)
    assert (rule.fix is FixSafety.NONE) == (rule.apply_fix is None)
    assert rule.metadata()["slug"] == rule.slug


def test_fix_safety_of_the_fixable_rules():
    assert {r.slug: r.fix.value for r in all_rules() if r.fix is not FixSafety.NONE} == {
        "sheared-local": "unsafe",
        "non-unit-quaternion": "safe",
        "op-order-missing-op": "safe",
        "euler-discontinuity": "unsafe",
        "layer-units-mismatch": "unsafe",
        "layer-up-axis-mismatch": "unsafe",
        "unused-suppression": "safe",
    }


def test_lookup_by_slug_or_code_and_selection():
    assert get_rule("sheared-local") is get_rule("XF001") is get_rule("xf001")
    assert [r.code for r in select_rules(["singular", "XF001"], ["xf001"])] == ["XF004"]
    assert len(select_rules(None, ["unused-op"])) == len(STABLE) - 1 - len(OFF_BY_DEFAULT)
    with pytest.raises(UsageError, match=r"unknown rule 'sheared'; valid rules: XF001 sheared-local, .*XF023 invalid-stage-metrics"):
        get_rule("sheared")


#: Rules outside the default selection (noise on ordinary assets).
OFF_BY_DEFAULT = {"XF013"}


def test_default_selection_leaves_out_the_noisy_rules():
    assert {r.code for r in all_rules() if not r.default} == OFF_BY_DEFAULT
    default = [r.code for r in select_rules()]
    assert default == sorted(set(STABLE) - OFF_BY_DEFAULT)
    assert [r.code for r in selected_rules(CheckOptions())] == default
    assert [r.code for r in select_rules(["ALL"])] == sorted(STABLE) == [r.code for r in select_rules(["all"])]
    assert [r.code for r in select_rules(extend_select=["XF013"])] == sorted(STABLE)
    assert [r.code for r in select_rules(["XF001"], extend_select=["xform-common-api-incompatible"])] == ["XF001", "XF013"]
    assert [r.code for r in select_rules(["XF013"])] == ["XF013"]
    assert [r.code for r in selected_rules(CheckOptions(select=["ALL"], ignore=["XF013", "XF001"]))] == \
        sorted(set(STABLE) - {"XF013", "XF001"})
    assert select_rules(ignore=["ALL"]) == []
    for bad in ({"select": ["nope"]}, {"extend_select": ["nope"]}, {"ignore": ["nope"]}):
        with pytest.raises(UsageError, match="unknown rule 'nope'"):
            select_rules(**bad)


def test_rules_markdown_marks_the_default_selection():
    text = rules_markdown()
    assert "| XF013 | [xform-common-api-incompatible](#xf013-xform-common-api-incompatible) | info | none | off |" in text
    assert "| XF001 | [sheared-local](#xf001-sheared-local) | error | unsafe | on |" in text
    assert text.count("Default: **off**") == len(OFF_BY_DEFAULT)


def _check(ctx):
    return iter(())


def test_register_refuses_clashes_and_malformed_rules():
    doc = "\n".join(DOC_SECTIONS)
    base = dict(code="XF099", slug="x-test", severity=Severity.INFO, summary="s", doc=doc, check=_check)
    with pytest.raises(ValueError, match="clashes"):
        register(Rule(**{**base, "code": "XF001"}))
    with pytest.raises(ValueError, match="clashes"):
        register(Rule(**{**base, "slug": "singular"}))
    with pytest.raises(ValueError, match="XF \\+ 3 digits"):
        register(Rule(**{**base, "code": "XF1"}))
    with pytest.raises(ValueError, match="kebab"):
        register(Rule(**{**base, "slug": "Bad_Slug"}))
    with pytest.raises(ValueError, match="lacks sections"):
        register(Rule(**{**base, "doc": "## What it does"}))
    with pytest.raises(ValueError, match="needs apply_fix"):
        register(Rule(**{**base, "fix": FixSafety.SAFE}))
    with pytest.raises(ValueError, match="must live in module xf099_x_test.py"):
        register(Rule(**base))
    assert "XF099" not in {r.code for r in all_rules()}


def test_docs_rules_md_is_generated_from_the_registry():
    text = (REPO / "docs" / "rules.md").read_text(encoding="utf-8")
    assert text == rules_markdown(), "docs/rules.md is stale: run python -m usd_xform.check.docs"
    for code, slug in STABLE.items():
        assert f"## {code} {slug}\n" in text
