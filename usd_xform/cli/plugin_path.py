"""``usd-xform plugin-path``.

Prints the directory of usd-xform's UsdValidation plugin (its ``plugInfo.json``), for
``PXR_PLUGINPATH_NAME``: with it set, any UsdValidation client finds the rules as
validators (keyword ``usdXform``) without importing usd-xform first::

    PXR_PLUGINPATH_NAME=$(usd-xform plugin-path) python my_validation.py

Prints only the path (it reads no USD and imports neither usd-core nor numpy).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path


def register(subparsers) -> None:
    parser = subparsers.add_parser("plugin-path", help="print the UsdValidation plugin directory",
                                   description=__doc__.split("\n\n", 1)[1],
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    spec = importlib.util.find_spec("usd_xform.usdvalidation")  # located, not imported (that loads usd-core)
    sys.stdout.write(f"{Path(spec.origin).parent}\n")
    return 0
