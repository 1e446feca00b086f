"""numpy -> USD: author op stacks and write edits (output, overlay, in place; atomically).

:class:`EditSession` opens an input for editing and writes the result;
:func:`author_local` puts a local matrix on a prim's op stack (:func:`author_locals`:
on many prims at once, batched by stack shape); :func:`set_value`
writes one attribute value at one time without changing any other time (every
transform writer goes through it).  All are shared by rewrite, mirror and
``check --fix``.
"""

from __future__ import annotations

from usd_xform.edits.author import OP_FORMS, AuthorResult, author_local
from usd_xform.edits.batch import author_locals
from usd_xform.edits.session import EditMode, EditSession
from usd_xform.edits.values import set_value

__all__ = ["OP_FORMS", "AuthorResult", "EditMode", "EditSession", "author_local", "author_locals", "set_value"]
