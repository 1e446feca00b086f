"""Suppressions that travel with the asset: the prim customData key path ``usdXform:ignore``.

An entry is a rule code or slug (``XF003``, ``negative-determinant``), or ``ALL``, in a
``string[]`` (or ``token[]``) at the customData key path :data:`KEY`::

    prim.SetCustomDataByKey("usdXform:ignore", Vt.StringArray(["XF003"]))

It suppresses that rule's findings on the prim and on everything below it: prims,
joints of a skeleton, instances and prototypes of a PointInstancer, the instance
proxies of a native instance.  The value is read composed (one ``HasCustomDataKey``
per prim in the reader's pass, :func:`usd_xform.read.read_stage` ``custom_data=``), so
an entry authored in a referenced asset suppresses the same findings when the asset is
checked through the reference.

- A finding is suppressed by the nearest entry naming its rule (or ``ALL``): on its
  prim, else on the nearest ancestor with one; at one prim, the rule's own entry before
  ``ALL``.  That entry is *used*; :mod:`xf025 unused-suppression
  <usd_xform.check.rules.xf025_unused_suppression>` reports the others.
- ``ALL`` covers every rule but ``unused-suppression`` itself, which only an entry
  naming it (``XF025`` / ``unused-suppression``) silences (as ruff's ``# noqa: RUF100``).
- A prototype's problem folded into one finding on its first native instance
  (:mod:`usd_xform.check.prototypes`) is suppressed when every instance showing it is
  (each instance's entries are credited).
- Findings on the pseudo-root ``/`` (a missing sublayer of the stage itself) cannot be
  suppressed in the asset: ``/`` has no customData (use ``--ignore``).

Matching is over the findings' columns: per rule, the finding prims are searched in
the sorted entry prims (:func:`numpy.searchsorted` on paths whose separator sorts before
every other character) and walked up the entries' own nesting, a few vectorized steps.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from pxr import Usd

from usd_xform.check.prototypes import instance_root, stage_instances
from usd_xform.check.rules import ALL, Rule, all_rules
from usd_xform.report.columns import FindingBatch
from usd_xform.report.finding import SUPPRESSED_BY, SUPPRESSION, SUPPRESSION_KEY

__all__ = ["ALL", "KEY", "SUPPRESSED_BY", "SUPPRESSION", "Suppressions", "entry_layer", "read_suppressions"]

#: The customData key path holding a prim's suppressions.
KEY = SUPPRESSION_KEY
#: The rule that reports unused entries (only an entry naming it silences it).
UNUSED = "XF025"
_SEPARATOR = "\x01"  # sorts before every character of a prim name


def _key(path: str) -> str:
    """``path`` as a sort key in which a prim's descendants follow it at once."""
    return path.replace("/", _SEPARATOR) + _SEPARATOR


def _code_of(name: str, rules: dict[str, str]) -> str | None:
    """The rule code an entry names (``ALL`` for ALL), None for an unknown name."""
    if name.upper() == ALL:
        return ALL
    return rules.get(name) or rules.get(name.upper())


