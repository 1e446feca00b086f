"""usd-xform's rules as OpenUSD UsdValidation validators.

Every rule is a stage validator named ``usd_xform.usdvalidation:<RuleName>`` (the rule's
slug in CamelCase: ``usd_xform.usdvalidation:ShearedLocal``; a python plugin's name is
its module's import path), with the keywords ``usdXform`` and the rule's code, and the
rule's doc.  Any UsdValidation client finds them through the plugin this package ships::

    PXR_PLUGINPATH_NAME=$(usd-xform plugin-path) python -c '
    from pxr import Usd, UsdValidation
    stage = Usd.Stage.Open("asset.usda")
    for error in UsdValidation.ValidationContext(keywords=["usdXform"]).Validate(stage):
        print(error.GetErrorAsString())'

(``keywords=`` must be named: a positional list means schema types), or in a process
that imports usd-xform anyway, with :func:`register` before the first use of
``UsdValidation.ValidationRegistry()``.

Errors
------
Each finding is one ``ValidationError`` named by the rule's slug (identifier
``usd_xform.usdvalidation:ShearedLocal.sheared-local``), of type Error, Warn or Info
(the rule's severity), with the message :func:`usd_xform.check.hosted.describe` gives
(code, joint, time, message; the message names the attribute) and one site: the prim,
with the layer of the strongest opinion for the finding's attribute (``Finding.layer``)
where known.

All validators of a stage share one batched check (:mod:`usd_xform.check.hosted`):
stage validators, not prim validators, so that usd-core's threads do not each take the
GIL per prim.  The time range maps to the check's: the default range is
``usd-xform check``; a single time code (``ValidationTimeRange(Usd.TimeCode(t))``) is
``usd-xform check --time t``; any other range keeps the findings of the authored samples
inside the interval, and those of default values when the range includes the default
time.  No validator names a schema type, so none is pulled into another tool's run by
``includeAllAncestors``.

Fixers
------
The validators of the rules with a safe fix carry one ``ValidationFixer`` each (name
``<RuleName>Fix``, keywords ``usdXform`` and the code, ``errorName`` the slug), which
applies the fix on the edit target it is given.  In usd-core 26.11,
``ValidationFixer.ApplyFix`` then saves that edit target's layer to disk itself (and
raises for an anonymous layer): pass the edit target of the layer you mean to change
(e.g. an overlay sublayered over the asset), never one you want to keep untouched.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path

from pxr import Gf, Plug, Sdf, Usd, UsdValidation

from usd_xform.check import hosted
from usd_xform.check.rules import FixSafety, Rule, all_rules
from usd_xform.report.models import Finding, Severity

__all__ = ["KEYWORD", "PLUGIN_NAME", "plugin_path", "register", "validator_metadata", "validator_name"]

#: The python plugin's name: its module's import path.
PLUGIN_NAME = __name__
#: The keyword every usd-xform validator carries (beside the rule's code).
KEYWORD = "usdXform"

_PLUG_INFO = Path(__file__).with_name("plugInfo.json")
_ERROR_TYPES = {
    Severity.ERROR: UsdValidation.ValidationErrorType.Error,
    Severity.WARNING: UsdValidation.ValidationErrorType.Warn,
    Severity.INFO: UsdValidation.ValidationErrorType.Info,
}
_CHECK_FAILED = "check-failed"
_lock = threading.Lock()
_registered = False


def plugin_path() -> str:
    """The directory holding the plugin's ``plugInfo.json`` (what ``PXR_PLUGINPATH_NAME``
    takes; ``usd-xform plugin-path`` prints it)."""
    return str(_PLUG_INFO.parent)


def validator_name(rule: Rule) -> str:
    """``usd_xform.usdvalidation:<RuleName>``."""
    return f"{PLUGIN_NAME}:{hosted.host_name(rule)}"


def validator_metadata(rule: Rule) -> dict:
    """The rule's entry under ``Validators`` in ``plugInfo.json``: doc and keywords."""
    doc = f"{rule.code} {rule.slug} ({rule.severity.value}): {rule.summary}.\n\n{rule.doc.strip()}"
    return {"doc": doc, "keywords": [KEYWORD, rule.code]}


def register() -> list[str]:
    """Make every rule a UsdValidation validator in this process; returns their names.

    Idempotent.  When called before the first ``UsdValidation.ValidationRegistry()``
    (or with the plugin already on ``PXR_PLUGINPATH_NAME``) the validators belong to
    the plugin ``usd_xform.usdvalidation``, as when a client loads it; called later,
    they are registered with the same names, docs and keywords directly.
    """
    global _registered
    with _lock:
        rules = all_rules()
        if not _registered:
            if Plug.Registry().GetPluginWithName(PLUGIN_NAME) is None:
                Plug.Registry().RegisterPlugins(plugin_path())
            _register(rules)
            _registered = True
        return [validator_name(r) for r in rules]


