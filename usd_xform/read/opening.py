"""Open a USD file as a stage, with one-line errors and no stray diagnostics.

usd-core reports a file it cannot read as a ``Tf.ErrorException`` whose text is a
multi-line dump of C++ function names, and prints warnings (deprecated crate
versions, unresolved references, skipped xformOps) straight to stderr.  Here the
former becomes ``InputError("<path>: <why>")`` and the latter are captured, so a CLI
user sees one line and a service log stays clean.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from pxr import Tf, Usd, Vt

from usd_xform.errors import InputError

__all__ = ["OUT_OF_MEMORY", "USD_SUFFIXES", "captured_diagnostics", "check_usd_file", "composition_errors", "open_stage", "token_strings", "usd_error_reason"]

#: File name suffixes usd-core reads as USD.
USD_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")

#: Longest ``<why>`` kept in an error message.
_MAX_WHY = 240

_TF_ERROR = re.compile(r"Error in '[^']*' at line \d+ in file [^\n]* : '(.*?)'\s*(?=\n\s*Error in |\Z)", re.S)
_PXR_NAMESPACE = re.compile(r"pxrInternal_v[0-9_]+__pxrReserved__::")
_GENERIC = re.compile(r"^Failed to open layer @.*@$")
_UNREADABLE = "usd-core cannot read it as a USD layer"
#: The reason given when reading a file ran out of memory (usd-core's ``std::bad_alloc``,
#: Python's ``MemoryError``): under a memory limit, or a file whose sizes are corrupt.
OUT_OF_MEMORY = "ran out of memory while reading it"
_UNREADABLE_USDZ = "usd-core cannot read it as a usdz package (a zip archive whose first file is a USD layer)"


@contextmanager
def captured_diagnostics(into: list[str] | None = None) -> Iterator[None]:
    """Capture usd-core's warnings and status messages instead of printing them.

    Parameters
    ----------
    into : list of str, optional
        Receives the captured messages' text (one per diagnostic); without it they are
        dropped.  Errors still raise ``Tf.ErrorException`` as usual.
    """
    with Tf.DiagnosticTrap() as trap:
        try:
            yield
        finally:
            if into is not None:
                into.extend(d.commentary for d in (*trap.GetWarnings(), *trap.GetStatuses()))
            trap.Clear()


#: Stands for a token whose bytes are not UTF-8 (Python cannot hold it as a str).
UNDECODABLE_TOKEN = "<token not valid UTF-8>"


def token_strings(value) -> list[str] | None:
    """A token array value as a list of str; None when ``value`` is not an array
    (None, a scalar, a value of a type usd-core does not know).  A token whose bytes
    are not UTF-8 (a corrupt file) becomes :data:`UNDECODABLE_TOKEN` instead of
    raising ``UnicodeDecodeError``."""
    if value is None or isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        return None
    if isinstance(value, Vt.TokenArray):
        try:
            return list(value)  # str already, in one call
        except UnicodeDecodeError:
            pass
    out = []
    for i in range(len(value)):
        try:
            out.append(str(value[i]))
        except UnicodeDecodeError:
            out.append(UNDECODABLE_TOKEN)
    return out


def _why(exc: Exception, file: Path) -> str:
    """The reason in a ``Tf.ErrorException``, without C++ names, shortened to one line."""
    try:
        text = str(exc)
    except UnicodeDecodeError:  # usd-core quotes bytes of the file that are not UTF-8
        return "usd-core cannot parse it: it holds bytes that are not UTF-8 text"
    if "std::bad_alloc" in text:
        return OUT_OF_MEMORY
    messages = [_PXR_NAMESPACE.sub("", m).strip() for m in _TF_ERROR.findall(text)] or [text.strip()]
    specific = list(dict.fromkeys(m for m in messages if not _GENERIC.match(m)))  # each reason once
    if not specific:
        return _UNREADABLE_USDZ if file.suffix.lower() == ".usdz" else _UNREADABLE
    why = " ".join("; ".join(specific).split())  # one line
    for name in {str(file), str(file.resolve())}:
        why = why.replace(f"<{name}> is ", "").replace(f"<{name}> ", "").replace(f"@{name}@", "the file")
    # "/abs/file.usda:4:1: parse error ..." -> "line 4, column 1: parse error ..."
    why = re.sub(re.escape(str(file.resolve())) + r":(\d+):(\d+):\s*", r"line \1, column \2: ", why)
    if len(why) > _MAX_WHY:
        why = why[: _MAX_WHY - 3] + "..."
    return why or _UNREADABLE


def usd_error_reason(exc: Exception, path: str | os.PathLike) -> str:
    """The one-line reason of a ``Tf.ErrorException`` usd-core raised on ``path`` (also
    after opening: a crate file's values are read lazily, so corruption can surface
    while reading them)."""
    return _why(exc, Path(path))


def check_usd_file(path: str | os.PathLike) -> None:
    """Refuse what cannot be a readable USD file, before usd-core reads it.

    Raises
    ------
    InputError
        ``"<path>: <why>"`` for a missing file, a directory, a name without a USD
        suffix, an unreadable or an empty file.
    """
    file = Path(path)
    if not file.exists():
        raise InputError(f"{path}: no such file")
    if file.is_dir():
        raise InputError(f"{path}: is a directory, not a USD file")
    if file.suffix.lower() not in USD_SUFFIXES:
        raise InputError(f"{path}: not a USD file name (expected one of {', '.join(USD_SUFFIXES)})")
    if not os.access(file, os.R_OK):
        raise InputError(f"{path}: permission denied")
    if file.stat().st_size == 0:
        raise InputError(f"{path}: empty file")


def open_stage(path: str | os.PathLike, *, diagnostics: list[str] | None = None,
               mask: Usd.StagePopulationMask | None = None) -> Usd.Stage:
    """Open a USD file (usda, usdc or usdz) as a stage, loading every payload.

    Parameters
    ----------
    path : str or PathLike
    diagnostics : list of str, optional
        Receives usd-core's warnings while opening (deprecated crate version,
        unresolvable references, ...) instead of their going to stderr.
    mask : Usd.StagePopulationMask, optional
        Compose only these prims (with their ancestors and descendants); the
        root layer is still read whole.  None composes the whole stage.

    Returns
    -------
    Usd.Stage
        Composition errors (an unresolvable reference, ...) do not prevent opening;
        list them with :func:`composition_errors`.

    Raises
    ------
    InputError
        ``"<path>: <why>"`` for a missing file, a directory, a name without a USD
        suffix, an unreadable file, or one usd-core cannot parse (random bytes, a
        truncated crate file, a usda syntax error, a broken usdz).
    """
    check_usd_file(path)
    file = Path(path)
    with captured_diagnostics(diagnostics):
        try:
            if mask is None:
                stage = Usd.Stage.Open(str(file), Usd.Stage.LoadAll)
            else:
                stage = Usd.Stage.OpenMasked(str(file), mask, Usd.Stage.LoadAll)
        except Tf.ErrorException as exc:
            raise InputError(f"{path}: {_why(exc, file)}") from None
    if not stage:
        raise InputError(f"{path}: {_UNREADABLE}")
    return stage


def composition_errors(stage: Usd.Stage) -> list[str]:
    """The stage's composition errors (unresolved references, cycles, ...), one line each."""
    return [" ".join(str(error).split()) for error in stage.GetCompositionErrors()]
