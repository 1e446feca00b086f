"""Receive a ``multipart/form-data`` upload, streaming it to disk under a size limit.

The form has the USD file in the field ``file`` and, optionally, the operation's
options as a JSON object in the field ``options`` (a job's form also names its
``operation``).  The body is parsed as it
arrives (python-multipart's streaming parser): the file goes straight to the
request's own directory, and the request is refused with 413 as soon as it
exceeds the limit (or at once when ``Content-Length`` says it will), with 415 as
soon as the part's file name has an extension that is not a USD one.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

from python_multipart.multipart import MultipartParser, parse_options_header
from python_multipart.exceptions import MultipartParseError
from starlette.requests import ClientDisconnect, Request

from service.errors import RequestInvalid, UnsupportedMediaType, UploadTooLarge

#: File extensions accepted for uploads.
USD_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")
_FORM_OVERHEAD = 1 << 16  # headers and boundaries beyond the file and the options
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


@dataclass
class Upload:
    """What a form carried: the saved file, its name as sent, and its text fields
    (``files``: every file field's saved path and name as sent, for a form of several)."""

    path: Path
    filename: str
    fields: dict[str, str] = field(default_factory=dict)
    files: dict[str, tuple[Path, str]] = field(default_factory=dict)

    @property
    def options(self) -> str | None:
        """The ``options`` field's text, if sent."""
        return self.fields.get("options")


def usd_suffix(name: str) -> str | None:
    """The USD extension ``name`` ends with (lower-cased), or None."""
    lowered = name.lower()
    return next((suffix for suffix in USD_SUFFIXES if lowered.endswith(suffix)), None)


def safe_filename(name: str) -> str:
    """A file name fit for the staging directory, keeping the (lower-cased) USD extension.

    Directory parts are dropped and anything but ``[A-Za-z0-9._-]`` becomes ``_``.
    """
    base = name.replace("\\", "/").rsplit("/", 1)[-1]
    suffix = usd_suffix(base) or ""
    stem = _UNSAFE.sub("_", base[: len(base) - len(suffix)]).strip("._-")[:100] or "upload"
    return stem + suffix


@dataclass
class _Part:
    name: str | None = None
    filename: str | None = None
    headers: dict[str, bytes] = field(default_factory=dict)


async def receive_upload(
    request: Request, directory: Path, max_bytes: int, max_options: int, fields: tuple[str, ...] = ("options",),
    files: tuple[str, ...] = ("file",), required: tuple[str, ...] | None = None,
) -> Upload:
    """Stream the form of ``request`` into ``directory`` and return what it held.

    ``fields`` are the text fields the form may have besides the file fields ``files``
    (those of ``required``, default all, must be there; the first sent is
    :attr:`Upload.path`; ``file`` is saved in ``directory``, any other in its own folder
    there, as two may have the same name); ``max_bytes`` bounds the files together,
    ``max_options`` each text field.

    Raises
    ------
    UploadTooLarge
        The file is larger than ``max_bytes`` (413).
    UnsupportedMediaType
        The file's name does not end in .usd/.usda/.usdc/.usdz (415).
    RequestInvalid
        The body is not a well-formed form with a ``file`` field (422).
    """
    _, params = parse_options_header(request.headers.get("content-type", ""))
    boundary = params.get(b"boundary")
    if not boundary:
        raise RequestInvalid("multipart body without a boundary")
    declared = request.headers.get("content-length")
    if declared and declared.isdigit() and int(declared) > max_bytes + max_options + _FORM_OVERHEAD:
        raise UploadTooLarge(f"upload of {int(declared)} bytes exceeds the limit of {max_bytes} bytes")

    state = _FormState(directory, max_bytes, max_options, fields, files)
    parser = MultipartParser(boundary, state.callbacks())
    try:
        async for chunk in request.stream():
            parser.write(chunk)
        parser.finalize()
    except MultipartParseError as exc:
        raise RequestInvalid(f"malformed multipart body: {exc}") from None
    except ClientDisconnect:
        raise RequestInvalid("the client disconnected during the upload") from None
    finally:
        state.close()
    missing = [name for name in (files if required is None else required) if name not in state.files]
    if missing or not state.files:
        what = "the USD file to process" if files == ("file",) else "a USD file"
        raise RequestInvalid(f"the form has no '{(missing or files)[0]}' field ({what})")
    texts = {name: value.decode("utf-8", "replace") for name, value in state.fields.items()}
    path, filename = next(iter(state.files.values()))
    return Upload(path=path, filename=filename, fields=texts, files=dict(state.files))


class _FormState:
    """Callbacks of the streaming parser: route each part's bytes where they belong."""

    def __init__(self, directory: Path, max_bytes: int, max_options: int, fields: tuple[str, ...],
                 files: tuple[str, ...] = ("file",)) -> None:
        self.directory = directory
        self.file_fields = files
        self.files: dict[str, tuple[Path, str]] = {}
        self.max_bytes = max_bytes
        self.max_options = max_options
        self.allowed = fields
        self.part = _Part()
        self.header_field = b""
        self.header_value = b""
        self.sink: BinaryIO | None = None
        self.size = 0
        self.fields: dict[str, bytearray] = {}

    def callbacks(self) -> dict:
        return {
            "on_part_begin": self._part_begin,
            "on_header_field": lambda data, start, end: self._add("header_field", data[start:end]),
            "on_header_value": lambda data, start, end: self._add("header_value", data[start:end]),
            "on_header_end": self._header_end,
            "on_headers_finished": self._headers_finished,
            "on_part_data": self._part_data,
            "on_part_end": self._part_end,
        }

    def _add(self, attr: str, data: bytes) -> None:
        setattr(self, attr, getattr(self, attr) + data)

    def _part_begin(self) -> None:
        self.part = _Part()

    def _header_end(self) -> None:
        self.part.headers[self.header_field.decode("latin-1").lower()] = self.header_value
        self.header_field = self.header_value = b""

    def _headers_finished(self) -> None:
        _, params = parse_options_header(self.part.headers.get("content-disposition", b""))
        self.part.name = params.get(b"name", b"").decode("utf-8", "replace")
        filename = params.get(b"filename")
        self.part.filename = filename.decode("utf-8", "replace") if filename is not None else None
        if self.part.name in self.file_fields:
            if self.part.name in self.files:
                raise RequestInvalid(f"the form has more than one '{self.part.name}' field; send one file per field")
            self._open_file(self.part.name, self.part.filename or "")
        elif self.part.name in self.allowed:
            if self.part.name in self.fields:
                raise RequestInvalid(f"the form has more than one '{self.part.name}' field")
            self.fields[self.part.name] = bytearray()
        else:
            *others, last = [f"'{name}'" for name in (*self.file_fields, *self.allowed)]
            expected = f"{', '.join(others)} and {last}" if others else last
            raise RequestInvalid(f"unknown form field '{self.part.name}' (expected {expected})")

    def _open_file(self, name: str, filename: str) -> None:
        if not filename:
            raise RequestInvalid(f"the '{name}' field has no file name; send it as a file upload")
        if usd_suffix(filename) is None:
            raise UnsupportedMediaType(f"{filename}: not a USD file (expected one of {', '.join(USD_SUFFIXES)})")
        folder = self.directory
        if name != "file":  # a form of several files (old, new): a folder each, as they may have the same name
            folder = self.directory / name
            folder.mkdir()
        path = folder / safe_filename(filename)
        self.files[name] = (path, filename)
        self.sink = open(path, "wb")  # noqa: SIM115 - closed in _part_end / close

    def _part_data(self, data: bytes, start: int, end: int) -> None:
        if self.sink is not None:
            self.size += end - start
            if self.size > self.max_bytes:
                raise UploadTooLarge(f"{self.files[self.part.name][1]}: upload exceeds the limit of {self.max_bytes} bytes")
            self.sink.write(data[start:end])
        elif self.part.name in self.fields:
            value = self.fields[self.part.name]
            value += data[start:end]
            if len(value) > self.max_options:
                raise UploadTooLarge(f"the '{self.part.name}' field exceeds {self.max_options} bytes")

    def _part_end(self) -> None:
        if self.sink is not None:
            self.sink.close()
            self.sink = None

    def close(self) -> None:
        self._part_end()
