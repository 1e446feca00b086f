"""The check as other validation frameworks run it: one validator per rule, one check per stage.

UsdValidation (:mod:`usd_xform.usdvalidation`) and NVIDIA's validator
(:mod:`usd_xform.nvidia`) call a separate validator (checker) for each rule, often from
several threads at once, while the engine checks every rule in one batched pass.  So the
first validator of a stage to run computes :func:`usd_xform.check.check_stage` for every
rule, and the others take their rule's findings from that result:

- Results are kept per stage (weakly: a stage nobody holds any more drops them) and per
  time restriction (``None`` = the default value and every authored sample, as
  ``usd-xform check``; a number = ``usd-xform check --time T``).
- Any change to the stage (``Usd.Notice.StageContentsChanged``: an edit, a fix, a
  variant switch, a layer muted or reloaded) makes its results stale, so a stage edited
  between two runs is checked again.  The last result stays known to the fixers, which
  name the findings of the run that reported them.
- Threads asking for the same stage wait for the one computing it.

The check runs every registered rule with the default tolerances, whatever the host's
selection: a host that runs one validator gets that rule's findings.  A project config
(:mod:`usd_xform.config`) found upward from the stage's root layer changes that: its
tolerances apply, and its ``select`` (default: every rule), ``extend-select``,
``ignore`` and the ``per-path-ignores`` matching the root layer decide which rules
report anything (its ``time`` does not: the host's time range does).  A config that
cannot be read is the check's one error.  The config is read again on every run, so
an edited config applies to a stage checked again.  The asset's own suppressions
(``usdXform:ignore``, :mod:`usd_xform.check.suppressions`) apply as in ``usd-xform check``:
:func:`~usd_xform.check.check_stage` leaves the suppressed findings out, and
``unused-suppression`` reports (and its fixer removes) the entries that suppress nothing.
"""

from __future__ import annotations

import threading
import warnings
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from pxr import Sdf, Tf, Usd

from usd_xform.check.engine import check_stage
from usd_xform.check.options import CheckOptions
from usd_xform.check.rules import ALL, FixSafety, Rule, all_rules, get_rule, select_rules
from usd_xform.errors import UsageError
from usd_xform.read.opening import captured_diagnostics
from usd_xform.report.models import Finding
from usd_xform.report.text import format_time

__all__ = ["CheckResult", "apply_safe_fix", "configured", "describe", "host_name", "reported", "stage_check",
           "stage_file"]


def host_name(rule: Rule) -> str:
    """The rule's name in other frameworks: its slug in CamelCase (``sheared-local`` ->
    ``ShearedLocal``), since validator and checker names are identifiers there."""
    return "".join(word.capitalize() for word in rule.slug.split("-"))


def describe(finding: Finding) -> str:
    """A finding's message as hosts show it beside its prim: code, joint, time, message
    (``XF006 (joint arm/hand) @12: ...``).  Fixers find their finding by it."""
    joint = f" (joint {finding.joint})" if finding.joint else ""
    return f"{finding.code}{joint}{format_time(finding.time)}: {finding.message}"


def stage_file(stage: Usd.Stage) -> str:
    """What findings name as their file: the root layer's real path (its identifier for
    an anonymous layer)."""
    root = stage.GetRootLayer()
    return root.realPath or root.identifier


@dataclass
class CheckResult:
    """One check of one stage: every rule's findings (engine order), grouped by code.

    ``error`` is the one-line reason when the check itself failed (no findings then).
    """

    findings: Sequence[Finding] = field(default_factory=list)  # the engine's columns (Findings)
    error: str | None = None
    by_code: dict[str, list[Finding]] = field(default_factory=dict)
    _index: dict[tuple, Finding] | None = None
    _paths: dict[str, Sdf.Path] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for finding in self.findings:
            self.by_code.setdefault(finding.code, []).append(finding)

    def sdf_path(self, prim: str) -> Sdf.Path:
        """``Sdf.Path(prim)``, parsed once per prim for every rule's findings."""
        path = self._paths.get(prim)
        if path is None:
            path = self._paths[prim] = Sdf.Path(prim)
        return path

    def find(self, rule: str, prim: str, message: str) -> Finding | None:
        """The finding of rule slug ``rule`` at ``prim`` that :func:`describe` shows as
        ``message`` (how a fixer given a host's error finds what it fixes)."""
        if self._index is None:
            self._index = {(f.rule, f.prim, describe(f)): f for f in self.findings}
        return self._index.get((rule, prim, message))


