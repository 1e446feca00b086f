"""The rule registry: one module per rule, ``xfNNN_<slug>.py`` in this package.

Adding a rule
-------------
1. Take the next free code (codes are never reused, even for removed rules) and a
   kebab-case slug; create ``usd_xform/check/rules/xfNNN_<slug_with_underscores>.py``.
2. Write the module docstring as the rule's doc, in ruff's sections::

       ## What it does / ## Why is this bad? / ## Example (usda) / ## Fix / ## Fix safety

3. Write ``check(ctx: CheckContext) -> Iterable[FindingBatch | Finding]``.  Read what
   the reader already computed (``ctx.xforms``, ``ctx.skeletons``, the shared batched
   metrics in :mod:`usd_xform.check.samples`); do not re-read USD per prim.  Yield the
   findings as columns, ``RULE.batch(ctx, prims, template, args, time=..., data=...,
   joint=..., attr=...)`` (a check that can flag every prim of a large stage must),
   or one at a time, ``RULE.finding(ctx, prim, message, time=..., data=..., joint=...,
   attr=...)``; a time is NaN (batch) or ``None`` (finding) for the default value, and
   only values someone authored are reported.
4. Register it at import time::

       RULE = register(Rule(code="XF042", slug="my-rule", severity=Severity.WARNING,
                            summary="one line", doc=__doc__, check=check))

   With a fix, also pass ``fix=FixSafety.SAFE`` (or ``UNSAFE``), ``fix_title`` and
   ``apply_fix=(stage, finding) -> bool``, which edits the given stage (never saves).
   A rule that is noise on ordinary assets passes ``default=False``: it then runs
   only when selected (``--select``, ``--extend-select``, ``ALL``).
5. Run ``python -m usd_xform.check.docs`` to regenerate ``docs/rules.md`` and
   ``python -m usd_xform.usdvalidation.pluginfo`` to regenerate the UsdValidation
   plugin's ``plugInfo.json`` (tests check both are in sync), and add a bad and a clean
   fixture under ``tests/check``.

Modules are discovered by name (:func:`all_rules` imports every ``xfNNN_*`` module
here), so nothing else needs editing.
"""

from __future__ import annotations

import importlib
import pkgutil
import re

from usd_xform.check.options import CheckOptions
from usd_xform.check.rules._base import (
    DOC_SECTIONS,
    CheckContext,
    FixSafety,
    Rule,
    _REGISTRY,
    register,
)
from usd_xform.errors import UsageError
from usd_xform.report.columns import FindingBatch
from usd_xform.report.models import Finding, Severity

__all__ = [
    "ALL",
    "DOC_SECTIONS",
    "CheckContext",
    "CheckOptions",
    "Finding",
    "FindingBatch",
    "FixSafety",
    "Rule",
    "Severity",
    "all_rules",
    "get_rule",
    "register",
    "select_rules",
    "selected_rules",
]

#: The name that selects (or ignores) every rule, as in ruff.
ALL = "ALL"

_MODULE = re.compile(r"^xf\d{3}_[a-z0-9_]+$")
_loaded = False


def all_rules() -> list[Rule]:
    """Every registered rule, by code (imports the rule modules on first call)."""
    global _loaded
    if not _loaded:
        for info in pkgutil.iter_modules(__path__):
            if _MODULE.match(info.name):
                importlib.import_module(f"{__name__}.{info.name}")
        _loaded = True
    return sorted(_REGISTRY.values(), key=lambda r: r.code)


def get_rule(name: str) -> Rule:
    """The rule with this slug or code (case-insensitive code).

    Raises
    ------
    UsageError
        For an unknown name; the message lists the valid slugs.
    """
    rules = all_rules()
    for rule in rules:
        if name == rule.slug or name.upper() == rule.code:
            return rule
    valid = ", ".join(f"{r.code} {r.slug}" for r in rules)
    raise UsageError(f"unknown rule {name!r}; valid rules: {valid}")


def _named(names) -> list[Rule]:
    """The rules ``names`` names (``ALL``: every rule), each name validated."""
    return [rule for name in names for rule in (all_rules() if name.upper() == ALL else [get_rule(name)])]


def select_rules(select: list[str] | None = None, ignore: list[str] | None = None,
                 extend_select: list[str] | None = None) -> list[Rule]:
    """The rules to run, by code, as ruff chooses them.

    ``select`` replaces the default selection (``None``: the rules with
    ``default=True``; ``ALL``: every rule), ``extend_select`` adds to it, and
    ``ignore`` removes from the result.  Names are slugs or codes (see :func:`get_rule`).

    Raises
    ------
    UsageError
        For an unknown name in any of the three.
    """
    chosen = [r for r in all_rules() if r.default] if select is None else _named(select)
    chosen += _named(extend_select or ())
    ignored = {rule.code for rule in _named(ignore or ())}
    unique = {r.code: r for r in chosen if r.code not in ignored}
    return [unique[c] for c in sorted(unique)]


def selected_rules(options: CheckOptions) -> list[Rule]:
    """:func:`select_rules` of ``options.select``, ``options.ignore`` and ``options.extend_select``."""
    return select_rules(options.select, options.ignore, options.extend_select)
