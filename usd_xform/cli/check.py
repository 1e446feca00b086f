"""`usd-xform check` (placeholder until its module lands)."""

from __future__ import annotations


def register(subparsers) -> None:
    parser = subparsers.add_parser("check", help="(not yet available)")
    parser.set_defaults(func=lambda args: parser.error("not yet available"))
