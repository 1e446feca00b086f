"""JSON text of many objects of one shape, byte for byte what a whole-document dump
writes for each of them at its place in the document.

Two encoders are matched: pydantic-core's (``model_dump_json``: shortest float text
of its own, ``null`` for NaN and infinities, UTF-8 kept) for the JSON report, and the
standard library's ``json.dumps`` (``repr`` floats, ``NaN`` / ``Infinity``, ASCII
escapes) for SARIF.

An object's shape is written once by the encoder itself, as a *skeleton* whose
varying values are placeholders (:class:`Slot`); :func:`fill` then puts each row's
value texts in.  Both encoders indent a nested value by its depth only, so a value's
text is its own dump with its continuation lines moved right by the indent of the
line it starts on.  A column of strings with nothing to escape (no quote, backslash
or unprintable character; ASCII only for the standard library's encoder) goes in as
it is, between quotes: most paths and messages are written without being encoded.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Sequence
from typing import Any

import pydantic_core

__all__ = ["PYDANTIC", "STDLIB", "Encoder", "Slot", "fill"]

_MARK = "\x01"


class Slot(str):
    """A placeholder for column ``index`` in a skeleton (a string no real value is)."""

    def __new__(cls, index: int) -> Slot:
        return super().__new__(cls, f"{_MARK}{index}{_MARK}")


_SLOT = re.compile(r'"\\u0001(\d+)\\u0001"')


class Encoder:
    """One JSON encoder: ``dump(value, indent) -> str``, ``texts(values, prefix,
    indent) -> list[str]`` (each value's text on a line indented by ``prefix``), and
    ``plain(values)``: whether every value is a string it writes as it is, in quotes."""

    def __init__(self, dump: Callable[[Any, int | None], str], scalar: Callable[[list], list[str] | None],
                 ascii_only: bool) -> None:
        self.dump = dump
        self._scalar = scalar
        self._ascii_only = ascii_only

    def plain(self, values: list) -> bool:
        # (unprintable also takes in characters an encoder writes as they are, e.g. U+2028: they are encoded)
        if set(map(type, values)) != {str}:
            return False
        joined = "".join(values)
        return (joined.isprintable() and '"' not in joined and "\\" not in joined
                and (joined.isascii() or not self._ascii_only))

    def texts(self, values: list, prefix: str, indent: int | None) -> list[str]:
        found = self._scalar(values)
        if found is not None:
            return found
        texts = []
        for value in values:
            text = self.dump(value, indent)
            texts.append(text.replace("\n", "\n" + prefix) if indent is not None and "\n" in text else text)
        return texts


def _pydantic_dump(value: Any, indent: int | None) -> str:
    return pydantic_core.to_json(value, indent=indent, inf_nan_mode="null").decode()


def _pydantic_scalars(values: list) -> list[str] | None:
    # a value a line (a string holds no raw newline): when no value spans lines, each
    # line is that value's text anywhere
    if not values:
        return []
    text = pydantic_core.to_json(values, indent=0, inf_nan_mode="null").decode()
    if text.count("\n") != len(values) + 1:  # "[", a line per value, "]"
        return None
    return text[2:-2].split(",\n")


_encode_str = json.encoder.encode_basestring_ascii
_FLOAT = float.__repr__
_INT = int.__repr__


def _stdlib_scalar(value: Any) -> str | None:
    if isinstance(value, str):
        return _encode_str(value)
    if value is None:
        return "null"
    if value is True:
        return "true"
    if value is False:
        return "false"
    if isinstance(value, int):
        return _INT(value)
    if isinstance(value, float):
        if math.isfinite(value):
            return _FLOAT(value)
        return "NaN" if value != value else ("Infinity" if value > 0 else "-Infinity")
    return None


def _stdlib_scalars(values: list) -> list[str] | None:
    texts = [_stdlib_scalar(v) for v in values]
    return None if None in texts else texts


def _stdlib_dump(value: Any, indent: int | None) -> str:
    text = _stdlib_scalar(value)
    return json.dumps(value, indent=indent) if text is None else text


PYDANTIC = Encoder(_pydantic_dump, _pydantic_scalars, ascii_only=False)  # (writes UTF-8)
STDLIB = Encoder(_stdlib_dump, _stdlib_scalars, ascii_only=True)  # (escapes what is not ASCII)


def fill(encoder: Encoder, skeleton: Any, columns: Sequence[list], rows: int, indent: int | None,
         prefix: str = "") -> list[str]:
    """The text of ``skeleton`` once per row (``rows`` of them), its :class:`Slot` ``i``
    replaced by the text of that row's value in ``columns[i]``.  ``prefix`` is the
    indent of the line the object starts on (its continuation lines get it).  A column
    of :meth:`Encoder.plain` strings goes in as it is, between quotes of the template."""
    text = encoder.dump(skeleton, indent)
    if indent is not None and prefix:
        text = text.replace("\n", "\n" + prefix)
    template, texts, place = [], [], 0
    for match in _SLOT.finditer(text):
        template.append(text[place:match.start()].replace("%", "%%"))
        values = columns[int(match.group(1))]
        if encoder.plain(values):
            template.append('"%s"')
            texts.append(values)
        else:
            start = text.rfind("\n", 0, match.start())
            line = text[start + 1:match.start()]
            lead = ("" if start >= 0 else prefix) + line[:len(line) - len(line.lstrip(" "))]
            template.append("%s")
            texts.append(encoder.texts(values, lead, indent))
        place = match.end()
    if not texts:
        return [text] * rows
    template.append(text[place:].replace("%", "%%"))
    row_template = "".join(template)
    return [row_template % row for row in zip(*texts)]
