"""The ``-o OUT | --overlay OUT | --in-place`` options shared by the subcommands that write.

They map onto :class:`usd_xform.edits.EditSession` modes: ``output`` (the input with
the edits, written to OUT), ``overlay`` (only the edits, in a layer that sublayers
the input) and ``in_place`` (the input replaced atomically).
"""

from __future__ import annotations

import argparse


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
