"""Baselines: the findings a repository already has, recorded so that only new ones fail.

A finding's *fingerprint* is what stays when unrelated things change: the file (relative
to the baseline file's directory, ``/``-separated), the prim, the rule code, the joint,
the PointInstancer instance and the attribute.  No message, no measured value, no
severity, and no time: retiming an animation or adding keys does not make a known
finding new.  The same problem at more times than recorded is new, though: a baseline
records how many findings share each fingerprint (``count``), and a run's findings of
one fingerprint are matched to it in report order (by time, the default value first);
the ones beyond the count are ``new``, a count not reached leaves the rest ``absent``
(gone: fixed, or the prim renamed).  Only the files a run checked (and could read)
can have gone findings: a run over some files (a pre-commit hook's) leaves the
others' entries alone, and so does :func:`write_baseline`.

SARIF's ``partialFingerprints`` (:func:`partial_fingerprints`) are the same fields
without the file (SARIF pairs them with the result's artifact location), hashed, with
the occurrence of that fingerprint in its file: ``<sha256 hex>:<n>``, as GitHub's
``primaryLocationLineHash``.

The file is JSON (``{"usd-xform-baseline": 1, "findings": [...]}``, entries sorted,
each with its ``count`` and the first finding's ``rule`` and ``message`` to read),
written atomically.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from usd_xform.errors import InputError
from usd_xform.report.columns import FindingBatch, Findings
from usd_xform.report.finding import Severity
from usd_xform.report.models import CheckReport

__all__ = ["Baseline", "Comparison", "compare", "fingerprint_digest", "load_baseline", "partial_fingerprints",
           "write_baseline"]

FORMAT_KEY = "usd-xform-baseline"
FORMAT_VERSION = 1
#: The ``partialFingerprints`` key of SARIF results.
FINGERPRINT_KEY = "usdXformFinding/v1"
#: Fingerprint fields after the file, in order.
KEY_FIELDS = ("prim", "code", "joint", "instance", "attr")


def _keys(batch: FindingBatch) -> list[tuple]:
    """Each row's ``(prim, code, joint, instance, attr)``."""
    n = len(batch)
    return list(zip(batch.prim, [batch.code] * n, batch.column("joint"), batch.instances(), batch.column("attr")))


def _report_keys(findings: Findings) -> list[tuple]:
    """``(file, prim, code, joint, instance, attr)`` of every finding, in report order."""
    return findings.in_order(lambda batch: [(batch.file, *key) for key in _keys(batch)])


def fingerprint_digest(key: tuple) -> str:
    """The hash of ``(prim, code, joint, instance, attr)`` (32 hex digits)."""
    return hashlib.sha256(json.dumps(list(key)).encode()).hexdigest()[:32]


def partial_fingerprints(findings: Findings) -> list[str]:
    """Each finding's SARIF partial fingerprint (report order): the hash of its
    fingerprint fields without the file, and its occurrence among its file's findings
    of the same fields."""
    seen: Counter = Counter()
    out = []
    for key in _report_keys(findings):
        out.append(f"{fingerprint_digest(key[1:])}:{seen[key]}")
        seen[key] += 1
    return out


@dataclass
class Baseline:
    """A baseline file: ``counts`` per fingerprint ``(file relative to directory, prim,
    code, joint, instance, attr)``, and each entry's ``rule`` and ``message`` as recorded."""

    path: Path
    counts: Counter = field(default_factory=Counter)
    info: dict[tuple, dict] = field(default_factory=dict)

    @property
    def directory(self) -> Path:
        return self.path.parent

    def relative(self, file: str) -> str:
        """``file`` as the baseline names it: relative to its directory, ``/``-separated."""
        return Path(os.path.relpath(os.path.abspath(file), self.directory)).as_posix()


def load_baseline(path: str | os.PathLike) -> Baseline:
    """Read the baseline at ``path``.

    Raises
    ------
    InputError
        It cannot be read, is not JSON, or is not a usd-xform baseline (one line).
    """
    path = Path(os.path.abspath(path))
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"--baseline {path}: cannot read it: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"--baseline {path}: not a baseline file (invalid JSON: {exc})") from None
    if not isinstance(data, dict) or data.get(FORMAT_KEY) != FORMAT_VERSION or not isinstance(data.get("findings"), list):
        raise InputError(f"--baseline {path}: not a usd-xform baseline (expected {{\"{FORMAT_KEY}\": {FORMAT_VERSION}, "
                         "\"findings\": [...]}, as --write-baseline writes)")
    baseline = Baseline(path)
    for i, entry in enumerate(data["findings"]):
        try:
            key = (str(entry["file"]), str(entry["prim"]), str(entry["code"]), entry.get("joint"), entry.get("instance"),
                   entry.get("attr"))
            count = int(entry.get("count", 1))
        except (TypeError, KeyError, ValueError, AttributeError):
            raise InputError(f"--baseline {path}: finding {i} is not an entry with file, prim and code") from None
        baseline.counts[key] += count
        baseline.info.setdefault(key, {"rule": entry.get("rule"), "message": entry.get("message")})
    return baseline


