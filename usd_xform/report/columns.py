"""Findings as columns: what the rules emit and what the reports hold.

A :class:`FindingBatch` is findings of one rule in one file as columns, one value per
finding: ``prim``, ``time``, the message as one template and its argument columns,
one column per ``data`` key, and ``joint``, ``attr``, ``layer``, ``instance``.  A rule
that flags 100,000 prims makes arrays and lists, not 100,000 objects.

A report's findings are a :class:`Findings`: batches and the report order (which row
of which batch comes where).  It is a ``Sequence[Finding]``: indexing and iterating
make each :class:`~usd_xform.report.finding.Finding` when it is read, a copy of its
row (editing it does not edit the report).  The renderers read the columns
(:mod:`usd_xform.report.json`, :mod:`~usd_xform.report.sarif`,
:mod:`~usd_xform.report.text`), and print the bytes that the findings' pydantic
dump and the per-finding renderers print.  Pickled (the answer of an isolated
worker), a batch is its columns: lists of strings, float and int arrays, the
message template and its arguments.

Conventions: ``time`` is float64, NaN for the default value (``Finding.time is
None``); ``instance`` is int64, -1 for none; a ``joint``, ``attr`` or ``layer``
column given as None is None on every row; every row of a batch has every ``data``
key, in the batch's key order.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic_core import core_schema

from usd_xform.report.finding import FINDING_FIELDS, Finding, Severity, make_finding

__all__ = ["FindingBatch", "Findings", "batches_of"]

#: The template of a message column that is the messages themselves.
VERBATIM = "{}"


def _optional(values: list | None, n: int) -> list:
    return [None] * n if values is None else values


def _none_if_all_none(values: list) -> list | None:
    return None if all(v is None for v in values) else values


@dataclass(eq=False)
class FindingBatch:
    """Findings of one rule in one file, as columns (see the module docstring).

    Attributes
    ----------
    file, rule, code : str
        The file, the rule's slug and code, the same on every row.
    severity : Severity
    prim : list of str, length R
    time : ndarray, shape (R,)
        Float64; NaN for the default value.
    template : str
        The message: ``template.format(*args_of_row)``; :data:`VERBATIM` with one
        argument column when the messages are given as they are.
    args : tuple of lists, each of length R
    data : dict of str to list
        One column of length R per ``data`` key, in key order.
    joint, attr, layer : list of (str or None), length R, or None (None everywhere)
    instance : ndarray of int64, shape (R,), or None
        Index into a PointInstancer's arrays; -1 for none.
    """

    file: str
    rule: str
    code: str
    severity: Severity
    prim: list
    time: np.ndarray
    template: str
    args: tuple
    data: dict = field(default_factory=dict)
    joint: list | None = None
    attr: list | None = None
    layer: list | None = None
    instance: np.ndarray | None = None
    _messages: list | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self.severity = Severity(self.severity)
        self.prim = list(self.prim)
        self.time = np.asarray(self.time, dtype=np.float64).reshape(len(self.prim))
        if self.instance is not None:
            self.instance = np.asarray(self.instance, dtype=np.int64).reshape(len(self.prim))
        self.args = tuple(list(a) for a in self.args)
        for column in self.args:
            if len(column) != len(self.prim):
                raise ValueError(f"{self.code}: {len(column)} message arguments for {len(self.prim)} findings")
        for key, column in self.data.items():
            if len(column) != len(self.prim):
                raise ValueError(f"{self.code}: data[{key!r}] has {len(column)} values for {len(self.prim)} findings")

    def __len__(self) -> int:
        return len(self.prim)

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_messages"] = None  # sent as its template and arguments
        return state

    @property
    def messages(self) -> list[str]:
        """Every row's message (formatted once)."""
        if self._messages is None:
            if self.template == VERBATIM and len(self.args) == 1:
                self._messages = [str(m) for m in self.args[0]]
            else:
                self._messages = [self.template.format(*row) for row in zip(*self.args)]
        return self._messages

    def times(self) -> list[float | None]:
        """``time`` as Python values (None for the default value)."""
        return np.where(np.isnan(self.time), None, self.time).tolist()

    def instances(self) -> list[int | None]:
        """``instance`` as Python values (None for none)."""
        if self.instance is None:
            return [None] * len(self)
        return np.where(self.instance < 0, None, self.instance).tolist()

    def column(self, name: str) -> list:
        """The values of Finding field ``name`` per row, as the Finding holds them."""
        n = len(self)
        if name == "file":
            return [self.file] * n
        if name in ("rule", "code"):
            return [getattr(self, name)] * n
        if name == "severity":
            return [self.severity] * n
        if name == "prim":
            return self.prim
        if name == "time":
            return self.times()
        if name == "message":
            return self.messages
        if name == "data":
            keys = list(self.data)
            return [dict(zip(keys, row)) for row in zip(*self.data.values())] if keys else [{} for _ in range(n)]
        if name == "instance":
            return self.instances()
        return _optional(getattr(self, name), n)

    def findings(self, rows: Iterable[int] | None = None) -> list[Finding]:
        """The rows (default: all) as :class:`Finding` objects."""
        columns = [self.column(name) for name in FINDING_FIELDS]
        if rows is None:
            return [make_finding(dict(zip(FINDING_FIELDS, values))) for values in zip(*columns)]
        return [make_finding({name: column[i] for name, column in zip(FINDING_FIELDS, columns)}) for i in rows]

    def take(self, rows: np.ndarray) -> FindingBatch:
        """The batch of ``rows`` (indices, in that order)."""
        rows = np.asarray(rows, dtype=np.int64)
        picked = rows.tolist()

        def pick(values: list | None) -> list | None:
            return None if values is None else [values[i] for i in picked]

        return FindingBatch(
            file=self.file, rule=self.rule, code=self.code, severity=self.severity,
            prim=pick(self.prim), time=self.time[rows], template=self.template,
            args=tuple(pick(a) for a in self.args), data={k: pick(v) for k, v in self.data.items()},
            joint=pick(self.joint), attr=pick(self.attr), layer=pick(self.layer),
            instance=None if self.instance is None else self.instance[rows],
            _messages=pick(self._messages),
        )

    @classmethod
    def of_findings(cls, findings: Iterable[Finding]) -> list[FindingBatch]:
        """:class:`Finding` objects as batches: one per run of consecutive findings of
        the same file, rule and ``data`` keys (order kept)."""
        batches: list[FindingBatch] = []
        run: list[Finding] = []
        key = None
        for finding in findings:
            this = (finding.file, finding.rule, finding.code, finding.severity, tuple(finding.data))
            if run and this != key:
                batches.append(cls._of_run(run))
                run = []
            key = this
            run.append(finding)
        if run:
            batches.append(cls._of_run(run))
        return batches

    @classmethod
    def _of_run(cls, run: list[Finding]) -> FindingBatch:
        first = run[0]
        instance = [f.instance for f in run]
        return cls(
            file=first.file, rule=first.rule, code=first.code, severity=first.severity,
            prim=[f.prim for f in run],
            time=np.array([np.nan if f.time is None else f.time for f in run], dtype=np.float64),
            template=VERBATIM, args=([f.message for f in run],),
            data={key: [f.data[key] for f in run] for key in first.data},
            joint=_none_if_all_none([f.joint for f in run]),
            attr=_none_if_all_none([f.attr for f in run]),
            layer=_none_if_all_none([f.layer for f in run]),
            instance=None if all(i is None for i in instance) else np.array([-1 if i is None else i for i in instance]),
        )


