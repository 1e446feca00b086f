"""The rule model: :class:`Rule`, its registration, and the :class:`CheckContext`
a rule's check function reads.

A rule is data (code, slug, severity, summary, doc, fix safety) plus a check
function ``(CheckContext) -> Iterable[FindingBatch | Finding]`` (columns of many
findings, :meth:`Rule.batch`, or single ones, :meth:`Rule.finding`) and, when a fix exists, a fix
function ``(Usd.Stage, Finding) -> bool`` that edits the stage it is given (an edit
session's stage; it never saves) and returns whether it changed anything.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, Any

import numpy as np

from usd_xform.check.options import CheckOptions
from usd_xform.report.columns import FindingBatch
from usd_xform.report.finding import Finding, Severity, make_finding

if TYPE_CHECKING:
    from pxr import Usd

#: The sections every rule doc has, in this order (ruff's).
DOC_SECTIONS = ("## What it does", "## Why is this bad?", "## Example", "## Fix", "## Fix safety")

_CODE = re.compile(r"^XF\d{3}$")
_SLUG = re.compile(r"^[a-z][a-z0-9]*(-[a-z0-9]+)*$")


class FixSafety(str, Enum):
    """Whether a rule has a fix, and whether it keeps the look of the asset."""

    NONE = "none"
    SAFE = "safe"  # keeps every evaluated transform (to float precision)
    UNSAFE = "unsafe"  # changes what the asset looks like; only with --unsafe-fixes


@dataclass
class CheckContext:
    """What a rule sees of one file.

    Attributes
    ----------
    file : str
        The path as the user gave it (findings carry it).
    stage : Usd.Stage
        The open stage (read only: rules never edit it).
    xforms : usd_xform.read.StageXforms
        Every Xformable's op stack, parents, locals and worlds (see :mod:`usd_xform.read`).
    skeletons : list of usd_xform.read.SkeletonData
        Every skeleton's joints, bind/rest transforms and animation.
    instancers : list of usd_xform.read.InstancerData
        Every PointInstancer (arrays read per time, see :mod:`usd_xform.check.instances`).
    geom_binds : usd_xform.read.GeomBinds or None
        The skinned prims' ``primvars:skel:geomBindTransform`` values.
    options : CheckOptions
        Tolerances and the time restriction.
    cache : dict
        Shared results between rules (batched metrics), keyed by name; see
        :mod:`usd_xform.check.samples`.
    selected : tuple of str
        The codes of the rules this check runs.
    suppressions : usd_xform.check.suppressions.Suppressions or None
        The stage's ``usdXform:ignore`` entries, marked used once the other rules'
        findings were matched against them (what ``unused-suppression`` reads).
    """

    file: str
    stage: Any
    xforms: Any
    skeletons: list
    options: CheckOptions = field(default_factory=CheckOptions)
    instancers: list = field(default_factory=list)
    geom_binds: Any = None
    cache: dict = field(default_factory=dict)
    selected: tuple = ()
    suppressions: Any = None

    def shared(self, key: str, compute: Callable[["CheckContext"], Any]) -> Any:
        """``compute(self)``, once per context: how rules share batched arrays."""
        if key not in self.cache:
            self.cache[key] = compute(self)
        return self.cache[key]


CheckFunction = Callable[[CheckContext], Iterable[FindingBatch | Finding]]
FixFunction = Callable[["Usd.Stage", Finding], bool]


@dataclass(frozen=True)
class Rule:
    """One registered rule.

    Attributes
    ----------
    code : str
        ``XF`` + 3 digits; never reused.
    slug : str
        Kebab-case name; part of the public interface (``--select``).
    severity : Severity
    summary : str
        One line, no trailing period.
    doc : str
        Markdown with the sections of :data:`DOC_SECTIONS` (usually the module docstring).
    check : callable
        ``(CheckContext) -> Iterable[FindingBatch | Finding]``.
    fix : FixSafety
    fix_title : str or None
        What the fix does, one line (required when ``fix`` is not ``none``).
    apply_fix : callable or None
        ``(Usd.Stage, Finding) -> bool`` (required when ``fix`` is not ``none``).
    default : bool
        Whether the rule runs when no ``select`` is given (the default selection);
        one that is off runs only when selected by name or ``ALL``.
    per_instance : bool
        Whether a finding inside a native instance depends on the instance's place
        (not only on the prototype's opinions), or already counts every instance (one
        finding per cause over its prims, the layer rules): such findings are never
        folded into one per prototype (:mod:`usd_xform.check.prototypes`).
    """

    code: str
    slug: str
    severity: Severity
    summary: str
    doc: str
    check: CheckFunction
    fix: FixSafety = FixSafety.NONE
    fix_title: str | None = None
    apply_fix: FixFunction | None = None
    default: bool = True
    per_instance: bool = False

    def finding(
        self,
        ctx: CheckContext,
        prim: str,
        message: str,
        *,
        time: float | None = None,
        data: dict[str, Any] | None = None,
        joint: str | None = None,
        attr: str | None = None,
        instance: int | None = None,
    ) -> Finding:
        """A :class:`Finding` of this rule in ``ctx``'s file (``time`` made a Python
        float), made without pydantic's validation; a rule that can flag many prims
        makes a :meth:`batch` instead."""
        return make_finding({
            "file": ctx.file,
            "prim": str(prim),
            "rule": self.slug,
            "code": self.code,
            "severity": self.severity,
            "time": None if time is None else float(time),
            "message": message,
            "data": data or {},
            "joint": joint,
            "attr": attr,
            "layer": None,
            "instance": None if instance is None else int(instance),
        })

    def batch(
        self,
        ctx: CheckContext,
        prim: Sequence[str],
        template: str,
        args: Sequence[Sequence] = (),
        *,
        time: np.ndarray | None = None,
        data: dict[str, Sequence] | None = None,
        joint: Sequence[str | None] | None = None,
        attr: Sequence[str | None] | None = None,
        instance: np.ndarray | None = None,
    ) -> FindingBatch:
        """Findings of this rule in ``ctx``'s file as columns, one row per ``prim``:
        message ``template.format(*row of args)``, ``time`` (NaN = default; default:
        the default value on every row), one column per ``data`` key, ``joint`` /
        ``attr`` (None: none on every row), ``instance`` (-1 = none)."""
        n = len(prim)
        return FindingBatch(
            file=ctx.file, rule=self.slug, code=self.code, severity=self.severity, prim=list(prim),
            time=np.full(n, np.nan) if time is None else time, template=template, args=tuple(args),
            data={key: list(values) for key, values in (data or {}).items()},
            joint=None if joint is None else list(joint), attr=None if attr is None else list(attr),
            instance=instance,
        )

    def batch_at(self, ctx: CheckContext, sites: Sequence[dict], template: str, args: Sequence[Sequence] = (),
                 data: dict[str, Sequence] | None = None) -> FindingBatch:
        """:meth:`batch` at ``sites``, each a dict of ``prim``, ``time`` (None = default),
        ``joint`` and ``attr`` (what ``samples.MatrixRows.site`` gives)."""
        joints = [site["joint"] for site in sites]
        attrs = [site["attr"] for site in sites]
        return self.batch(
            ctx, [site["prim"] for site in sites], template, args,
            time=np.array([np.nan if site["time"] is None else site["time"] for site in sites], dtype=np.float64),
            data=data, joint=None if all(j is None for j in joints) else joints,
            attr=None if all(a is None for a in attrs) else attrs,
        )

    def metadata(self) -> dict[str, Any]:
        """The rule as plain data (what ``usd-xform rules --format json`` prints)."""
        return {
            "code": self.code,
            "slug": self.slug,
            "severity": self.severity.value,
            "summary": self.summary,
            "fix": self.fix.value,
            "fix_title": self.fix_title,
            "default": self.default,
            "doc": self.doc,
        }


_REGISTRY: dict[str, Rule] = {}


def register(rule: Rule) -> Rule:
    """Add ``rule`` to the registry and return it.

    Raises
    ------
    ValueError
        On a malformed code or slug, a code or slug already taken, a doc missing one
        of :data:`DOC_SECTIONS`, a fix declared without a function or title (or the
        reverse), or a module name that is not ``xfNNN_<slug with underscores>``.
    """
    if not _CODE.match(rule.code):
        raise ValueError(f"rule code {rule.code!r} is not XF + 3 digits")
    if not _SLUG.match(rule.slug):
        raise ValueError(f"rule slug {rule.slug!r} is not kebab-case")
    for other in _REGISTRY.values():
        if other.code == rule.code or other.slug == rule.slug:
            raise ValueError(f"rule {rule.code} {rule.slug} clashes with {other.code} {other.slug}")
    missing = [s for s in DOC_SECTIONS if s not in rule.doc]
    if missing:
        raise ValueError(f"rule {rule.code} doc lacks sections {missing}")
    if (rule.fix is FixSafety.NONE) != (rule.apply_fix is None) or (rule.fix is FixSafety.NONE) != (rule.fix_title is None):
        raise ValueError(f"rule {rule.code}: fix={rule.fix.value} needs apply_fix and fix_title exactly when it is not none")
    module = rule.check.__module__.rsplit(".", 1)[-1]
    expected = f"{rule.code.lower()}_{rule.slug.replace('-', '_')}"
    if module != expected:
        raise ValueError(f"rule {rule.code} {rule.slug} must live in module {expected}.py, not {module}.py")
    _REGISTRY[rule.code] = rule
    return rule