@dataclass
class Suppressions:
    """The entries of one stage, as columns, in stage order of their prims.

    Attributes
    ----------
    prim : list of str, length E
        The prim holding each entry.
    name : list of str
        The entry as written.
    code : list of (str or None)
        The rule it names (``ALL``; None: unknown).
    used : ndarray of bool, shape (E,)
        Whether it suppressed a finding (set by :meth:`apply`).
    malformed : list of (str, str)
        ``(prim, type name)`` of the prims whose value is not a list of strings.
    """

    prim: list[str] = field(default_factory=list)
    name: list[str] = field(default_factory=list)
    code: list[str | None] = field(default_factory=list)
    used: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    malformed: list[tuple[str, str]] = field(default_factory=list)
    _covers: dict = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return len(self.prim)

    def __bool__(self) -> bool:
        return bool(self.prim or self.malformed)

    def _covering(self, code: str) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """For the entries that can suppress ``code``: the sorted keys of their distinct
        prims, per such prim the entry credited there, and its nearest such ancestor
        (index into the same arrays, -1 for none).  None when no entry covers ``code``.
        Computed once per code."""
        if code not in self._covers:
            self._covers[code] = self._cover(code)
        return self._covers[code]

    def _cover(self, code: str) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        best: dict[str, int] = {}
        for i, (prim, named) in enumerate(zip(self.prim, self.code)):
            if named == code or (named == ALL and code != UNUSED):
                if prim not in best or (named == code and self.code[best[prim]] == ALL):
                    best[prim] = i
        if not best:
            return None
        prims = sorted(best, key=_key)
        row = {p: k for k, p in enumerate(prims)}
        parent = np.full(len(prims), -1, dtype=np.int64)
        for k, p in enumerate(prims):
            up = p.rpartition("/")[0]
            while up and up not in row:
                up = up.rpartition("/")[0]
            parent[k] = row.get(up, -1)
        keys = np.array([_key(p) for p in prims])
        return keys, np.array([best[p] for p in prims], dtype=np.int64), parent

    def match(self, code: str, prims: Sequence[str]) -> np.ndarray:
        """Per path of ``prims`` (findings of rule ``code``), the entry that suppresses
        it (index into the columns), -1 for none."""
        found = np.full(len(prims), -1, dtype=np.int64)
        covering = self._covering(code) if len(prims) else None
        if covering is None:
            return found
        keys, entry, parent = covering
        wanted = np.strings.add(np.strings.replace(np.array(prims, dtype=str), "/", _SEPARATOR), _SEPARATOR)
        at = np.searchsorted(keys, wanted, side="right") - 1
        open_ = at >= 0
        while open_.any():  # up the entries' nesting until one is the path's ancestor (or none is left)
            rows = np.flatnonzero(open_)
            hit = np.strings.startswith(wanted[rows], keys[at[rows]])
            found[rows[hit]] = entry[at[rows[hit]]]
            at[rows[~hit]] = parent[at[rows[~hit]]]
            open_[rows[hit]] = False
            open_[rows[~hit]] = at[rows[~hit]] >= 0
        return found

    def apply(self, stage: Usd.Stage, batches: list[FindingBatch]) -> tuple[list[FindingBatch], list[FindingBatch]]:
        """``batches`` split into the findings kept and those suppressed (the latter
        with ``data`` :data:`SUPPRESSED_BY` and :data:`SUPPRESSION`); marks the entries
        used."""
        if len(self.used) != len(self):
            self.used = np.zeros(len(self), dtype=bool)
        if not self.prim:
            return batches, []
        kept, suppressed = [], []
        for batch in batches:
            by = self.match(batch.code, batch.prim)
            for row, entries in _grouped_rows(stage, self, batch).items():
                by[row] = entries[0] if (entries >= 0).all() else -1
                self.used[entries[entries >= 0]] = True
            self.used[by[by >= 0]] = True
            hidden = by >= 0
            if not hidden.any():
                kept.append(batch)
                continue
            if not hidden.all():
                kept.append(batch.take(np.flatnonzero(~hidden)))
            rows = np.flatnonzero(hidden)
            gone = batch.take(rows)
            gone.data[SUPPRESSED_BY] = [self.prim[i] for i in by[rows].tolist()]
            gone.data[SUPPRESSION] = [self.name[i] for i in by[rows].tolist()]
            suppressed.append(gone)
        return kept, suppressed


def _grouped_rows(stage: Usd.Stage, table: Suppressions, batch: FindingBatch) -> dict[int, np.ndarray]:
    """The rows of ``batch`` that stand for a prototype's problem in several native
    instances (``data["instances"]``): per row, the entry suppressing it in each
    instance (-1 where none does)."""
    counts = batch.data.get("instances")
    if not counts or not any(counts):
        return {}
    instances = stage_instances(stage)
    cache: dict[str, str | None] = {}
    out = {}
    for row in [r for r, n in enumerate(counts) if n]:
        prim = batch.prim[row]
        root = instance_root(prim, instances, cache)
        if root is None:
            continue
        out[row] = table.match(batch.code, [path + prim[len(root):] for path in instances[root]])
    return out


def read_suppressions(prims: Sequence[Usd.Prim], rules: Sequence[Rule] | None = None) -> Suppressions:
    """The entries of ``prims`` (those whose composed customData has :data:`KEY`, in
    stage order); names resolved against ``rules`` (default: every registered rule)."""
    names: dict[str, str] = {}
    for rule in rules if rules is not None else all_rules():
        names[rule.code] = names[rule.slug] = rule.code
    table = Suppressions()
    for prim in prims:
        path, value = str(prim.GetPath()), prim.GetCustomDataByKey(KEY)
        if isinstance(value, str) or not hasattr(value, "__iter__") or not all(isinstance(v, str) for v in value):
            table.malformed.append((path, type(value).__name__))
            continue
        for name in value:
            table.prim.append(path)
            table.name.append(name)
            table.code.append(_code_of(name, names))
    table.used = np.zeros(len(table), dtype=bool)
    return table


def entry_layer(stage: Usd.Stage, prim: str) -> str | None:
    """The identifier of the layer with the strongest opinion on :data:`KEY` of ``prim``."""
    head, _, leaf = KEY.partition(":")
    for spec in stage.GetPrimAtPath(prim).GetPrimStack():
        if spec.HasInfo("customData") and leaf in (spec.customData.get(head) or {}):
            return spec.layer.identifier
    return None
