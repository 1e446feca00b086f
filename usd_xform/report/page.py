"""The self-contained HTML page the reports share: escaping, numbers, the document.

A page makes no request of its own: its CSS is inline, its pictures are inline SVG,
it has no script, and its Content-Security-Policy (``default-src 'none'``) forbids the
browser any load or script, so that a string from a USD file that escaped the escaping
still could not fetch or run anything.  Everything that comes from a file (prim and
attribute names, asset paths, layer identifiers, messages, data) goes through
:func:`esc`.
"""

from __future__ import annotations

import html
import math
import re
from collections.abc import Callable, Iterable
from typing import Any

#: No loads, no scripts: inline styles and SVG only.
CONTENT_SECURITY_POLICY = "default-src 'none'; style-src 'unsafe-inline'; img-src data:"

CSS = """
body{font:14px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0;color:#212529;background:#f8f9fa}
header{background:#212529;color:#f8f9fa;padding:14px 24px}
header h1{margin:0;font-size:20px}
header p{margin:4px 0 0;color:#ced4da;overflow-wrap:anywhere}
main{padding:16px 24px;max-width:1400px}
section{background:#fff;border:1px solid #dee2e6;border-radius:6px;margin:0 0 16px;padding:12px 16px}
h2{font-size:17px;margin:4px 0 10px}
h3{font-size:15px;margin:10px 0 6px}
table{border-collapse:collapse;margin:6px 0;font-size:13px}
th,td{border:1px solid #dee2e6;padding:3px 7px;text-align:left;vertical-align:top}
th{background:#f1f3f5}
td.n{text-align:right;font-variant-numeric:tabular-nums;font-family:ui-monospace,monospace}
code,.mono{font-family:ui-monospace,SFMono-Regular,Menlo,monospace;font-size:12.5px;word-break:break-all}
.badge{display:inline-block;border-radius:10px;padding:0 8px;font-size:12px;font-weight:600;color:#fff}
.error{background:#c92a2a}.warning{background:#e67700}.info{background:#1864ab}.ok{background:#2b8a3e}
.cards{display:flex;flex-wrap:wrap;gap:10px}
.card{border:1px solid #dee2e6;border-radius:6px;padding:8px;background:#fcfcfd;max-width:660px}
.card .where{font-weight:600;word-break:break-all}
.pair{display:flex;gap:6px;align-items:flex-start;flex-wrap:wrap}
.numbers{margin-bottom:4px}.numbers .note{white-space:nowrap}
.matrix td{font-family:ui-monospace,monospace;font-size:11.5px;text-align:right;padding:1px 5px}
.matrix tr.r0 td{color:#c2255c}.matrix tr.r1 td{color:#2b8a3e}.matrix tr.r2 td{color:#1864ab}
.note{color:#495057;font-size:13px}
.views{display:flex;gap:8px;flex-wrap:wrap}
details{margin:6px 0}
summary{cursor:pointer;font-weight:600}
.legend span{margin-right:14px}
.words,.words code,.words .mono{word-break:normal;overflow-wrap:normal}
.path{text-decoration:underline dotted #adb5bd}
.nw{white-space:nowrap}
ul.counts{margin:0;padding:0;list-style:none}ul.counts li{display:inline}
ul.counts li+li:before{content:"\\00b7";margin:0 6px;color:#868e96}
"""

#: Longest run of characters :func:`breakable` leaves without a break opportunity.
LONGEST_RUN = 64
_RUN = re.compile(r"[^\s/]{%d,}" % (LONGEST_RUN + 1))
#: Characters after or before which a browser may break a line inside a word
#: (brackets, ``!``, ``?``, ``-``, ...): a word holding one is kept on one line.
_BREAKS = re.compile(r"[^\w.:@'\"&<>=+*#$%^`~|]")


def esc(value: Any) -> str:
    """``value`` as text safe inside HTML/SVG element content and quoted attributes."""
    return html.escape(str(value), quote=True)


def number(x: float | None, digits: int = 6) -> str:
    """A float for people (``digits`` significant digits; ``nan``/``inf`` as such; None as a dash)."""
    if x is None:
        return "\u2014"
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return f"{x:.{digits}g}"


