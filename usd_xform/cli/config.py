"""``usd-xform config [PATH] [--config FILE] [--isolated]``.

Prints the settings ``usd-xform check`` would use for PATH (default: the current
directory), one ``key = value`` line each, TOML, followed by where the value comes
from: the config file, or ``default``.  The rule selection and tolerances
(``select``, ``ignore``, ``shear-tolerance``, ...) are PATH's own config's; the
settings of the run (``fail-on``, ``format``, ``jobs``, ...) those of the config
governing the current directory, as ``check`` takes them.  Then the
``per-path-ignores`` of PATH's config and whether they match PATH, and the result
cache directory.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from usd_xform.config import FILE_SETTINGS, Settings, setting_actions


def register(subparsers) -> None:
    parser = subparsers.add_parser("config", help="print the settings that govern a path",
                                   description=__doc__.split("\n\n", 1)[1],
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("path", nargs="?", default=".", metavar="PATH", help="a USD file or directory (default: .)")
    parser.add_argument("--config", metavar="FILE", help="the settings of FILE, as `check --config FILE` takes them")
    parser.add_argument("--isolated", action="store_true", help="no config file: the defaults")
    parser.set_defaults(func=run)


def _toml(value) -> str:
    return json.dumps(value, ensure_ascii=False)


def run(args: argparse.Namespace) -> int:
    from usd_xform.check.cache import ResultCache

    settings = Settings.of({}, args.config, args.isolated)
    own = settings.discovery.config_for(args.path)
    out = sys.stdout
    if own is None:
        out.write(f"# {args.path}: no config file governs it (defaults)\n")
    else:
        out.write(f"# {args.path}: governed by {own.path}\n")
    for key, action in setting_actions().items():
        config = own if action.dest in FILE_SETTINGS else settings.run_config
        value = settings.values(config)[action.dest] if config is not None else action.default
        source = str(config.path) if config is not None and action.dest in config.values else "default"
        line = f"{key} = {_toml(value)}" if value is not None else f"# {key} (not set)"
        out.write(f"{line:<48} # {source}\n")
    if own is not None and own.per_path_ignores:
        out.write("\n[per-path-ignores]\n")
        for glob, codes in own.per_path_ignores:
            applies = "applies" if own.matches(glob, args.path) else "does not apply"
            out.write(f"{_toml(glob) + ' = ' + _toml(list(codes)):<48} # {own.path} ({applies})\n")
    if os.path.isdir(args.path) or os.path.isfile(args.path):
        out.write(f"\n# result cache: {ResultCache(settings.discovery).directory(args.path)}\n")
    return 0

