"""An entry of a prim's `usdXform:ignore` suppressions that suppresses nothing.

## What it does
A prim's customData `usdXform:ignore` (a `string[]` of rule codes or slugs, or `ALL`)
suppresses those rules' findings on the prim and everything below it: its descendants,
a skeleton's joints, a PointInstancer's instances, native instance proxies, and the
prims a reference or payload brings in (the value composes through the arcs, so an
asset checked through a reference is suppressed as it is alone).  Suppressed findings
do not count toward `--fail-on`; the summary counts them (`suppressed`) and
`usd-xform check --show-suppressed` lists them (SARIF: `suppressions` of kind
`inSource`).

This rule reports, on the prim holding it (`data.key` the key, `data.entry` the entry as
written, `layer` the layer with the strongest opinion on the key):

* an entry that suppressed no finding in this run (`data.reason` `unused`; `duplicate`
  when another entry of the same prim already names that rule).  A finding is credited
  to the nearest entry naming its rule, the prim's own first, then its ancestors'; at one
  prim the rule's own entry before `ALL`;
* an entry that names no rule (`unknown`);
* a value that is not a list of strings (`malformed`, no `data.entry`).

Only entries whose rule ran are judged: an entry for a rule not selected (`--select`,
`--ignore`), and `ALL` unless every rule ran, are neither used nor unused; with
`--time T` no entry is judged unused (its findings may be at other times).  Findings on
the pseudo-root `/` cannot be suppressed in the asset.

`ALL` does not cover this rule: only an entry naming `unused-suppression` (or `XF025`)
silences it on a prim and below, as ruff's `# noqa: RUF100`, and such an entry is never
reported itself.

## Why is this bad?
A suppression outlives the problem it was written for: once the mirrored prop is
rebuilt, `usdXform:ignore = ["XF003"]` hides the next real reflection under that
prim.  An unknown name (a typo, `XF30`) suppresses nothing while looking like it does.

## Example
```usda
def Xform "Prop" (
    customData = {
        dictionary usdXform = {
            string[] ignore = ["negative-determinant"]
        }
    }
)
{
    float3 xformOp:scale = (1, 1, 1)
    uniform token[] xformOpOrder = ["xformOp:scale"]
}
```

## Fix
Remove the entry.  `--fix` removes it from the prim's customData in the layer it
edits; when the last entry goes, the key goes (where a weaker layer, such as a
referenced asset or the input under an overlay, still holds the key, the fix writes an
empty `string[]` over it).  Entries inside instance proxies are not fixed (their
opinions live in the prototype's asset).

## Fix safety
Safe: removing an entry that suppresses nothing changes no finding and no transform.
"""

from __future__ import annotations

from collections.abc import Iterator

from usd_xform.check.fixes import remove_suppression_entry
from usd_xform.check.rules import ALL, CheckContext, FindingBatch, FixSafety, Rule, Severity, all_rules, register
from usd_xform.check.suppressions import KEY, UNUSED, entry_layer


def _entries(ctx: CheckContext) -> tuple[list[int], list[str]]:
    """The entries to report and why: unknown names always; unused ones of the rules
    that ran (and not under ``--time``)."""
    table = ctx.suppressions
    ran = set(ctx.selected)
    everything = ran >= {rule.code for rule in all_rules()}
    judged = ctx.options.time is None
    rows, reasons, seen = [], [], set()
    for i, (prim, code) in enumerate(zip(table.prim, table.code)):
        if code is None:
            rows.append(i)
            reasons.append("unknown")
        elif code != UNUSED and judged and not table.used[i] and (code in ran or (code == ALL and everything)):
            rows.append(i)
            reasons.append("duplicate" if (prim, code) in seen else "unused")
        seen.add((prim, code))
    return rows, reasons


def _message(name: str, code: str | None, reason: str) -> str:
    if reason == "unknown":
        return f"{KEY} entry {name!r} names no rule (a code, a slug or ALL; see `usd-xform rules`)"
    named = name if code in (name, ALL) else f"{name} ({code})"
    if reason == "duplicate":
        return f"{KEY} entry {named!r} repeats an entry of this prim naming the same rule"
    return f"{KEY} entry {named!r} suppresses no finding on this prim or below it"


def check(ctx: CheckContext) -> Iterator[FindingBatch]:
    """The findings of the entries :func:`_entries` picks, and of the malformed values.
    Run by the engine after the other rules' findings were matched against the entries
    (:meth:`usd_xform.check.suppressions.Suppressions.apply`)."""
    table = ctx.suppressions
    if table is None or not table:
        return
    rows, reasons = _entries(ctx)
    prims = [table.prim[i] for i in rows] + [prim for prim, _ in table.malformed]
    if not prims:
        return
    entries = [table.name[i] for i in rows] + [None] * len(table.malformed)
    messages = [_message(table.name[i], table.code[i], why) for i, why in zip(rows, reasons)]
    messages += [f"{KEY} is a {kind}, not a string[] of rule codes or slugs" for _, kind in table.malformed]
    reasons += ["malformed"] * len(table.malformed)
    batch = RULE.batch(ctx, prims, "{}", (messages,),
                       data={"key": [KEY] * len(prims), "entry": entries, "reason": reasons})
    layers = {prim: entry_layer(ctx.stage, prim) for prim in dict.fromkeys(prims)}
    batch.layer = [layers[prim] for prim in prims]
    yield batch


RULE = register(
    Rule(
        code=UNUSED,
        slug="unused-suppression",
        severity=Severity.WARNING,
        summary="A usdXform:ignore entry that suppresses nothing, names no rule, or is not a string[]",
        doc=__doc__,
        check=check,
        fix=FixSafety.SAFE,
        fix_title="remove the entry (the key with its last entry)",
        apply_fix=remove_suppression_entry,
    )
)
