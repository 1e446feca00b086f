"""The result cache: a file whose bytes, composed layers, options and tool version are
unchanged is not checked again.

An entry is one JSON file, named by the hash of the file's real path, the effective
:class:`~usd_xform.check.CheckOptions`, the usd-xform and usd-core versions.  It holds
the SHA-256 of the file's bytes, every layer the file composes (sublayers,
references, payloads, value clips and the files clip templates expand to, variants
included: :func:`usd_xform.read.composition.layer_dependencies`, walked layer by layer)
as ``(identifier, resolved path, SHA-256)``, the identifiers that did not resolve, and
the :class:`~usd_xform.report.models.FileReport` as its columns.  An entry is valid
when the file hashes the same, every identifier resolves to the same path (the
resolver asked again: an asset that would now resolve elsewhere invalidates it) whose
bytes hash the same, and every unresolved identifier still does not resolve (adding
the missing file invalidates it): the stage is not opened on a warm run.

Where: ``$USD_XFORM_CACHE_DIR``, else ``.usd-xform-cache/`` beside the config that
governs the file (:mod:`usd_xform.config`), else ``$XDG_CACHE_HOME/usd-xform``
(``~/.cache/usd-xform``).  Entries are written to a temporary file in the cache
directory and renamed over the entry (``os.replace``), so that concurrent writers (two
runs, Dask workers on shared storage) leave one whole entry; a reader never sees half
of one.  An entry that does not parse, or does not hold what an entry holds, is
recomputed and replaced, never trusted.  Only a file that was read is stored: a file
with an ``error`` (unreadable, timed out, out of memory) is checked again next time,
and so is one whose dependencies are not files (another resolver's assets).  Fixes
are never served from or written to the cache.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from usd_xform.check.options import CheckOptions, FixOptions
from usd_xform.report.columns import VERBATIM, FindingBatch, Findings
from usd_xform.report.models import Checked, FileReport

__all__ = ["CACHE_DIR_ENV", "ResultCache", "check_and_store", "default_cache_dir"]

#: Overrides every other cache location.
CACHE_DIR_ENV = "USD_XFORM_CACHE_DIR"
#: The cache directory's name beside a config file.
CACHE_DIR_NAME = ".usd-xform-cache"
ENTRY_FORMAT = 2
_BLOCK = 1 << 20


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/usd-xform`` (default ``~/.cache/usd-xform``)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "usd-xform"


def file_digest(path: str) -> str | None:
    """SHA-256 of the file's bytes (a package-relative path: of its package), None
    when it is no readable file."""
    if path.endswith("]") and "[" in path:
        path = path[:path.index("[")]
    digest = hashlib.sha256()
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):  # a FIFO, a device: never opened here
            return None
        with open(path, "rb") as handle:
            while block := handle.read(_BLOCK):
                digest.update(block)
    except OSError:
        return None
    return digest.hexdigest()


def _entry_name(file: str, options: CheckOptions) -> str:
    """The entry's path in its cache directory.  The path as given and the working
    directory are part of it: a report names its file (and layers) as they were given."""
    from pxr import Usd

    from usd_xform import __version__

    where = [file, "" if os.path.isabs(file) else os.getcwd(), os.path.realpath(file)]
    key = json.dumps([__version__, list(Usd.GetVersion()), where, options.model_dump(mode="json")], sort_keys=True)
    digest = hashlib.sha256(key.encode()).hexdigest()
    return os.path.join(digest[:2], digest + ".json")


def _resolve(identifier: str) -> str:
    from pxr import Ar

    return str(Ar.GetResolver().Resolve(identifier))


# -- the report as JSON columns ------------------------------------------------------

def _batch_data(batch: FindingBatch) -> dict[str, Any]:
    return {"rule": batch.rule, "code": batch.code, "severity": batch.severity.value, "prim": batch.prim,
            "time": batch.times(), "messages": batch.messages, "data": batch.data, "joint": batch.joint,
            "attr": batch.attr, "layer": batch.layer,
            "instance": None if batch.instance is None else batch.instance.tolist()}


def _batch_of(file: str, data: dict[str, Any]) -> FindingBatch:
    time = np.array([np.nan if t is None else t for t in data["time"]], dtype=np.float64)
    instance = None if data["instance"] is None else np.array(data["instance"], dtype=np.int64)
    return FindingBatch(file=file, rule=data["rule"], code=data["code"], severity=data["severity"], prim=data["prim"],
                        time=time, template=VERBATIM, args=(data["messages"],), data=data["data"], joint=data["joint"],
                        attr=data["attr"], layer=data["layer"], instance=instance)


def _findings_data(found) -> dict[str, Any]:
    findings = Findings.of(found)
    return {"batches": [_batch_data(b) for b in findings.batches], "where": findings.where.tolist()}


def _findings_of(file: str, data: dict[str, Any]) -> Findings:
    batches = [_batch_of(file, b) for b in data["batches"]]
    where = np.asarray(data["where"], dtype=np.int64).reshape(-1, 2)
    if len(where) and (where[:, 0].max() >= len(batches) or (where < 0).any()
                       or any(r >= len(batches[b]) for b, r in where.tolist())):
        raise ValueError("rows out of range")
    return Findings(batches, where)


def _report_data(report: FileReport) -> dict[str, Any]:
    """The report's findings, its findings suppressed in the asset, and what was checked."""
    return {"findings": _findings_data(report.findings), "suppressed": _findings_data(report.suppressed),
            "checked": report.checked.model_dump()}