def batches_of(items: Iterable[FindingBatch | Finding]) -> Iterator[FindingBatch]:
    """What a rule's check yields (batches, or single findings: those are batched by
    :meth:`FindingBatch.of_findings`), as non-empty batches in the order yielded."""
    run: list[Finding] = []
    for item in items:
        if isinstance(item, FindingBatch):
            if run:
                yield from FindingBatch.of_findings(run)
                run = []
            if len(item):
                yield item
        else:
            run.append(item)
    if run:
        yield from FindingBatch.of_findings(run)


class Findings(Sequence[Finding]):
    """A report's findings: ``batches`` and where each finding comes from, in report
    order (``where``, shape (F, 2): batch index, row in that batch).  Without
    ``where`` the order is the batches' rows one batch after the other."""

    def __init__(self, batches: Iterable[FindingBatch] = (), where: np.ndarray | None = None) -> None:
        self.batches = list(batches)
        if where is None:
            sizes = [len(b) for b in self.batches]
            where = np.stack([np.repeat(np.arange(len(sizes)), sizes),
                              np.concatenate([np.zeros(0, dtype=np.int64), *map(np.arange, sizes)])], axis=1)
        self.where = np.asarray(where, dtype=np.int64).reshape(-1, 2)

    @classmethod
    def of(cls, findings: Findings | Iterable[Finding]) -> Findings:
        """``findings`` itself when it is a :class:`Findings`, else the findings batched."""
        if isinstance(findings, Findings):
            return findings
        return cls(FindingBatch.of_findings(findings))

    @classmethod
    def concat(cls, parts: Sequence[Findings]) -> Findings:
        """The findings of ``parts`` one after the other."""
        if len(parts) == 1:
            return parts[0]
        offset, wheres = 0, []
        for part in parts:
            wheres.append(part.where + (offset, 0))
            offset += len(part.batches)
        where = np.concatenate([np.zeros((0, 2), dtype=np.int64), *wheres])
        return cls([b for part in parts for b in part.batches], where)

    def __len__(self) -> int:
        return len(self.where)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return list(self.take(np.arange(len(self))[index]))
        batch, row = self.where[index].tolist()
        return self.batches[batch].findings([row])[0]

    def __iter__(self) -> Iterator[Finding]:
        made: list[dict[int, Finding]] = []
        for b, batch in enumerate(self.batches):  # only the rows this sequence holds
            rows = np.unique(self.where[self.where[:, 0] == b, 1]).tolist()
            made.append(dict(zip(rows, batch.findings(rows))))
        for batch, row in self.where.tolist():
            yield made[batch][row]

    def __eq__(self, other: object) -> bool:
        if isinstance(other, (Findings, list, tuple)):
            return list(self) == list(other)
        return NotImplemented

    def __repr__(self) -> str:
        return f"Findings({len(self)} findings in {len(self.batches)} batches)"

    def take(self, positions: np.ndarray) -> Findings:
        """The findings at ``positions`` (report order indices), in that order."""
        return Findings(self.batches, self.where[np.asarray(positions, dtype=np.int64)])

    def in_order(self, per_batch: Callable[[FindingBatch], list]) -> list:
        """``per_batch(batch)`` (one value per row) for every batch, the values gathered
        in report order: how renderers write every row of a batch at once."""
        values = [per_batch(b) for b in self.batches]
        if len(values) == 1 and len(values[0]) == len(self) and np.array_equal(self.where[:, 1], np.arange(len(self))):
            return values[0]
        flat = np.empty(sum(map(len, values)), dtype=object)
        flat[:] = [v for part in values for v in part]
        starts = np.concatenate([[0], np.cumsum([len(part) for part in values])[:-1]]).astype(np.int64)
        return flat[starts[self.where[:, 0]] + self.where[:, 1]].tolist()

    def scatter(self, values: Sequence) -> list[list]:
        """``values`` (one per finding, report order) laid out as each batch's rows, the
        inverse of :meth:`in_order` (None for a row this sequence does not hold)."""
        out = [[None] * len(batch) for batch in self.batches]
        for (batch, row), value in zip(self.where.tolist(), values):
            out[batch][row] = value
        return out

    def positions(self, keep: Callable[[FindingBatch], bool]) -> np.ndarray:
        """Report-order indices of the findings whose batch ``keep`` accepts."""
        accepted = np.array([keep(b) for b in self.batches] or [False], dtype=bool)
        return np.flatnonzero(accepted[self.where[:, 0]]) if len(self) else np.zeros(0, dtype=np.int64)

    def counts(self) -> Counter:
        """Findings per ``(rule slug, severity)``."""
        sizes = np.bincount(self.where[:, 0], minlength=len(self.batches)).tolist()
        counts: Counter = Counter()
        for batch, n in zip(self.batches, sizes):
            if n:
                counts[(batch.rule, batch.severity)] += n
        return counts

    @classmethod
    def __get_pydantic_core_schema__(cls, source: Any, handler: Any) -> core_schema.CoreSchema:
        # validated from a list of findings (or dicts); dumped as that list, so the JSON
        # shape and schema are list[Finding]'s
        items = handler.generate_schema(list[Finding])
        from_list = core_schema.no_info_after_validator_function(cls.of, items)
        return core_schema.json_or_python_schema(
            json_schema=from_list,
            python_schema=core_schema.union_schema([core_schema.is_instance_schema(cls), from_list]),
            serialization=core_schema.plain_serializer_function_ser_schema(list, info_arg=False, return_schema=items),
        )
