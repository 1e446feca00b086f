"""usd-xform's rules in NVIDIA's validator (``usd-validation-nvidia``): the ``UsdXform`` category.

``pip install "usd-xform[nvidia]"`` installs the validator (without its ``[usd]`` extra,
which pins an older usd-core); its plugin system finds this module through the
``omni.asset_validator`` entry point and calls :meth:`UsdXformPlugin.on_startup`, which
registers one checker per rule (class ``UsdXform<RuleName>``, e.g.
``UsdXformShearedLocal``, doc = the rule's doc) in the category ``UsdXform``::

    nvidia_usd_validate --no-init-rules -c UsdXform asset.usda
    nvidia_usd_validate --no-init-rules -c UsdXform --fix asset.usda     # the safe fixes

Every checker reads its rule's findings from one check of the stage shared by all of
them (:mod:`usd_xform.check.hosted`).  Severities: error -> failure
(``_AddFailedCheck``), warning -> warning, info -> info; a check that could not run is
an error (the validator's word for a rule that failed).  Each issue is at the finding's
attribute when the stage has it (so a fix edits the layer that holds it), else at its
prim; the message is :func:`usd_xform.check.hosted.describe`'s.  Findings of rules with
a safe fix carry a ``Suggestion`` that applies it (``--fix`` writes it into the layer the
validator picks, then saves that layer).

The validator is not built on UsdValidation: the two integrations are separate, over the
same shared check.
"""

from __future__ import annotations

import usd_validation_nvidia as nv  # before omni.asset_validator, whose import re-exports these names
from pxr import Sdf, Usd

from usd_xform.check import hosted
from usd_xform.check.rules import FixSafety, Rule, all_rules
from usd_xform.errors import UsdXformError
from usd_xform.report.models import Finding, Severity

__all__ = ["CATEGORY", "UsdXformPlugin", "checker_class", "plugin"]

#: The category the checkers are registered in (``nvidia_usd_validate -c UsdXform``).
CATEGORY = "UsdXform"

_REPORT = {
    Severity.ERROR: nv.BaseRuleChecker._AddFailedCheck,
    Severity.WARNING: nv.BaseRuleChecker._AddWarning,
    Severity.INFO: nv.BaseRuleChecker._AddInfo,
}
_checkers: dict[str, type] = {}


def checker_class(rule: Rule) -> type:
    """The checker of ``rule`` (one class per rule, made once, kept as a module attribute)."""
    cls = _checkers.get(rule.code)
    if cls is None:
        name = f"UsdXform{hosted.host_name(rule)}"
        cls = type(name, (nv.BaseRuleChecker,), {
            "__doc__": f"{rule.code} {rule.slug} ({rule.severity.value}): {rule.summary}.\n\n{rule.doc.strip()}",
            "__module__": __name__,
            "RULE": rule,
            "CheckStage": _check_stage,
        })
        _checkers[rule.code] = globals()[name] = cls
    return cls


def _check_stage(self, stage: Usd.Stage) -> None:
    rule: Rule = self.RULE
    result = hosted.stage_check(stage)
    if result.error is not None:
        self._AddError(message=f"{hosted.stage_file(stage)}: {result.error}", at=stage)
        return
    fix = rule.fix is FixSafety.SAFE
    for finding in result.by_code.get(rule.code, ()):
        kwargs = {"suggestion": _suggestion(rule, finding)} if fix else {}
        _REPORT[finding.severity](self, message=hosted.describe(finding), at=_at(stage, finding), **kwargs)


def _at(stage: Usd.Stage, finding: Finding):
    """Where the issue is: the finding's attribute where the stage has one, else its prim."""
    prim = stage.GetPrimAtPath(finding.prim)
    if not prim:
        return stage
    named = finding.attr and Sdf.Path.IsValidNamespacedIdentifier(finding.attr)
    attr = prim.GetAttribute(finding.attr) if named else None
    return attr if attr and attr.IsAuthored() else prim


def _suggestion(rule: Rule, finding: Finding) -> nv.Suggestion:
    def fix(stage: Usd.Stage, at) -> None:  # the validator has set the edit target
        if not hosted.apply_safe_fix(stage, finding):
            raise UsdXformError(f"{finding.prim}: the {rule.slug} fix could not be applied here")

    return nv.Suggestion(callable=fix, message=rule.fix_title)


class UsdXformPlugin:
    """The ``omni.asset_validator`` entry point: registers and removes the checkers."""

    def __init__(self) -> None:
        self._registered: list[type] = []

    def on_startup(self) -> None:
        """Register one checker per rule in :data:`CATEGORY` (every registered rule)."""
        for rule in all_rules():
            cls = checker_class(rule)
            if cls not in self._registered:
                nv.register_rule(CATEGORY)(cls)
                self._registered.append(cls)

    def on_shutdown(self) -> None:
        """Remove the checkers this plugin registered."""
        registry = nv.CategoryRuleRegistry()
        for cls in self._registered:
            registry.remove(cls)
        self._registered.clear()


#: The object the entry point names.
plugin = UsdXformPlugin()
