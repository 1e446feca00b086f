"""check with the prims read by several processes: the same report as one process."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from pxr import Usd

from tests.read.stages import random_hierarchy
from usd_xform.check import check_file
from usd_xform.read import forked


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads are forked on Linux only")
def test_findings_do_not_depend_on_jobs(tmp_path, monkeypatch):
    path = tmp_path / "many.usdc"
    stage = Usd.Stage.CreateNew(str(path))
    random_hierarchy(stage, np.random.default_rng(11), 600)  # every op kind, resets, animation
    stage.Save()
    one = check_file(path)
    monkeypatch.setattr(forked, "MIN_ROWS_PER_JOB", 50)  # so that 600 prims are split
    split = check_file(path, jobs=3)
    assert one.error is None and split.error is None
    assert len({f.rule for f in one.findings}) >= 5
    assert [f.model_dump() for f in split.findings] == [f.model_dump() for f in one.findings]


def _pid_rule(code: str, fail_in_child: bool = False):
    """A rule ``code`` whose one finding on ``/World`` says which process ran it (and,
    with ``fail_in_child``, that raises in any other process than the test's)."""
    import os

    from usd_xform.check.rules import Rule
    from usd_xform.report.finding import Severity

    here = os.getpid()

    def check(ctx):
        if fail_in_child and os.getpid() != here:
            raise RuntimeError("a rule failing in the child")
        yield rule.finding(ctx, "/World", str(os.getpid()))

    rule = Rule(code=code, slug=f"pid-{code.lower()}", severity=Severity.WARNING, summary="pid", doc="", check=check)
    return rule


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="rules are forked on Linux only")
@pytest.mark.parametrize("fail_in_child", [False, True])
def test_the_forked_rules_run_in_a_child_beside_the_others(tmp_path, monkeypatch, fail_in_child):
    """With the prims read by more than one process, the rules of FORKED_RULES run in a
    forked child, the others here; when one fails in the child, the child's rules run
    again here."""
    import os

    from usd_xform.check.engine import FORKED_RULES, check_stage

    stage = Usd.Stage.CreateInMemory()
    random_hierarchy(stage, np.random.default_rng(3), 200)
    rules = [_pid_rule("XF001"), _pid_rule("XF020", fail_in_child), _pid_rule("XF006"), _pid_rule("XF002")]
    assert {"XF006", "XF020"} <= FORKED_RULES and FORKED_RULES.isdisjoint({"XF001", "XF002"})
    one = {f.code: f.message for f in check_stage(stage, "x.usda", rules=rules, jobs=2)}
    assert set(one.values()) == {str(os.getpid())}  # too few prims to split: all here
    monkeypatch.setattr(forked, "MIN_ROWS_PER_JOB", 50)
    split = check_stage(stage, "x.usda", rules=rules, jobs=2)
    assert [f.code for f in split] == ["XF001", "XF002", "XF006", "XF020"]  # the report's order
    ran = {f.code: int(f.message) for f in split}
    assert ran["XF001"] == ran["XF002"] == os.getpid()
    if fail_in_child:  # the child's rules all run again here
        assert ran["XF006"] == ran["XF020"] == os.getpid()
    else:
        assert ran["XF006"] == ran["XF020"] != os.getpid()


@pytest.mark.parametrize("jobs", [1, 3])
def test_op_stack_groups_read_with_the_locals_equal_the_separate_pass(tmp_path, monkeypatch, jobs):
    """On a stage without native instances the check groups op stacks in read_stage's
    pass (``signature_pass``); the groups are those of the separate pass."""
    from usd_xform.check.rules import CheckContext
    from usd_xform.check.stacks import signature_pass, stack_groups
    from usd_xform.read import read_stage

    stage = Usd.Stage.CreateInMemory()
    random_hierarchy(stage, np.random.default_rng(5), 300)
    monkeypatch.setattr(forked, "MIN_ROWS_PER_JOB", 50)
    assert signature_pass(stage, ["XF001", "XF002"]) is None  # no rule reads op stacks: not read
    extra = signature_pass(stage, ["XF001", "XF012"])
    assert extra is not None
    groups = {}
    for how, xforms in (("with the locals", read_stage(stage, jobs=jobs, samples=True, extra=extra)),
                        ("apart", read_stage(stage, jobs=jobs))):
        ctx = CheckContext(file="x", stage=stage, xforms=xforms, skeletons=[])
        groups[how] = [(g.stack.prim, g.stack.order, g.members.tolist()) for g in stack_groups(ctx)]
        assert xforms.extra_parts is None  # taken by stack_groups
    assert groups["with the locals"] == groups["apart"]
    assert len(groups["apart"]) > 3