def _register(rules: list[Rule]) -> None:
    registry = UsdValidation.ValidationRegistry()
    from_plugin = {m.name for m in registry.GetValidatorMetadataForPlugin(PLUGIN_NAME)}
    for rule in rules:
        name = validator_name(rule)
        if registry.HasValidator(name):
            continue
        task, fixers = _task(rule), _fixers(rule)
        if name in from_plugin:
            registry.RegisterPluginStageValidator(name, task, fixers=fixers)
        else:  # the registry was built before the plugin was known (or the rule is newer than plugInfo.json)
            meta = validator_metadata(rule)
            registry.RegisterStageValidator(
                UsdValidation.ValidatorMetadata(name=name, doc=meta["doc"], keywords=meta["keywords"]),
                task, fixers=fixers)


def _task(rule: Rule) -> Callable:
    def validate(stage: Usd.Stage, time_range: UsdValidation.ValidationTimeRange) -> list:
        try:
            time, keep = _restriction(time_range)
            result = hosted.stage_check(stage, time)
            if result.error is None:
                return _errors(stage, result, [f for f in result.by_code.get(rule.code, ()) if keep(f)])
            reason = result.error
        except Exception as exc:  # never a traceback into the client's Validate()
            reason = " ".join(f"{type(exc).__name__}: {exc}".split())
        site = UsdValidation.ValidationErrorSite(stage, Sdf.Path.absoluteRootPath)
        return [UsdValidation.ValidationError(_CHECK_FAILED, UsdValidation.ValidationErrorType.Error, [site],
                                              f"{hosted.stage_file(stage)}: {reason}")]

    validate.__name__ = f"validate_{rule.slug.replace('-', '_')}"
    return validate


def _restriction(time_range: UsdValidation.ValidationTimeRange) -> tuple[float | None, Callable[[Finding], bool]]:
    """The check's time (None: default and every sample) and which of its findings the range keeps."""
    interval, default = time_range.GetInterval(), time_range.IncludesTimeCodeDefault()
    if default and interval == Gf.Interval.GetFullInterval():
        return None, lambda f: True
    if not default and interval.minFinite and interval.min == interval.max:
        return interval.min, lambda f: True
    return None, lambda f: interval.Contains(f.time) if f.time is not None else default


def _errors(stage: Usd.Stage, result: hosted.CheckResult, findings: list[Finding]) -> list:
    """One ValidationError per finding (the loop of a 100k-finding stage: lookups hoisted)."""
    site, error, types = UsdValidation.ValidationErrorSite, UsdValidation.ValidationError, _ERROR_TYPES
    layers = {identifier: Sdf.Layer.Find(identifier) for identifier in {f.layer for f in findings} if identifier}
    path, describe = result.sdf_path, hosted.describe
    errors = []
    for f in findings:
        layer = layers.get(f.layer)
        where = site(stage, path(f.prim), layer) if layer else site(stage, path(f.prim))
        errors.append(error(f.rule, types[f.severity], [where], describe(f)))
    return errors


def _fixers(rule: Rule) -> list:
    if rule.fix is not FixSafety.SAFE:
        return []
    return [UsdValidation.ValidationFixer(
        name=f"{hosted.host_name(rule)}Fix", description=rule.fix_title, fixerImplFn=_apply_fix,
        canApplyFn=_can_apply_fix, keywords=[KEYWORD, rule.code], errorName=rule.slug)]


def _fixed_finding(error: UsdValidation.ValidationError) -> tuple[Usd.Stage, Finding] | None:
    """The stage and the finding behind ``error`` (one this module reported), or None."""
    sites = error.GetSites()
    if len(sites) != 1 or not sites[0].IsPrim():
        return None
    stage, prim = sites[0].GetStage(), str(sites[0].GetPrim().GetPath())
    finding = hosted.reported(stage, error.GetName(), prim, error.GetMessage())
    return None if finding is None else (stage, finding)


def _can_apply_fix(error: UsdValidation.ValidationError, edit_target: Usd.EditTarget, time: Usd.TimeCode) -> bool:
    found = _fixed_finding(error)
    layer = edit_target.GetLayer()
    return found is not None and bool(layer) and layer.permissionToEdit


def _apply_fix(error: UsdValidation.ValidationError, edit_target: Usd.EditTarget, time: Usd.TimeCode) -> bool:
    found = _fixed_finding(error)
    if found is None:
        return False
    stage, finding = found
    with Usd.EditContext(stage, edit_target):
        return hosted.apply_safe_fix(stage, finding)


# Imported by usd-core's plugin system (a client's ValidationContext asked for one of
# the validators plugInfo.json declares), or by a user with the plugin on
# PXR_PLUGINPATH_NAME: register the validators now.  Without the plugin known, importing
# registers nothing (so that register() can still make them the plugin's).
if Plug.Registry().GetPluginWithName(PLUGIN_NAME) is not None:
    register()