def _report_of(file: str, data: dict[str, Any]) -> FileReport:
    return FileReport(file=file, findings=_findings_of(file, data["findings"]),
                      suppressed=_findings_of(file, data["suppressed"]), checked=Checked(**data["checked"]))


# -- dependencies --------------------------------------------------------------------

def composed_layers(file: str) -> tuple[list, list[list[str]], list[str]] | None:
    """The layers ``file`` composes, opened (kept alive by the caller while it checks,
    so that the check reads the same ones), as ``[identifier, resolved]`` pairs, and
    the identifiers that did not resolve; None when the file does not open as a layer."""
    from pxr import Sdf, Tf

    from usd_xform.read.composition import layer_dependencies
    from usd_xform.read.opening import captured_diagnostics

    try:
        with captured_diagnostics():
            return _walk(file, Sdf, layer_dependencies)
    except Tf.ErrorException:  # the check names what is wrong with it
        return None


def _walk(file: str, Sdf, layer_dependencies) -> tuple[list, list[list[str]], list[str]] | None:
    root = Sdf.Layer.FindOrOpen(file)
    if root is None:
        return None
    opened, pending, seen = [root], [root], {root.realPath}
    dependencies: list[list[str]] = []
    unresolved: set[str] = set()
    while pending:
        for dep in layer_dependencies(pending.pop()):
            if not dep.resolved:
                unresolved.add(dep.identifier)
                continue
            if dep.resolved in seen:
                continue
            seen.add(dep.resolved)
            dependencies.append([dep.identifier, dep.resolved])
            layer = Sdf.Layer.FindOrOpen(dep.resolved)
            if layer is not None:
                opened.append(layer)
                pending.append(layer)
    return opened, dependencies, sorted(unresolved)


def check_and_store(path: str, options: CheckOptions, fix: FixOptions | None, jobs: int,
                    entry: str | None) -> FileReport:
    """:func:`usd_xform.check.check_file`, and with a cache ``entry`` (its path:
    :meth:`ResultCache.entry`; no fix) the report stored there when the file was read:
    what a worker runs for a file the cache did not have."""
    from usd_xform.check.engine import check_file

    if entry is None or fix is not None:
        return check_file(path, options, fix, jobs)
    file_hash = file_digest(path)
    layers = composed_layers(path) if file_hash is not None else None
    report = check_file(path, options, fix, jobs)
    if layers is not None and report.error is None:
        _opened, dependencies, unresolved = layers
        hashed = [[identifier, resolved, file_digest(resolved)] for identifier, resolved in dependencies]
        if all(digest is not None for *_, digest in hashed):
            _store(Path(entry),
                   {"format": ENTRY_FORMAT, "sha256": file_hash, "dependencies": hashed, "unresolved": unresolved,
                    "report": _report_data(report)})
    return report


def _store(entry: Path, data: dict) -> None:
    """Write ``entry`` atomically; a cache that cannot be written is no error (the
    check's result stands)."""
    from usd_xform.edits.session import atomic_write

    try:
        text = json.dumps(data, separators=(",", ":"))
        entry.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(entry, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    except (OSError, TypeError, ValueError):  # read-only storage; a value JSON does not hold
        pass


class ResultCache:
    """The cache as one run sees it: where each file's entries live
    (``discovery``: the run's :class:`usd_xform.config.Discovery`), and
    :meth:`lookup` of the reports that are still valid."""

    def __init__(self, discovery=None) -> None:
        self.discovery = discovery
        self._digests: dict[str, str | None] = {}

    def directory(self, file: str) -> str:
        """The cache directory of ``file`` (see the module docstring)."""
        explicit = os.environ.get(CACHE_DIR_ENV)
        if explicit:
            return os.path.abspath(explicit)
        config = self.discovery.config_path(file) if self.discovery is not None else None
        if config is not None:
            return str(config.parent / CACHE_DIR_NAME)
        return str(default_cache_dir())

    def _digest(self, path: str) -> str | None:  # a dependency shared by many files is hashed once a run
        if path not in self._digests:
            self._digests[path] = file_digest(path)
        return self._digests[path]

    def entry(self, file: str, options: CheckOptions) -> str:
        """The path of ``file``'s entry under ``options``."""
        return os.path.join(self.directory(file), _entry_name(file, options))

    def lookup(self, file: str, options: CheckOptions) -> FileReport | None:
        """The stored report of ``file`` under ``options`` when its entry is valid, else None."""
        entry = Path(self.entry(file, options))
        try:
            data = json.loads(entry.read_text(encoding="utf-8"))
            if data.get("format") != ENTRY_FORMAT or data["sha256"] != file_digest(file):
                return None
            for identifier, resolved, digest in data["dependencies"]:
                if _resolve(identifier) != resolved or self._digest(resolved) != digest:
                    return None
            if any(_resolve(identifier) for identifier in data["unresolved"]):
                return None
            return _report_of(file, data["report"])
        except FileNotFoundError:
            return None
        except (OSError, ValueError, TypeError, KeyError, AttributeError):  # corrupt: recomputed and replaced
            return None

    def lookups(self, files: Iterable[str], options_of) -> list[FileReport | None]:
        """:meth:`lookup` of each file under ``options_of(file)``."""
        return [self.lookup(f, options_of(f)) for f in files]