def value_text(value: Any) -> str:
    """Any JSON-like value as compact text (not escaped): numbers with :func:`number`,
    lists in brackets, mappings as ``key: value``."""
    return _value(value, str, str)


def value_html(value: Any, show: Callable[[str], str] = esc) -> str:
    """:func:`value_text` as HTML: each string through ``show`` (default :func:`esc`),
    the rest escaped."""
    return _value(value, show, esc)


def _value(value: Any, show: Callable[[str], str], plain: Callable[[str], str]) -> str:
    if value is None:
        return plain("\u2014")
    if isinstance(value, bool):
        return plain(str(value).lower())
    if isinstance(value, float):
        return plain(number(value))
    if isinstance(value, dict):
        return "{" + ", ".join(f"{plain(str(k))}: {_value(v, show, plain)}" for k, v in value.items()) + "}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_value(v, show, plain) for v in value) + "]"
    return show(value) if isinstance(value, str) else plain(str(value))


def breakable(text: str, keep: int = 0) -> str:
    """``text`` escaped, with a line-break opportunity (``<wbr>``) after every ``/``
    and every :data:`LONGEST_RUN` characters of a longer run without a space or slash,
    and none elsewhere inside a word (one with brackets or dashes, where a browser
    would break, is a ``nowrap`` span): a path wraps between its names, never inside a
    word, so a table column is never narrower than its words.  A text of at most ``keep``
    characters stays whole (a prim path that fits is not broken up)."""
    if len(text) <= keep:
        return esc(text)

    def pieces(part: str) -> str:
        if not part or part.isspace():
            return esc(part)
        long = _RUN.fullmatch(part)
        chunks = [part[i:i + LONGEST_RUN] for i in range(0, len(part), LONGEST_RUN)] if long else [part]
        return "<wbr>".join(f"<span class='nw'>{esc(c)}</span>" if _BREAKS.search(c) else esc(c) for c in chunks)

    return "/<wbr>".join(
        "".join(pieces(p) for p in re.split(r"(\s+)", segment)) for segment in text.split("/")
    )


def severity_badge(severity: str) -> str:
    return f'<span class="badge {esc(severity)}">{esc(severity)}</span>'


def table(headers: Iterable[str], rows: Iterable[Iterable[str]], cls: str = "") -> str:
    """A table of already-escaped cells (``headers`` are escaped here)."""
    headers = list(headers)
    head = f"<thead><tr>{''.join(f'<th>{esc(h)}</th>' for h in headers)}</tr></thead>" if any(headers) else ""
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    klass = f' class="{cls}"' if cls else ""
    return f"<table{klass}>{head}<tbody>{body}</tbody></table>"


def matrix_table(M, caption: str = "") -> str:
    """A 4x4 matrix as a small table, basis rows coloured like the drawn axes."""
    rows = []
    for i, row in enumerate(M):
        cells = "".join(f"<td>{esc(number(float(v), 5))}</td>" for v in row)
        rows.append(f'<tr class="r{i}">{cells}</tr>')
    cap = f"<div class='note'>{esc(caption)}</div>" if caption else ""
    return f'<div class="numbers">{cap}<table class="matrix"><tbody>{"".join(rows)}</tbody></table></div>'


def document(title: str, subtitle: str, sections: Iterable[str]) -> str:
    """The whole page: ``title`` and ``subtitle`` are escaped here, ``sections`` are HTML."""
    from usd_xform import __version__

    return (
        "<!DOCTYPE html>\n"
        '<html lang="en"><head><meta charset="utf-8">'
        f'<meta http-equiv="Content-Security-Policy" content="{CONTENT_SECURITY_POLICY}">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{esc(title)}</title><style>{CSS}</style></head>\n<body>"
        f"<header><h1>{esc(title)}</h1><p>{esc(subtitle)}</p></header>\n<main>\n"
        + "\n".join(sections)
        + f'\n<p class="note">usd-xform {esc(__version__)}</p></main></body></html>\n'
    )
