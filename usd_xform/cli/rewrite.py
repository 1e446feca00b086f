"""``usd-xform rewrite``: put prims on world-space targets, authoring their locals.

Examples::

    usd-xform rewrite shot.usda --targets layout.json -o shot.placed.usda
    usd-xform rewrite shot.usda --targets layout.json --overlay layout.fix.usda --keep-children
    usd-xform rewrite shot.usdc --targets aim.json --in-place --ops common --format json
    usd-xform rewrite shot.usda --targets layout.json -o shot.placed.usda --report rewrite.html

Targets JSON (world matrices are rows, USD's row-vector convention):

    {"targets": [
       {"prim": "/World/A", "world": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[5,0,0,1]]},
       {"prim": "/World/B", "match": "/World/C"},
       {"prim": "/World/D", "aim": {"at": "/World/E", "aim_axis": "+X", "up_axis": "+Y",
                                    "up": {"mode": "scene"}}, "time": [1, 24]}],
     "time": null}

"time": null (default time), a number, a list of numbers, or "all" (every authored
sample time of the prims involved); a target's own "time" overrides the top level.
"""

from __future__ import annotations

import argparse
from functools import partial

from usd_xform.cli._limits import add_limit_options, limits_from
from usd_xform.cli._output import add_output_options, add_report_options, emit_model_report, output_mode, written_file
from usd_xform.isolation import run_isolated


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "rewrite",
        help="put prims on world-space targets (matrix, another prim, aim) by authoring their locals",
        description=(
            "Solve each target's local transform (local = world @ inverse(parent world)), parents "
            "first, and author it keeping the prim's op stack shape when it can hold it exactly "
            "(else a matrix op, and the report says why)."
        ),
        epilog="examples:" + __doc__.split("Examples::", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("file", metavar="FILE", help="USD file (.usda, .usdc, .usd, .usdz)")
    parser.add_argument("--targets", required=True, metavar="T.json", help="targets JSON file")
    out = parser.add_mutually_exclusive_group(required=True)
    add_output_options(out, "the edits")
    parser.add_argument("--ops", choices=["preserve", "common", "matrix"], default="preserve",
                        help="op stack form: keep the prim's shape (default), XformCommonAPI, or one matrix op")
    parser.add_argument("--keep-children", action="store_true",
                        help="children keep their world transforms (default: they follow the rewritten prim)")
    add_report_options(parser, ("text", "json", "html"))
    add_limit_options(parser, timeout=None)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from usd_xform.rewrite import render_text, rewrite_file  # here, so other subcommands start faster

    mode, output = output_mode(args)
    job = partial(rewrite_file, args.file, args.targets, output=output, mode=mode, ops=args.ops,
                  keep_children=args.keep_children)
    report = run_isolated(job, (), limits_from(args), args.file, writes=written_file(args, args.file))
    from usd_xform.rewrite.html import render_html

    emit_model_report(args, report, render_text, render_html)
    return 0
