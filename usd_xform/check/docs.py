"""``docs/rules.md``, generated from the rule registry.

Run ``python -m usd_xform.check.docs [PATH]`` (default ``docs/rules.md``) after adding
or changing a rule; a test checks the file is in sync.
"""

from __future__ import annotations

import sys
from pathlib import Path

from usd_xform.check.rules import Rule, all_rules

HEADER = """# usd-xform check rules

Generated from the rule registry by `python -m usd_xform.check.docs`; do not edit.
`usd-xform rules` lists the same rules, `usd-xform rules SLUG` prints one.
Codes are never reused.  Select or ignore rules by slug or code
(`usd-xform check --select sheared-local,XF003`).  Without `--select` the *default
selection* runs: every rule marked on by default below; `--extend-select XF013` adds a
rule to it, `--select ALL` runs every rule.  Fix safety: *safe* fixes keep every
evaluated transform (`--fix`); *unsafe* ones change the look (`--fix --unsafe-fixes`).
"""


def _anchor(rule: Rule) -> str:
    return f"{rule.code.lower()}-{rule.slug}"


def _section(rule: Rule) -> str:
    title, _, body = rule.doc.strip().partition("\n")
    body = ("\n" + body.strip()).replace("\n## ", "\n### ").strip()
    fix = rule.fix.value if rule.fix_title is None else f"{rule.fix.value} ({rule.fix_title})"
    return (
        f"## {rule.code} {rule.slug}\n\n"
        f"{title}\n\n"
        f"Severity: **{rule.severity.value}**. Fix: **{fix}**. Default: **{'on' if rule.default else 'off'}**.\n\n"
        f"{body}\n"
    )


def rules_markdown(rules: list[Rule] | None = None) -> str:
    """The Markdown of ``docs/rules.md``: a summary table, then each rule's doc."""
    rules = all_rules() if rules is None else rules
    table = ["| Code | Slug | Severity | Fix | Default | Summary |", "|---|---|---|---|---|---|"]
    table += [f"| {r.code} | [{r.slug}](#{_anchor(r)}) | {r.severity.value} | {r.fix.value} | {'on' if r.default else 'off'} | {r.summary} |"
              for r in rules]
    return HEADER + "\n" + "\n".join(table) + "\n\n" + "\n".join(_section(r) for r in rules)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    path = Path(argv[0] if argv else "docs/rules.md")
    path.write_text(rules_markdown(), encoding="utf-8")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
