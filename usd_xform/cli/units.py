"""``usd-xform units FILE --meters-per-unit M --up-axis Y|Z (-o OUT | --overlay OUT | --in-place)
[--format text|json]``.

Converts an asset's own metrics, as Scene Optimizer's "edit stage metrics" does: sets
the root layer's ``metersPerUnit`` and ``upAxis`` and authors one corrective on each
root prim (the topmost Xformables), as its outermost ops (``xformOp:scale:unitsResolve``,
``xformOp:rotateX:unitsResolve``), so that every world-space point keeps its place in
metres.  The input is untouched unless --in-place; the output is written atomically.
Exit status 0, or 2 with one line on stderr for a bad value or an input that cannot be
read (or whose own metrics are invalid).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict

from usd_xform.cli._output import add_output_options, output_mode
from usd_xform.errors import UsageError


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "units",
        help="convert an asset's metersPerUnit / upAxis, keeping every point in place",
        description=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("file", metavar="FILE", help="a .usd/.usda/.usdc/.usdz file")
    parser.add_argument("--meters-per-unit", type=float, required=True, metavar="M",
                        help="the new metersPerUnit (0.01: centimetres, 1: metres)")
    parser.add_argument("--up-axis", type=str.upper, choices=("Y", "Z"), required=True, help="the new upAxis")
    where = parser.add_mutually_exclusive_group()
    add_output_options(where, "its new metrics")
    parser.add_argument("--format", choices=("text", "json"), default="text")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from usd_xform.edits.units import convert_metrics

    mode, destination = output_mode(args)
    if mode is None:
        raise UsageError("units needs where to write: -o OUT, --overlay OUT or --in-place")
    report = convert_metrics(args.file, args.meters_per_unit, args.up_axis, mode, destination)
    if args.format == "json":
        print(json.dumps(asdict(report), indent=2))
        return 0
    before, after = report.before, report.after
    print(f"{report.file}: {before['meters_per_unit']:g} m/unit {before['up_axis']}-up -> "
          f"{after['meters_per_unit']:g} m/unit {after['up_axis']}-up; {len(report.corrected)} root prim(s) corrected "
          f"-> {report.output}")
    for entry in report.corrected:
        ops = ", ".join(f"{name} = {value}" for name, value in entry["ops"].items()) or "nothing to change"
        print(f"  {entry['prim']}: {ops}")
    return 0


__all__ = ["register", "run"]
