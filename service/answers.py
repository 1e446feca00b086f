"""Answers as bytes: reports rendered once, in the worker, and spliced into the response.

A worker renders an operation's report itself (the library's ``render_json``, the
SARIF log, a model's ``model_dump_json``) and hands back :class:`RawJSON`, the JSON
text as bytes; the input's server path is replaced by the client's name for it in
that text (:class:`Relabel`), never by walking objects.  The server then writes the
answer around those bytes (:func:`answer_json`): the response model's fields in
their order, each serialized as the model would serialize it, the ``RawJSON`` ones
copied as they are.  So a report of 100k findings is never pickled as objects,
validated, nor dumped again, and the answer is byte for byte what
``model.model_validate(result).model_dump_json()`` gives for the same report.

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

    def __init__(self, input_path: str | None, label: str = "", roots: Sequence[str] = ()) -> None:
        prefixes = sorted((root.rstrip(os.sep) + os.sep for root in roots), key=len, reverse=True)
        pairs = [(input_path, label)] if input_path is not None else []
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
        """``value`` (dicts, lists, strings, :class:`RawJSON`) with every string relabelled."""
        if isinstance(value, str):
            return self.text(value)
        if isinstance(value, RawJSON):
            return RawJSON(self.json(value.data.decode()).encode())
        if isinstance(value, dict):
            return {self.text(k) if isinstance(k, str) else k: self.value(v) for k, v in value.items()}
        if isinstance(value, list | tuple):
            return [self.value(v) for v in value]
        return value


def _escaped(text: str) -> str:
    """``text`` as it appears inside a JSON string (pydantic's escaping, quotes dropped)."""
    return to_json(text).decode()[1:-1]


def answer_json(model: type[BaseModel], result: Mapping[str, Any]) -> bytes:
    """``result`` as the JSON of ``model``: what ``model.model_validate(result).model_dump_json()``
    gives, with every :class:`RawJSON` value copied in as it is (not parsed).

    Raises ``pydantic.ValidationError`` for a value ``model`` does not accept."""
    fields = []
    for name, info in model.model_fields.items():
        value = result.get(name, PydanticUndefined)
        if isinstance(value, RawJSON):
            data = value.data
        else:
            if value is PydanticUndefined:
                value = info.get_default(call_default_factory=True)
            adapter = _field_adapter(model, name)
            data = adapter.dump_json(adapter.validate_python(value))
        fields.append(to_json(name) + b":" + data)
    return b"{" + b",".join(fields) + b"}"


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
