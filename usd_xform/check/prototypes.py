"""One finding per prototype problem, not one per native instance.

The reader sees every instance proxy (``Usd.TraverseInstanceProxies``), so a prim of
a natively instanced asset has a row, and a finding, per instance.  What a rule
computes from the prim's own opinions (its op stack, its local matrices, its arcs)
comes from the prototype and is the same in every instance: :func:`group_instances`
keeps one finding per (rule, prototype-relative prim, joint, attribute, time,
PointInstancer index, message with the instance's path taken out), placed on the first instance in sorted path order, with
``data["instances"]`` (how many instances of the prototype show it) and
``data["instance_paths"]`` (the first :data:`SHOWN_INSTANCES` of them, sorted).

A finding stays per instance when it depends on where the instance is: a rule with
``per_instance=True`` (pairs of prims, ...), or a finding whose ``data["ancestor"]``
(the prim a world-space problem comes from, ``sheared-world``) is not inside the
instance (the instance prim itself and its ancestors carry their own opinions).

Nested instancing: an instance proxy is grouped by its outermost instance (the
instances ``Usd.Prim.GetInstances`` lists on the stage, not inside a prototype).

So that a prototype's problems are computed once, not once per instance and then
folded, the per-prim passes of the rules (prim locals, op-stack groups; see
:func:`repeated_rows`) skip the instance proxies of every instance but the first: only
world matrices, which depend on the instance's place, are read for all of them.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from pxr import Usd

from usd_xform.check.rules import CheckContext, Rule
from usd_xform.report.models import Finding

#: Instance paths listed in ``data["instance_paths"]`` of a grouped finding.
SHOWN_INSTANCES = 5

_PROTOTYPE_ROOT = "/__Prototype"


def stage_instances(stage: Usd.Stage) -> dict[str, list[str]]:
    """Instance prim path -> the sorted paths of every stage-level instance of its prototype."""
    out: dict[str, list[str]] = {}
    for prototype in stage.GetPrototypes():
        paths = sorted(p for p in map(str, (i.GetPath() for i in prototype.GetInstances()))
                       if not p.startswith(_PROTOTYPE_ROOT))
        for path in paths:
            out[path] = paths
    return out


def repeated_rows(ctx: CheckContext) -> np.ndarray:
    """Shape (N,) bool over ``ctx.xforms``: the instance proxies of every instance but
    the first (in sorted path order) of its prototype, whose own opinions repeat the
    first's (cached on the context)."""

    def compute(ctx: CheckContext) -> np.ndarray:
        xf = ctx.xforms
        repeated = np.zeros(len(xf), dtype=bool)
        instances = stage_instances(ctx.stage)
        paths = xf.paths
        for path, siblings in instances.items():
            if path == siblings[0]:
                continue
            try:  # rows are in depth-first order: the proxies follow the instance prim
                start = xf.index(path) + 1
            except KeyError:  # the instance prim is not an Xformable: ask usd-core for its first one
                start = _first_row_below(ctx, path)
            below, stop = path + "/", start
            while stop < len(paths) and paths[stop].startswith(below):
                stop += 1
            repeated[start:stop] = True
        return repeated

    return ctx.shared("repeated_instance_rows", compute)


def _first_row_below(ctx: CheckContext, path: str) -> int:
    """The row of the first Xformable below ``path`` (``len`` when there is none)."""
    for prim in Usd.PrimRange(ctx.stage.GetPrimAtPath(path), Usd.TraverseInstanceProxies()):
        try:
            return ctx.xforms.index(str(prim.GetPath()))
        except KeyError:
            continue
    return len(ctx.xforms)


def instance_root(path: str, instances: dict[str, list[str]], cache: dict[str, str | None]) -> str | None:
    """The outermost instance strictly above ``path`` (None: not an instance proxy)."""
    if path in cache:
        return cache[path]
    found = None
    parent = path.rpartition("/")[0]
    while parent:
        if parent in instances:
            found = parent  # keep walking: the outermost one wins
        parent = parent.rpartition("/")[0]
    cache[path] = found
    return found


def _moved(value: Any, old: str, new: str) -> Any:
    """``value`` with the prim paths under instance ``old`` moved under ``new``."""
    if isinstance(value, str):
        if value == old:
            return new
        return value.replace(old + "/", new + "/")
    if isinstance(value, list):
        return [_moved(v, old, new) for v in value]
    if isinstance(value, dict):
        return {k: _moved(v, old, new) for k, v in value.items()}
    return value


def group_instances(stage: Usd.Stage, findings: Sequence[Finding], rules: Iterable[Rule]) -> list[Finding]:
    """``findings`` with those that repeat a prototype's problem in every instance
    folded into one (see the module docstring); order kept, with a group at the
    place of its first member."""
    instances = stage_instances(stage)
    if not instances:
        return list(findings)
    per_instance = {rule.code for rule in rules if rule.per_instance}
    cache: dict[str, str | None] = {}
    out: list[Finding | None] = []
    groups: dict[tuple, tuple[int, str, Finding]] = {}  # key -> (slot in out, instance, member)
    for finding in findings:
        root = None if finding.code in per_instance else instance_root(finding.prim, instances, cache)
        ancestor = finding.data.get("ancestor") if root is not None else None
        if root is None or (ancestor is not None and not ancestor.startswith(root + "/")):
            out.append(finding)
            continue
        key = (finding.code, id(instances[root]), finding.prim[len(root):], finding.joint, finding.attr, finding.time,
               getattr(finding, "instance", None), _moved(finding.message, root, ""))
        first = groups.get(key)
        if first is None:
            groups[key] = (len(out), root, finding)
            out.append(None)
        elif root < first[1]:  # the member on the first instance in sorted order speaks for the group
            groups[key] = (first[0], root, finding)
    for slot, root, member in groups.values():
        paths = instances[root]
        grouped = member
        if root != paths[0]:  # only a member on another instance (usd-core reports some arcs once per prototype)
            grouped = member.model_copy(update={
                "prim": _moved(member.prim, root, paths[0]),
                "message": _moved(member.message, root, paths[0]),
                "data": _moved(member.data, root, paths[0]),
            })
        grouped.data = {**grouped.data, "instances": len(paths),
                        "instance_paths": [p + member.prim[len(root):] for p in paths[:SHOWN_INSTANCES]]}
        out[slot] = grouped
    return [f for f in out if f is not None]
