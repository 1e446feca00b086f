"""``usd-xform diff OLD NEW [--time T] [--position-tolerance D] [--angle-tolerance DEG]
[--scale-tolerance R] [--format text|json|html] [--report FILE] [--git]``.

Compares the world transforms of two versions of an asset, as a viewer sees them:
every prim by path, every skeleton joint (bind, rest and each animation sample) and
every PointInstancer instance (by ids where authored, else by index), at the default
time and at each time sample of either version (--time T: that time only).  A prim
that moved only with an ancestor is not listed (the ancestor counts it among its
descendants); a prim re-authored with other ops that evaluate the same did not move
(it is listed as restacked, information).  Exit 0 when nothing moved beyond the
tolerances, 1 when something did, 2 for an error.

--git makes it git's external diff driver (git config diff.usd.command 'usd-xform
diff --git', and '*.usd* diff=usd' in .gitattributes): it takes git's seven
arguments (path old-file old-hex old-mode new-file new-hex new-mode), prints the text
report under a 'diff --usd-xform a/PATH b/PATH' header and exits 0.  Both files are
read in worker processes at once (see --timeout and --max-memory).
"""

from __future__ import annotations

import argparse
import sys

from usd_xform.cli._limits import add_limit_options, limits_from
from usd_xform.cli._output import add_report_options, emit_model_report
from usd_xform.diff import ANGLE_TOLERANCE, POSITION_TOLERANCE, SCALE_TOLERANCE, DiffOptions, diff_files, render_text
from usd_xform.errors import UsageError, UsdXformError

#: git's external diff arguments: path old-file old-hex old-mode new-file new-hex new-mode.
GIT_ARGUMENTS = 7


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "diff",
        help="what moved between two versions of an asset, in the world, by cause",
        description=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("files", nargs="*", metavar="OLD NEW", help="the two versions (.usd/.usda/.usdc/.usdz); "
                        "with --git, git's seven arguments")
    parser.add_argument("--git", action="store_true", help="run as git's external diff driver (seven arguments, exit 0)")
    parser.add_argument("--time", type=float, metavar="T", help="compare at this time code only")
    parser.add_argument("--position-tolerance", type=float, metavar="D",
                        help=f"stage units (default {POSITION_TOLERANCE:g} times the scene size: the largest extent of "
                        "the prims' world translations, both versions, default time)")
    parser.add_argument("--angle-tolerance", type=float, default=ANGLE_TOLERANCE, metavar="DEG",
                        help=f"degrees (default {ANGLE_TOLERANCE:g})")
    parser.add_argument("--scale-tolerance", type=float, default=SCALE_TOLERANCE, metavar="R",
                        help=f"relative, for scale factors and shear (default {SCALE_TOLERANCE:g})")
    add_report_options(parser, ("text", "json", "html"))
    add_limit_options(parser, timeout=None)
    parser.set_defaults(func=run)


def _options(args: argparse.Namespace) -> DiffOptions:
    return DiffOptions(time=args.time, position_tolerance=args.position_tolerance,
                       angle_tolerance=args.angle_tolerance, scale_tolerance=args.scale_tolerance)


def run(args: argparse.Namespace) -> int:
    if args.git:
        return run_git(args)
    if len(args.files) != 2:
        raise UsageError(f"expected two files, OLD and NEW (got {len(args.files)}); with --git, git's seven arguments")
    old, new = args.files
    report = diff_files(old, new, _options(args), limits_from(args, workers=2))
    from usd_xform.diff.html import render_html

    emit_model_report(args, report, render_text, render_html)
    return 1 if report.changed else 0


def run_git(args: argparse.Namespace) -> int:
    """git's external diff protocol: a header and the text report on standard output,
    exit 0 (an unreadable version is one line under the header, so git goes on)."""
    if len(args.files) == 1:  # an unmerged path: git passes only the path
        sys.stdout.write(f"* Unmerged path {args.files[0]}\n")
        return 0
    if len(args.files) != GIT_ARGUMENTS:
        raise UsageError(f"--git: expected git's {GIT_ARGUMENTS} arguments (path old-file old-hex old-mode new-file "
                         f"new-hex new-mode), got {len(args.files)}")
    path, old, _, _, new, _, _ = args.files
    sys.stdout.write(f"diff --usd-xform a/{path} b/{path}\n")
    try:
        report = diff_files(old, new, _options(args), limits_from(args, workers=2), labels=(f"a/{path}", f"b/{path}"))
    except UsdXformError as exc:
        sys.stdout.write(f"usd-xform diff: {str(exc).replace(old, f'a/{path}').replace(new, f'b/{path}')}\n")
        return 0
    sys.stdout.write(render_text(report))
    sys.stdout.flush()
    return 0