class _StageEntry:
    """The results of one stage, by time restriction and options, and the listener that makes them stale."""

    def __init__(self, stage: Usd.Stage) -> None:
        self.lock = threading.RLock()  # re-entrant: a thread may be handed another validator while it computes
        self.fresh: dict[tuple, CheckResult] = {}
        self.last: dict[tuple, CheckResult] = {}
        self.listener = Tf.Notice.Register(Usd.Notice.StageContentsChanged, self._changed, stage)

    def _changed(self, notice, sender) -> None:
        self.fresh.clear()


_entries: "weakref.WeakKeyDictionary[Usd.Stage, _StageEntry]" = weakref.WeakKeyDictionary()
_entries_lock = threading.Lock()


def _entry(stage: Usd.Stage) -> _StageEntry:
    with _entries_lock:
        entry = _entries.get(stage)
        if entry is None:
            entry = _entries[stage] = _StageEntry(stage)
        return entry


def stage_check(stage: Usd.Stage, time: float | None = None) -> CheckResult:
    """Every rule's findings on ``stage`` (computed once while the stage is unchanged).

    Parameters
    ----------
    stage : Usd.Stage
    time : float, optional
        Check only this time code (``usd-xform check --time``); None checks the default
        value and every authored time sample.

    Never raises for what the stage holds: a failure of the check (corrupt values read
    lazily, out of memory, a bug met on this input) is the result's ``error``.
    """
    try:
        options, rules = configured(stage, time)
    except UsageError as exc:
        return CheckResult(error=f"the project config cannot be used: {exc}")
    key = (time, options.model_dump_json(), tuple(r.code for r in rules))
    entry = _entry(stage)
    with entry.lock:
        result = entry.fresh.get(key)
        if result is None:
            result = _check(stage, options, rules)
            entry.fresh[key] = entry.last[key] = result
        return result


def configured(stage: Usd.Stage, time: float | None = None) -> tuple[CheckOptions, list[Rule]]:
    """The options and rules of a host's check of ``stage``: the defaults and every rule,
    or what the config governing the stage's root layer says (see the module docstring).

    Raises
    ------
    UsageError
        That config cannot be read, or is refused (the file and the key).
    """
    from usd_xform.config import FILE_SETTINGS, Discovery, options_from, setting_defaults

    file = stage.GetRootLayer().realPath
    config = Discovery().config_for(file) if file else None
    if config is None:
        return CheckOptions(time=time), all_rules()
    values = {**setting_defaults(), **{d: v for d, v in config.values.items() if d in FILE_SETTINGS}}
    options = options_from(values, config.ignores_for(file)).model_copy(update={"time": time})
    return options, select_rules(options.select or [ALL], options.ignore, options.extend_select)


def _check(stage: Usd.Stage, options: CheckOptions, rules: list[Rule]) -> CheckResult:
    try:
        with captured_diagnostics(), np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return CheckResult(check_stage(stage, stage_file(stage), options, rules))
    except MemoryError:
        return CheckResult(error="out of memory while checking the stage")
    except Exception as exc:  # the host gets one error naming it, never a traceback
        why = " ".join(f"{type(exc).__name__}: {exc}".split())
        return CheckResult(error=f"the transform check failed on this stage ({why})")


def reported(stage: Usd.Stage, rule: str, prim: str, message: str) -> Finding | None:
    """The finding a host reported for ``stage`` (from the last check of any time
    restriction, even if the stage changed since), or None."""
    entry = _entry(stage)
    with entry.lock:
        for result in entry.last.values():
            found = result.find(rule, prim, message)
            if found is not None:
                return found
    return None


def apply_safe_fix(stage: Usd.Stage, finding: Finding) -> bool:
    """Apply the safe fix of ``finding``'s rule on ``stage``'s current edit target (it
    does not save); False when the rule has no safe fix or the fix could not apply
    (e.g. an instance proxy)."""
    rule = get_rule(finding.code)
    if rule.fix is not FixSafety.SAFE or rule.apply_fix is None:
        return False
    with captured_diagnostics():
        return bool(rule.apply_fix(stage, finding))