def _checked_files(report: CheckReport, baseline: Baseline) -> dict[str, str]:
    """The run's readable files as the baseline names them -> as the report does."""
    files = [r.file for r in report.files if r.error is None]
    return {baseline.relative(f): f for f in files}


def write_baseline(path: str | os.PathLike, report: CheckReport, previous: Baseline | None = None) -> None:
    """Record ``report``'s findings in the baseline file ``path`` (atomically).  The
    entries of files the run did not check, or could not read, are kept from the file
    already there (or ``previous``)."""
    from usd_xform.edits.session import write_text_file

    target = Path(os.path.abspath(path))
    baseline = Baseline(target)
    if previous is None and target.is_file():
        try:
            previous = load_baseline(target)
        except InputError:
            previous = None  # replaced
    checked = _checked_files(report, baseline)
    entries: dict[tuple, dict] = {}
    findings = Findings.of(report.findings)
    rules = findings.in_order(lambda batch: [batch.rule] * len(batch))
    messages = findings.in_order(lambda batch: batch.messages)
    for (file, *key), rule, message in zip(_report_keys(findings), rules, messages):
        full = (baseline.relative(file), *key)
        entry = entries.setdefault(full, {"rule": rule, "message": message, "count": 0})
        entry["count"] += 1
    if previous is not None:
        for key, count in previous.counts.items():
            rel = Path(os.path.relpath(previous.directory / key[0], target.parent)).as_posix()
            moved = (rel, *key[1:])
            if rel not in checked and moved not in entries:
                entries[moved] = {**previous.info[key], "count": count}
    rows = [{"file": k[0], **dict(zip(KEY_FIELDS, k[1:])), **v} for k, v in entries.items()]
    rows.sort(key=lambda r: (r["file"], r["prim"], r["code"], r["joint"] or "", r["instance"] if r["instance"] is not None
                             else -1, r["attr"] or ""))
    text = json.dumps({FORMAT_KEY: FORMAT_VERSION, "findings": rows}, indent=1, ensure_ascii=False) + "\n"
    write_text_file(target, text, f"--write-baseline {path}")


@dataclass
class Comparison:
    """A run's findings against a baseline.

    ``states``: ``new`` or ``unchanged`` per finding, in report order;
    ``absent``: the baseline's findings of checked files that no finding matched, one
    dict per finding (``file`` as the report names it, ``prim``, ``code``, ``joint``,
    ``instance``, ``attr``, ``rule``, ``message`` as recorded).
    """

    baseline: Baseline
    states: list[str]
    severities: list[Severity]
    absent: list[dict]

    @property
    def new(self) -> int:
        return self.states.count("new")

    @property
    def unchanged(self) -> int:
        return len(self.states) - self.new

    def worst_new(self) -> Severity | None:
        """The highest severity among the new findings (None: none is new)."""
        found = {s for s, state in zip(self.severities, self.states) if state == "new"}
        return max(found, key=lambda s: s.rank, default=None)

    def per_batch(self, findings: Findings) -> list[list[str | None]]:
        """``states`` laid out as each batch's rows (None for a row not in the report)."""
        return findings.scatter(self.states)

    def summary_line(self) -> str:
        """``N new, M known (baseline), K gone``."""
        return f"{self.new} new, {self.unchanged} known (baseline), {len(self.absent)} gone"

    def summary(self) -> dict:
        """What the JSON report adds: the baseline file and the counts."""
        return {"file": str(self.baseline.path), "new": self.new, "unchanged": self.unchanged, "absent": len(self.absent)}


def compare(report: CheckReport, baseline: Baseline) -> Comparison:
    """Which findings of ``report`` ``baseline`` knows (see the module docstring)."""
    findings = Findings.of(report.findings)
    used: Counter = Counter()
    states = []
    for file, *key in _report_keys(findings):
        full = (baseline.relative(file), *key)
        known = used[full] < baseline.counts.get(full, 0)
        used[full] += 1
        states.append("unchanged" if known else "new")
    checked = _checked_files(report, baseline)
    absent = []
    for full, count in sorted(baseline.counts.items(), key=lambda item: repr(item[0])):
        if full[0] in checked and count > used[full]:
            entry = {"file": checked[full[0]], **dict(zip(KEY_FIELDS, full[1:])), **baseline.info[full]}
            absent += [entry] * (count - used[full])
    severities = findings.in_order(lambda batch: [batch.severity] * len(batch))
    return Comparison(baseline, states, severities, absent)
