"""The UsdValidation and NVIDIA plugins honour the config found upward from the stage's
root layer: its ignores, per-path-ignores and tolerances; a bad config is one error."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from pxr import Usd

from tests.project.stages import write_stage

NEG, ZERO = (-1.0, 1.0, 1.0), (0.0, 1.0, 1.0)
NVIDIA = Path(sys.executable).with_name("nvidia_usd_validate")


@pytest.fixture
def asset(tmp_path):
    return write_stage(tmp_path / "repo" / "props" / "p.usda", {"/P": NEG, "/Z": ZERO})


def names(errors) -> list[str]:
    return sorted(e.GetValidator().GetMetadata().name.split(":")[-1] for e in errors)


def test_usdvalidation_without_config_reports_every_rule(context, asset):
    assert names(context.Validate(Usd.Stage.Open(str(asset)))) == ["NegativeDeterminant", "Singular"]


def test_usdvalidation_honours_ignores_and_per_path_ignores(context, asset):
    repo = asset.parents[1]
    (repo / "usd-xform.toml").write_text('ignore = ["negative-determinant"]\n')
    assert names(context.Validate(Usd.Stage.Open(str(asset)))) == ["Singular"]
    (repo / "usd-xform.toml").write_text('[per-path-ignores]\n"props/*.usda" = ["XF004"]\n')
    assert names(context.Validate(Usd.Stage.Open(str(asset)))) == ["NegativeDeterminant"]
    (repo / "usd-xform.toml").write_text('select = ["XF013"]\n')  # the config's selection replaces "every rule"
    assert names(context.Validate(Usd.Stage.Open(str(asset)))) == []


def test_usdvalidation_a_bad_config_is_one_error(context, asset):
    config = asset.parents[1] / "usd-xform.toml"
    config.write_text('shear-tolerance = "wide"\n')
    errors = context.Validate(Usd.Stage.Open(str(asset)))
    failed = {e.GetMessage() for e in errors}
    assert len(failed) == 1
    (message,) = failed
    assert str(config) in message and "key 'shear-tolerance'" in message


def test_nvidia_checkers_honour_the_config(asset, tmp_path):
    (asset.parents[1] / "usd-xform.toml").write_text('ignore = ["singular"]\n')
    out = tmp_path / "nvidia.json"
    run = subprocess.run([str(NVIDIA), "--no-init-rules", "-c", "UsdXform", "--json-output", str(out), str(asset)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode in (0, 1) and "Traceback" not in run.stderr, run.stderr
    issues = [(group["rule"]["name"], issue["at"]["path"]) for group in json.loads(out.read_text())["rules"]
              for issue in group["issues"] if group["rule"]]
    assert issues == [("UsdXformNegativeDeterminant", "/P")]
