"""The ``usd-xform`` command line: one module per subcommand.

Each subcommand module exposes ``register(subparsers)``, which adds its parser and
sets ``func`` to a callable ``(args) -> int``.  Only the module of the subcommand being
run is imported (the others cost seconds of usd-core and numpy imports), with the
cyclic garbage collector paused (about a tenth of the imports' CPU time goes to
collections that find nothing to free); ``--help`` lists them from
:data:`SUBCOMMANDS`.  Exit codes: 0 success, 1 findings at or above ``--fail-on``
(check) or a change (diff), 2 usage error or unreadable input.  A
:class:`usd_xform.errors.UsdXformError` is printed as one line on stderr, never as a
traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from usd_xform.collector import collection_paused
from usd_xform.errors import UsdXformError

#: Subcommand modules and their one-line summaries, in the order ``--help`` lists them.
SUBCOMMANDS = {
    "check": "run the transform rules on USD files (text, JSON, SARIF; safe fixes)",
    "mirror": "mirror left/right joints of skeletons and Xform hierarchies",
    "rewrite": "put prims on world-space targets by recomputing their local transforms",
    "decompose": "print translate/rotate/scale/shear of prims' local transforms",
    "diff": "what moved between two versions of an asset, in the world, by cause",
    "units": "convert an asset's metersPerUnit / upAxis, keeping every point in place",
    "rules": "list the check rules and their docs",
    "config": "print the settings (usd-xform.toml, pyproject.toml) that govern a path",
    "plugin-path": "print the UsdValidation plugin directory (for PXR_PLUGINPATH_NAME)",
    "serve": "run the HTTP service",
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # exit 2 with one line, as argparse does, plus a hint
        self.exit(2, f"{self.prog}: error: {message}\n(see {self.prog} --help)\n")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``usd-xform`` parser; only ``command``'s own module is imported and registered."""
    from usd_xform import __version__

    parser = _Parser(prog="usd-xform", description="Validate and fix transforms in USD assets.")
    parser.add_argument("--version", action="version", version=f"usd-xform {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    subparsers.required = True
    for name, summary in SUBCOMMANDS.items():
        if name == command:
            importlib.import_module(f"usd_xform.cli.{name.replace('-', '_')}").register(subparsers)
        else:
            subparsers.add_parser(name, help=summary)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    command = next((word for word in argv if not word.startswith("-")), None)
    with collection_paused():  # the subcommand's imports: objects that all stay, nothing to collect
        parser = build_parser(command if command in SUBCOMMANDS else None)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except UsdXformError as exc:
        print(f"usd-xform {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("usd-xform: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
