"""JSON rendering: ``{"findings": [...], "summary": {...}}``, the report's pydantic dump.

The findings are written from their columns (:mod:`usd_xform.report.columns`), one
template per batch filled row by row (:mod:`usd_xform.report._jsontext`): the same
bytes as ``report.model_dump_json(indent=indent)``, which makes a
:class:`~usd_xform.report.models.Finding` per finding.
"""

from __future__ import annotations

import numpy as np

from pydantic_core import to_json

from usd_xform.report._jsontext import PYDANTIC, Slot, fill
from usd_xform.report.baseline import Comparison
from usd_xform.report.columns import FindingBatch, Findings
from usd_xform.report.models import CheckReport

__all__ = ["finding_texts", "render_json"]


def _skeleton(batch: FindingBatch, states: list | None = None) -> tuple[dict, list[list]]:
    """The JSON shape of the batch's findings, with a :class:`Slot` per varying value,
    and those values' columns; with ``states`` (a baseline's, per row) a ``baseline`` key last."""
    columns: list[list] = []

    def slot(values: list | None):
        if values is None:
            return None
        columns.append(values)
        return Slot(len(columns) - 1)

    return {
        "file": batch.file,
        "prim": slot(batch.prim),
        "rule": batch.rule,
        "code": batch.code,
        "severity": batch.severity.value,
        # NaN (the default value) is written null, as None is
        "time": slot(None if np.isnan(batch.time).all() else batch.time.tolist()),
        "message": slot(batch.messages),
        "data": {key: slot(values) for key, values in batch.data.items()},
        "joint": slot(batch.joint),
        "attr": slot(batch.attr),
        "layer": slot(batch.layer),
        "instance": slot(None if batch.instance is None else batch.instances()),
        **({"baseline": slot(states)} if states is not None else {}),
    }, columns


def finding_texts(batch: FindingBatch, indent: int | None = 2, level: int = 2, states: list | None = None) -> list[str]:
    """Each finding of ``batch`` as ``model_dump_json`` writes it inside a document,
    on a line at depth ``level`` (2: an item of the report's ``findings``), with
    ``states`` a ``baseline`` key after the finding's fields."""
    skeleton, columns = _skeleton(batch, states)
    return fill(PYDANTIC, skeleton, columns, len(batch), indent, " " * (indent or 0) * level)


def render_json(report: CheckReport, indent: int | None = 2, show_suppressed: bool = False,
                baseline: Comparison | None = None) -> str:
    """The report as JSON text (ends with a newline).  With ``show_suppressed`` a
    ``suppressed`` list (findings, as ``findings`` are written) follows ``findings``.
    With ``baseline``, each finding has ``baseline`` (``new`` or ``unchanged``) and the
    document a last key ``baseline`` (the file, and the ``new``, ``unchanged`` and
    ``absent`` counts); without, neither is written."""
    findings = Findings.of(report.findings)
    rest = report.model_dump_json(indent=indent, exclude={"findings"})
    states = dict(zip(map(id, findings.batches), baseline.per_batch(findings))) if baseline is not None else {}
    if baseline is not None:
        extra = to_json({"baseline": baseline.summary()}, indent=indent).decode()
        rest = rest[:rest.rindex("}")].rstrip() + ("," if rest != "{}" else "") + extra[1:]
    item, outer = ("\n" + " " * (2 * indent), "\n" + " " * indent) if indent is not None else ("", "")
    lists = [("findings", findings, states)] + ([("suppressed", Findings.of(report.suppressed), {})] if show_suppressed else [])
    parts = []
    for name, found, marks in lists:
        texts = found.in_order(lambda batch: finding_texts(batch, indent, states=marks.get(id(batch))))
        key = f'"{name}": ' if indent is not None else f'"{name}":'
        parts.append(key + ("[" + item + ("," + item).join(texts) + outer + "]" if texts else "[]"))
    if rest == "{}":  # no other field
        tail = outer[:1] + "}"
    else:
        tail = "," + rest[1:]
    return "".join(["{", outer, ("," + outer).join(parts), tail, "\n"])