def test_every_rule_reading_op_stacks_is_a_stack_rule():
    """A rule that reads the op-stack groups (or orient values, grouped by them) is in
    STACK_RULES, so that the check reads the stacks with the locals for it."""
    import inspect

    from usd_xform.check import rules as registry
    from usd_xform.check.stacks import STACK_RULES

    reading = {rule.code for rule in registry.all_rules()
               if any(name in inspect.getsource(inspect.getmodule(rule.check))
                      for name in ("stacks.", "quaternion_rows", "orient_samples", "rotate_tracks"))}
    assert reading == STACK_RULES


def test_op_stack_groups_are_those_of_the_signature_keys():
    """The grouping tells xformOpOrder values apart by ``==``: the groups (and their
    order) are those of one ``stack_signature`` key per prim, also for orders whose
    tokens hold ", " (one token "a, b" against two), an empty token, an empty or
    unauthored order, one of another value type, and more distinct orders of the same
    op names than it compares (the rest are grouped by key)."""
    from pxr import Sdf, Vt

    from usd_xform.check.stacks import _COMPARED_ORDERS, _group_rows
    from usd_xform.read.opstack import stack_signature

    stage = Usd.Stage.CreateInMemory()
    orders = [["xformOp:translate", "xformOp:scale"], ["xformOp:scale", "xformOp:translate"], ["xformOp:translate, xformOp:scale"],
              [], [""], None, "string", ["xformOp:translate"], ["!resetXformStack!", "xformOp:translate"]]
    prims = []
    for k in range(60):
        prim = stage.DefinePrim(f"/P{k}", "Xform")
        for name in ("xformOp:translate", "xformOp:scale")[: 1 + k % 2]:
            prim.CreateAttribute(name, Sdf.ValueTypeNames.Double3).Set((1.0, 2.0, 3.0))
        order = orders[(k * 7) % len(orders)]
        if order == "string":  # not a token[] (as a corrupt file may hold): authored in the layer
            spec = Sdf.AttributeSpec(stage.GetRootLayer().GetPrimAtPath(prim.GetPath()), "xformOpOrder",
                                     Sdf.ValueTypeNames.String)
            spec.default = ", ".join(orders[0])
        elif order is not None:
            prim.CreateAttribute("xformOpOrder", Sdf.ValueTypeNames.TokenArray).Set(Vt.TokenArray(order))
        prims.append(prim)
    for k in range(3 * _COMPARED_ORDERS):  # more distinct orders of the same op names than are compared
        prim = stage.DefinePrim(f"/Q{k}", "Xform")
        prim.CreateAttribute("xformOp:translate", Sdf.ValueTypeNames.Double3).Set((1.0, 2.0, 3.0))
        repeats = 1 + k % (2 * _COMPARED_ORDERS)
        prim.CreateAttribute("xformOpOrder", Sdf.ValueTypeNames.TokenArray).Set(Vt.TokenArray(["xformOp:translate"] * repeats))
        prims.append(prim)
    expected: dict = {}
    for i, prim in enumerate(prims):
        expected.setdefault(stack_signature(prim), []).append(i)

    def grouping(skip, start, stop):
        return [(key, rows.tolist()) for key, rows in _group_rows(prims, skip, start, stop).items()]

    assert grouping(None, 0, len(prims)) == list(expected.items())
    assert len(expected) >= 15 + 2 * _COMPARED_ORDERS
    skip = np.zeros(len(prims), dtype=bool)
    skip[::3] = True
    assert sorted(i for _, rows in grouping(skip, 10, 50) for i in rows) == [i for i in range(10, 50) if not skip[i]]
