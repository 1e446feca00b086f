"""File paths as an HTML report shows them: relative to the checked files' common
directory, the full path on hover.

Files checked by absolute path fill a table with ``/studio/show/seq/shot/...`` prefixes
that say nothing the header does not: :class:`PathView` shows each path under
:func:`common_directory` (in a field, a data value, or inside a message such as "authored
in /studio/.../asset.usda") as the rest of it, in a ``<span class="path">`` whose
``title`` is the full path, and lets it wrap between its names
(:func:`usd_xform.report.page.breakable`).  Paths elsewhere stay whole.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable

from usd_xform.report.page import breakable, esc

__all__ = ["PathView", "common_directory"]

#: What ends a path inside a message: spaces, the ``@`` of asset paths, brackets,
#: punctuation between list items, quotes, and the ``:`` of file-format arguments.
_PATH_END = r"\s@,;()\[\]{}'\"<>:"


def common_directory(files: Iterable[str]) -> str:
    """The deepest directory holding every one of ``files`` (as written: absolute or
    relative), ``""`` when there is none worth taking off (none, ``/``, or absolute
    and relative paths mixed)."""
    folders = [os.path.dirname(f) for f in files]
    if not folders:
        return ""
    try:
        base = os.path.commonpath(folders)
    except ValueError:  # absolute and relative mixed
        return ""
    return "" if base in ("", os.sep) else base


class PathView:
    """Shows the paths under ``common_directory(files)`` relative to it (see the module
    docstring); every method returns HTML."""

    def __init__(self, files: Iterable[str]) -> None:
        self.base = common_directory(files)
        self._prefix = self.base + os.sep if self.base else ""
        self._inside = re.compile(re.escape(self._prefix) + f"[^{_PATH_END}]+") if self.base else None

    def relative(self, path: str) -> str:
        """``path`` without the common directory (unchanged when not under it)."""
        return path[len(self._prefix):] if self._prefix and path.startswith(self._prefix) else path

    def path(self, value: str) -> str:
        """A value that is a path as a whole (a field, a data value)."""
        if not self._prefix or not value.startswith(self._prefix):
            return self.text(value)
        return f'<span class="path" title="{esc(value)}">{breakable(self.relative(value))}</span>'

    def text(self, text: str) -> str:
        """Any text (a message), each path under the common directory shortened."""
        if self._inside is None:
            return breakable(text)
        parts, last = [], 0
        for match in self._inside.finditer(text):
            parts += [breakable(text[last:match.start()]), self.path(match.group())]
            last = match.end()
        return "".join(parts) + breakable(text[last:])
