"""Which files a request may touch: paths under the asset roots, uploads in their own directory.

Pure path arithmetic (no USD), used by the server to resolve ``{"path": ...}`` inputs
and output paths, and by the workers to vet every layer an input would make
usd-core open (:mod:`service.layer_deps`).

A path is *inside* a set of roots when it is, after resolving symlinks
(``os.path.realpath``), one of the roots or below one.  A request path is refused
with 403 when it leaves its root lexically (``..``) or through a symlink.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path

from usd_xform.errors import OutputError, UsageError, UsdXformError


class PathRefused(UsdXformError):
    """A path outside the asset roots (by ``..``, a symlink or an absolute path)."""

    http_status = 403


class PathNotFound(UsdXformError):
    """A path input that does not exist under the asset roots."""

    http_status = 404


def is_inside(path: str | os.PathLike, roots: Iterable[str | os.PathLike]) -> bool:
    """Whether ``path`` (symlinks resolved) is one of ``roots`` or below one.

    ``roots`` are expected to be real paths already (see :class:`service.core.config.Settings`).
    """
    real = os.path.realpath(path)
    return any(_below(real, os.fspath(root)) for root in roots)


def _below(path: str, root: str) -> bool:
    return path == root or path.startswith(root.rstrip(os.sep) + os.sep)


def resolve_input(path: str, roots: Sequence[Path], directories: bool = False) -> Path:
    """The real path of an existing input file (or, with ``directories``, directory)
    named by a request.

    A relative ``path`` is looked up under each root in turn (the first that has it
    wins); an absolute one must lie under a root.

    Raises
    ------
    PathRefused
        No roots are configured, or the path leaves its root by ``..`` or a symlink.
    PathNotFound
        No root holds such a file.
    """
    what = "file or directory" if directories else "file"
    for candidate in _candidates(path, roots):
        if candidate.is_file() or (directories and candidate.is_dir()):
            return candidate
        if candidate.exists():
            raise UsageError(f"{path}: not a {what}")
    raise PathNotFound(f"{path}: no such {what} under the asset roots")


def resolve_output(path: str, roots: Sequence[Path]) -> Path:
    """The real path an output file named by a request is written to.

    The file need not exist; its directory must, under a root.  A symlink at the
    destination must point inside the roots too.
    """
    candidates = list(_candidates(path, roots))
    for candidate in candidates:
        if candidate.parent.is_dir():
            return candidate
    raise OutputError(f"{path}: the output directory does not exist under the asset roots")


def _candidates(path: str, roots: Sequence[Path]) -> Iterable[Path]:
    """Real paths ``path`` may denote, one per root it may belong to; refuses escapes."""
    if not roots:
        raise PathRefused(f"{path}: path inputs are disabled (no USD_XFORM_ASSET_ROOTS configured)")
    if not path or "\0" in path:
        raise UsageError("path: must be a non-empty path")
    given = Path(path)
    if given.is_absolute():
        lexical = Path(os.path.normpath(given))
        owners = [root for root in roots if _below(str(lexical), str(root))]
        if not owners:
            raise PathRefused(f"{path}: outside the asset roots")
        pairs = [(owners[0], lexical)]
    else:
        pairs = [(root, Path(os.path.normpath(root / given))) for root in roots]
        if not all(_below(str(lexical), str(root)) for root, lexical in pairs):
            raise PathRefused(f"{path}: leaves the asset root by '..'")
    for _, lexical in pairs:
        real = Path(os.path.realpath(lexical))
        if not is_inside(real, roots):
            raise PathRefused(f"{path}: a symlink leads outside the asset roots")
        yield real
