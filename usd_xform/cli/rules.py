"""``usd-xform rules [RULE] [--format text|json]``.

Lists every check rule (code, slug, severity, fix safety, whether it is in the
default selection, summary); with RULE (a slug or code), prints that rule's full
documentation.  Rules marked ``off`` run only when selected (``check --select
RULE``, ``--extend-select RULE`` or ``--select ALL``).
"""

from __future__ import annotations

import argparse
import json
import sys

from usd_xform.check import all_rules, get_rule


def register(subparsers) -> None:
    parser = subparsers.add_parser("rules", help="list the check rules", description=__doc__.split("\n\n", 1)[1])
    parser.add_argument("rule", nargs="?", metavar="RULE", help="show this rule's documentation (slug or code)")
    parser.add_argument("--format", choices=("text", "json"), default="text", help="output format (default text)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    rules = [get_rule(args.rule)] if args.rule else all_rules()
    if args.format == "json":
        data = [r.metadata() for r in rules]
        sys.stdout.write(json.dumps(data[0] if args.rule else data, indent=2) + "\n")
    elif args.rule:
        rule = rules[0]
        sys.stdout.write(f"{rule.code} {rule.slug} ({rule.severity.value}, fix: {rule.fix.value}, "
                         f"default: {_on(rule)})\n\n{rule.doc.strip()}\n")
    else:
        width = max(len(r.slug) for r in rules)
        for r in rules:
            sys.stdout.write(f"{r.code}  {r.slug:<{width}}  {r.severity.value:<7}  {r.fix.value:<6}  {_on(r):<3}  {r.summary}\n")
        sys.stdout.write("\n(on/off: in the default selection or not; select an off rule with --select or --extend-select)\n")
    return 0


def _on(rule) -> str:
    return "on" if rule.default else "off"
