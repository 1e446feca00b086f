"""The options shared by the subcommands: where edits go (``-o OUT | --overlay OUT |
--in-place``) and where the report goes (``--format``, ``--report FILE``).

They map onto :class:`usd_xform.edits.EditSession` modes: ``output`` (the input with
the edits, written to OUT), ``overlay`` (only the edits, in a layer that sublayers
the input) and ``in_place`` (the input replaced atomically).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path



def add_output_options(group, what: str) -> None:
    """Add the three options to ``group`` (``parser.add_mutually_exclusive_group()``);
    ``what`` names what ``-o`` writes in with the input ("the mirrored rig", "the fixes")."""
    group.add_argument("-o", "--output", metavar="OUT", help=f"write the input with {what} to OUT (.usda/.usdc/.usd/.usdz)")
    group.add_argument("--overlay", metavar="OUT", help="write only the edits to OUT, a layer that sublayers the input")
    group.add_argument("--in-place", action="store_true", help="replace the input (atomically)")


def output_mode(args: argparse.Namespace) -> tuple[str | None, str | None]:
    """``(mode, path)`` of the options given: ``("output", OUT)``, ``("overlay", OUT)``,
    ``("in_place", None)``, or ``(None, None)`` when none was."""
    if args.in_place:
        return "in_place", None
    if args.overlay:
        return "overlay", args.overlay
    if args.output:
        return "output", args.output
    return None, None


def written_file(args: argparse.Namespace, input_file: str) -> str | None:
    """The file the options given write: OUT, ``input_file`` for ``--in-place``, or None."""
    mode, path = output_mode(args)
    return input_file if mode == "in_place" else path


# -- the report: --format and --report FILE -------------------------------------------

_HTML_SUFFIXES = (".html", ".htm")


def add_report_options(parser, formats: tuple[str, ...]) -> None:
    """``--format`` (one of ``formats``, default text) and ``--report FILE``."""
    parser.add_argument("--format", choices=formats, default=None,
                        help="report format (default text; html when --report FILE ends in .html)")
    parser.add_argument("--report", metavar="FILE",
                        help="write the report to FILE (atomically) instead of standard output")


def report_format(args: argparse.Namespace) -> str:
    """The report format asked for: ``--format``, else html for a ``--report`` FILE
    ending in .html/.htm, else text."""
    if args.format:
        return args.format
    return "html" if args.report and args.report.lower().endswith(_HTML_SUFFIXES) else "text"


def emit_report(args: argparse.Namespace, text: str) -> None:
    """Write ``text`` to the ``--report`` FILE (atomically: a work file beside it, then
    renamed over it) or to standard output."""
    if not args.report:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
        return
    from usd_xform.edits.session import write_text_file

    write_text_file(Path(args.report), text, f"--report {args.report}")


def emit_model_report(args: argparse.Namespace, report, render_text, render_html) -> None:
    """Emit a pydantic ``report`` in the format asked for: ``render_text(report)``,
    its JSON, or ``render_html(report)``."""
    fmt = report_format(args)
    if fmt == "html":
        emit_report(args, render_html(report))
    else:
        emit_report(args, report.model_dump_json(indent=2) if fmt == "json" else render_text(report))
