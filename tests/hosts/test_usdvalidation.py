"""usd-xform's rules as UsdValidation validators.

Plugin discovery happens once per process (and must precede the first
``ValidationRegistry()``), so the client runs in subprocesses with the plugin on
``PXR_PLUGINPATH_NAME``; the tests of the shared check, the time ranges and the fixers
register the validators in this process with ``register()``.
"""

from __future__ import annotations

import gc
import json
import os
import shutil
import subprocess
import sys
import weakref
from collections import Counter
from pathlib import Path

import pytest
from pxr import Gf, Sdf, Usd, UsdValidation

from tests.conftest import corpus_files
from usd_xform import usdvalidation
from usd_xform.check import all_rules, hosted
from usd_xform.usdvalidation import pluginfo

from .conftest import check_json, check_keys

CLIENT = Path(__file__).with_name("usdvalidation_client.py")
TYPES = {"Error": "error", "Warn": "warning", "Info": "info"}


def run_client(files, env, *extra: str) -> dict:
    out = subprocess.run([sys.executable, str(CLIENT), *extra, *map(str, files)], capture_output=True, text=True,
                         env=env, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def error_keys(errors: list[dict]) -> Counter:
    """The client's errors as :func:`check_keys` counts findings."""
    return Counter((e["file"], e["name"], e["prim"], TYPES[e["type"]], e["layer"], e["message"]) for e in errors)


def test_discovered_through_plugin_path_with_the_findings_of_check(defective, plugin_env):
    result = run_client(defective, plugin_env)
    assert result["imported_before"] is False
    assert set(result["validators"]) == {usdvalidation.validator_name(r) for r in all_rules()}
    expected = check_keys(check_json(defective))
    assert {k[1] for k in expected} == {r.slug for r in all_rules()}  # every rule has a finding here
    assert error_keys(result["errors"]) == expected
    assert all(e["validator"] == usdvalidation.validator_name(_rule(e["name"])) for e in result["errors"])
    strong = {e["layer"] for e in result["errors"] if e["file"].endswith("layered.usda") and e["name"] == "non-unit-quaternion"}
    assert len(strong) == 1 and strong.pop().endswith("strong.usda")


@pytest.mark.corpus
def test_corpus_findings_are_those_of_check(corpus, plugin_env):
    files = [str(p) for p in corpus_files()]
    expected = check_keys(check_json(files))
    assert sum(expected.values()) > 100
    assert error_keys(run_client(files, plugin_env)["errors"]) == expected


def test_a_single_time_code_is_check_time(defective, plugin_env):
    result = run_client(defective, plugin_env, "--time", "2")
    assert error_keys(result["errors"]) == check_keys(check_json(defective, "--time", "2"))


def test_a_rule_code_selects_its_validator(defective, plugin_env):
    result = run_client(defective, plugin_env, "--keyword", "XF006")
    expected = check_keys(check_json(defective, select="XF006"))
    assert sum(expected.values()) >= 2 and error_keys(result["errors"]) == expected


def test_validator_metadata(plugin_env):
    validators = run_client([], plugin_env)["validators"]
    for rule in all_rules():
        meta = validators[f"usd_xform.usdvalidation:{hosted.host_name(rule)}"]
        assert meta["keywords"] == ["usdXform", rule.code]
        assert meta["plugin"] == "usd_xform.usdvalidation"
        assert meta["schema_types"] == []  # never pulled into another tool's run by includeAllAncestors
        assert rule.summary in meta["doc"] and "## Why is this bad?" in meta["doc"]


def test_without_the_plugin_path_nothing_is_found(defective):
    result = run_client(defective[:3], plugin_env_without())
    assert result["validators"] == {} and result["errors"] == []


def plugin_env_without() -> dict:
    return {k: v for k, v in os.environ.items() if k != "PXR_PLUGINPATH_NAME"}


def test_plugin_info_is_in_sync_with_the_registry():
    shipped = pluginfo.PATH.read_text(encoding="utf-8")
    assert shipped == pluginfo.plug_info(), "run: python -m usd_xform.usdvalidation.pluginfo"


def test_plugin_path_command_prints_the_shipped_directory():
    out = subprocess.run([sys.executable, "-m", "usd_xform", "plugin-path"], capture_output=True, text=True, check=True)
    assert Path(out.stdout.strip()) == Path(usdvalidation.plugin_path())
    assert (Path(out.stdout.strip()) / "plugInfo.json").is_file()


def test_plugin_path_command_loads_neither_usd_core_nor_numpy():
    code = ("import sys; from usd_xform.cli import main; main(['plugin-path']); "
            "bad = {'pxr', 'numpy'} & set(sys.modules); assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, timeout=60)


@pytest.mark.parametrize("order", ["register-first", "registry-first"])
def test_register_explicitly(order, defective):
    """register() before the first ValidationRegistry() makes the validators the plugin's;
    after it, the same names are registered directly.  Idempotent either way."""
    script = f"""
import json, sys
from pxr import Usd, UsdValidation
if {order == "registry-first"}:
    UsdValidation.ValidationRegistry()
import usd_xform.usdvalidation as uv
names = uv.register()
assert uv.register() == names
meta = {{m.name: m.plugin.name if m.plugin else None
         for m in UsdValidation.ValidationRegistry().GetValidatorMetadataForKeyword("usdXform")}}
errors = UsdValidation.ValidationContext(keywords=["usdXform"]).Validate(Usd.Stage.Open(sys.argv[1]))
json.dump({{"names": names, "meta": meta, "errors": sorted(e.GetName() for e in errors)}}, sys.stdout)
"""
    file = next(p for p in defective if p.name == "non-unit-quaternion.usda")
    out = subprocess.run([sys.executable, "-c", script, str(file)], capture_output=True, text=True, env=plugin_env_without(),
                         timeout=300)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert sorted(result["names"]) == sorted(result["meta"]) == sorted(usdvalidation.validator_name(r) for r in all_rules())
    plugin = "usd_xform.usdvalidation" if order == "register-first" else None
    assert set(result["meta"].values()) == {plugin}
    assert result["errors"] == sorted(k[1] for k in check_keys(check_json([file])).elements())


def _rule(slug):
    return next(r for r in all_rules() if r.slug == slug)


# In this process (the ``context`` fixture of conftest.py): the shared check, time ranges and fixers.


@pytest.fixture
def counted(monkeypatch):
    """How many times the batched check ran (the real one, counted)."""
    calls = []
    real = hosted._check

    def check(stage, options, rules):
        calls.append(options.time)
        return real(stage, options, rules)

    monkeypatch.setattr(hosted, "_check", check)
    return calls


def _names(errors):
    return sorted(e.GetName() for e in errors)


def test_one_check_per_stage_shared_by_every_validator(context, counted, defective):
    stage = Usd.Stage.Open(str(next(p for p in defective if p.name == "layered.usda")))
    first = context.Validate(stage)
    assert counted == [None] and len({e.GetValidator().GetMetadata().name for e in first}) >= 2
    assert len(context.Validate(stage)) == len(first) and counted == [None]  # unchanged stage: reused
    expected = check_keys(check_json([stage.GetRootLayer().realPath]))
    assert Counter(_key(e) for e in first) == Counter((k[1], k[2], k[5]) for k in expected.elements())


def test_a_stage_edited_between_runs_is_checked_again(context, counted, defective):
    stage = Usd.Stage.Open(str(next(p for p in defective if p.name == "non-unit-quaternion.usda")))
    before = _names(context.Validate(stage))
    assert "non-unit-quaternion" in before
    for prim in stage.Traverse():
        orient = prim.GetAttribute("xformOp:orient")
        if orient:
            orient.Clear()
            prim.GetAttribute("xformOpOrder").Clear()
    after = _names(context.Validate(stage))
    assert "non-unit-quaternion" not in after and counted == [None, None]
    assert len(hosted._entries) >= 1


def test_a_dropped_stage_drops_its_results(context, defective):
    stage = Usd.Stage.Open(str(defective[0]))
    context.Validate(stage)
    assert stage in hosted._entries
    held, layer = weakref.ref(stage), stage.GetRootLayer().identifier
    del stage
    gc.collect()
    assert held() is None  # the cache kept no reference to the stage
    assert all(s.GetRootLayer().identifier != layer for s in list(hosted._entries.keys()))


def test_time_ranges(context, defective):
    path = next(p for p in defective if p.name == "layered.usda")
    stage = Usd.Stage.Open(str(path))
    everything = [_key(e) for e in context.Validate(stage)]
    samples = [k for k in everything if " @" in k[2].split(":")[0]]
    defaults = [k for k in everything if k not in samples]
    assert samples and defaults
    frame_one = UsdValidation.ValidationTimeRange(Gf.Interval(0.5, 1.5), includeTimeCodeDefault=False)
    assert sorted(_key(e) for e in context.Validate(stage, frame_one)) == sorted(k for k in samples if "@1:" in k[2])
    with_default = UsdValidation.ValidationTimeRange(Gf.Interval(5, 6), includeTimeCodeDefault=True)
    assert sorted(_key(e) for e in context.Validate(stage, with_default)) == sorted(defaults)
    single = [_key(e) for e in context.Validate(stage, UsdValidation.ValidationTimeRange(Usd.TimeCode(2)))]
    assert Counter(single) == Counter((k[1], k[2], k[5]) for k in check_keys(check_json([path], "--time", "2")).elements())


def _key(error):
    return error.GetName(), str(error.GetSites()[0].GetPrim().GetPath()), error.GetMessage()


def test_safe_fixes_are_fixers_that_edit_and_save_the_edit_target(context, defective, tmp_path):
    src = tmp_path / "fix"
    shutil.copytree(next(p for p in defective if p.name == "layered.usda").parent, src)
    layered, strong = src / "layered.usda", src / "strong.usda"
    before = {p: p.read_text() for p in (layered, strong)}
    stage = Usd.Stage.Open(str(layered))
    errors = context.Validate(stage)
    fixable = [e for e in errors if e.GetFixers()]
    assert sorted(e.GetName() for e in fixable) == sorted(
        e.GetName() for e in errors if _rule(e.GetName()).fix.value == "safe")
    assert {e.GetName() for e in fixable} == {"non-unit-quaternion", "op-order-missing-op"}
    for error in fixable:
        (fixer,) = error.GetFixers()
        assert fixer.errorName == error.GetName() and fixer.HasKeyword("usdXform")
        target = Usd.EditTarget(error.GetSites()[0].GetLayer() or stage.GetRootLayer())
        assert fixer.CanApplyFix(error, target)
        assert fixer.ApplyFix(error, target)  # usd-core 26.11 saves the target's layer itself
    assert strong.read_text() != before[strong] and layered.read_text() != before[layered]
    remaining = _names(context.Validate(Usd.Stage.Open(str(layered))))
    assert "non-unit-quaternion" not in remaining and "op-order-missing-op" not in remaining
    assert remaining == [n for n in _names(errors) if n not in ("non-unit-quaternion", "op-order-missing-op")]


def test_apply_fix_saves_the_layer_so_an_anonymous_target_raises(context, defective):
    """What the docs state of usd-core 26.11: ApplyFix saves the edit target's layer."""
    stage = Usd.Stage.Open(str(next(p for p in defective if p.name == "non-unit-quaternion.usda")))
    (error, *_) = [e for e in context.Validate(stage) if e.GetFixers()]
    session = Usd.EditTarget(stage.GetSessionLayer())
    with pytest.raises(Exception, match="anonymous"):
        error.GetFixers()[0].ApplyFix(error, session)


def test_fixer_refuses_an_error_it_did_not_report(context):
    stage = Usd.Stage.CreateInMemory()
    stage.DefinePrim("/A", "Xform")
    fixer = next(f for r in all_rules() if r.fix.value == "safe"
                 for f in UsdValidation.ValidationRegistry().GetOrLoadValidatorByName(
                     usdvalidation.validator_name(r)).GetFixers())
    foreign = UsdValidation.ValidationError(fixer.errorName, UsdValidation.ValidationErrorType.Error,
                                            [UsdValidation.ValidationErrorSite(stage, Sdf.Path("/A"))], "not ours")
    assert not fixer.CanApplyFix(foreign, Usd.EditTarget(stage.GetRootLayer()))
