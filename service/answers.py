"""Answers as bytes: reports rendered once, in the worker, and spliced into the response.

A worker renders an operation's report itself (the library's ``render_json``, the
SARIF log, a model's ``model_dump_json``) and hands back :class:`RawJSON`, the JSON
text as bytes, or writes it to a file of the request's directory and hands back
:class:`JSONFile`; the input's server path is replaced by the client's name for it
in that text (:class:`Relabel`), never by walking objects.  The server then writes
the answer around it (:func:`answer_json`): the response model's fields in their
order, each serialized as the model would serialize it, the rendered ones copied as
they are (a file in blocks, as the answer is sent).  So a report of 100k findings is
never pickled as objects, validated, nor dumped again, and the answer is byte for
byte what ``model.model_validate(result).model_dump_json()`` gives for the same report.

:func:`server_timing` writes the parts a request's time went to as a
``Server-Timing`` header (seconds in, milliseconds out).

Imported by the server and by the workers: no usd-core here.
"""

from __future__ import annotations

import functools
import os
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, TypeAdapter
from pydantic_core import PydanticUndefined, to_json


@dataclass(frozen=True)
class RawJSON:
    """One JSON value as UTF-8 text, rendered in the worker, copied into the answer as is."""

    data: bytes


class Relabel:
    """The input's real path shown as ``label``, and other paths under ``roots`` shown
    relative to their root (the upload directory or an asset root), in every string
    of a value, of a :class:`RawJSON` or of plain text.

    In JSON text the paths are replaced in their JSON-escaped form: each path is
    absolute, so its escaped form starts with ``/``, which only ever stands for itself
    in JSON text; a match is then a whole run of characters of one string (or key),
    and replacing it there is replacing it in the string.
    """

    def __init__(self, input_path: str | None, label: str = "", roots: Sequence[str] = (),
                 others: Sequence[tuple[str, str]] = ()) -> None:
        prefixes = sorted((root.rstrip(os.sep) + os.sep for root in roots), key=len, reverse=True)
        pairs = [(input_path, label)] if input_path is not None else []
        pairs += others  # more inputs (a diff's new version): (path, label)
        self._pairs = [*pairs, *((prefix, "") for prefix in prefixes)]
        self._json_pairs = [(_escaped(old), _escaped(new)) for old, new in self._pairs]

    def __bool__(self) -> bool:
        """Whether anything is replaced (``Relabel(None)`` replaces nothing)."""
        return bool(self._pairs)

    def text(self, text: str) -> str:
        for old, new in self._pairs:
            text = text.replace(old, new)
        return text

    def json(self, text: str) -> str:
        """``text``, JSON, with the paths replaced inside its strings."""
        for old, new in self._json_pairs:
            text = text.replace(old, new)
        return text

    def value(self, value: Any) -> Any:
        """``value`` (dicts, lists, strings) with every string relabelled."""
        if isinstance(value, str):
            return self.text(value)
        if isinstance(value, dict):
            return {self.text(k) if isinstance(k, str) else k: self.value(v) for k, v in value.items()}
        if isinstance(value, list | tuple):
            return [self.value(v) for v in value]
        return value


def _escaped(text: str) -> str:
    """``text`` as it appears inside a JSON string (pydantic's escaping, quotes dropped)."""
    return to_json(text).decode()[1:-1]


def answer_json(model: type[BaseModel], result: Mapping[str, Any]) -> JSONAnswer:
    """``result`` as the JSON of ``model``: what ``model.model_validate(result).model_dump_json()``
    gives, with every :class:`RawJSON` value (or :class:`JSONFile`) copied in as it is,
    not parsed.

    Raises ``pydantic.ValidationError`` for a value ``model`` does not accept."""
    pieces: list[bytes | JSONFile] = []
    for name, info in model.model_fields.items():
        value = result.get(name, PydanticUndefined)
        pieces.append((b"," if pieces else b"{") + to_json(name) + b":")
        if isinstance(value, RawJSON):
            pieces.append(value.data)
        elif isinstance(value, JSONFile):
            pieces.append(value)
        else:
            if value is PydanticUndefined:
                value = info.get_default(call_default_factory=True)
            adapter = _field_adapter(model, name)
            pieces.append(adapter.dump_json(adapter.validate_python(value)))
    return JSONAnswer([*pieces, b"}"])


@dataclass(frozen=True)
class JSONFile:
    """A JSON value a worker wrote to the file at ``path`` (the report of a synchronous
    request, in its request directory; a job's kept report): copied into the answer
    from the file, never held whole."""

    path: str


class JSONAnswer:
    """An answer's JSON as pieces, bytes and :class:`JSONFile` s, in order: iterating
    gives its bytes, a file in blocks of :data:`BLOCK` bytes.  The files are opened
    here, so the answer can be sent after their directory is removed."""

    BLOCK = 1 << 20

    def __init__(self, pieces: Sequence[bytes | JSONFile]) -> None:
        self._pieces = [open(p.path, "rb") if isinstance(p, JSONFile) else p for p in pieces]  # noqa: SIM115
        self.size = sum(os.fstat(p.fileno()).st_size if not isinstance(p, bytes) else len(p) for p in self._pieces)

    def __iter__(self) -> Iterator[bytes]:
        try:
            for piece in self._pieces:
                if isinstance(piece, bytes):
                    yield piece
                else:
                    yield from iter(lambda handle=piece: handle.read(self.BLOCK), b"")
        finally:
            self.close()

    def close(self) -> None:
        for piece in self._pieces:
            if not isinstance(piece, bytes):
                piece.close()

    def read(self) -> bytes:
        """The whole answer."""
        return b"".join(self)


@functools.cache
def _field_adapter(model: type[BaseModel], name: str) -> TypeAdapter:
    return TypeAdapter(model.model_fields[name].annotation)


def server_timing(parts: Mapping[str, float]) -> str:
    """``Server-Timing`` of ``parts`` (name: seconds): ``upload;dur=812.4, check;dur=...``."""
    return ", ".join(f"{name};dur={seconds * 1000:.1f}" for name, seconds in parts.items())


@contextmanager
def timing(parts: dict[str, float], name: str) -> Iterator[None]:
    """Add the seconds the ``with`` block takes to ``parts[name]``."""
    started = time.perf_counter()
    try:
        yield
    finally:
        parts[name] = parts.get(name, 0.0) + time.perf_counter() - started
