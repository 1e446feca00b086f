"""The pre-commit hooks, run for real with ``pre-commit try-repo`` on a scratch git repo.

pre-commit installs this repository (its HEAD commit) into its own virtualenv from
PyPI; ``PRE_COMMIT_HOME`` is kept beside pytest's temporary directories so that the
environment is built once and reused by later runs.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from .cases import CASES, HEADER

REPO = Path(__file__).resolve().parents[2]
BAD = {c.slug: c.bad for c in CASES}
PRE_COMMIT = Path(sys.executable).with_name("pre-commit")


def test_hook_manifest():
    hooks = {h["id"]: h for h in yaml.safe_load((REPO / ".pre-commit-hooks.yaml").read_text())}
    assert set(hooks) == {"usd-xform-check", "usd-xform-fix"}
    for hook in hooks.values():
        assert hook["language"] == "python" and hook["entry"] == "usd-xform check"
        assert hook["files"] == r"\.(usd|usda|usdc|usdz)$" and "minimum_pre_commit_version" in hook
    assert hooks["usd-xform-fix"]["args"] == ["--fix", "--in-place"]


def _git(cwd, *args):
    subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True)


@pytest.mark.slow
def test_try_repo_fails_on_the_bad_asset_only(tmp_path, tmp_path_factory):
    if shutil.which("git") is None or not PRE_COMMIT.exists():
        pytest.skip("git or pre-commit is not installed")
    home = Path(os.environ.get("USD_XFORM_PRE_COMMIT_HOME", tmp_path_factory.getbasetemp().parent / "usd-xform-pre-commit"))
    work = tmp_path / "assets"
    work.mkdir()
    (work / "bad.usda").write_text(HEADER + BAD["sheared-local"])
    (work / "clean.usda").write_text(HEADER + next(c.clean for c in CASES if c.slug == "sheared-local"))
    (work / "notes.txt").write_text("not USD\n")
    _git(work, "init", "-q")
    _git(work, "add", ".")
    env = {**os.environ, "PRE_COMMIT_HOME": str(home), "PRE_COMMIT_COLOR": "never"}

    def try_repo(*files):
        return subprocess.run([str(PRE_COMMIT), "try-repo", str(REPO), "usd-xform-check", "--files", *files],
                              cwd=work, env=env, capture_output=True, text=True, timeout=900)

    bad = try_repo("bad.usda", "clean.usda", "notes.txt")
    assert bad.returncode == 1, bad.stdout + bad.stderr
    assert "bad.usda: /Sheared: XF001 sheared-local" in bad.stdout
    assert "clean.usda:" not in bad.stdout and "notes.txt" not in bad.stdout
    clean = try_repo("clean.usda")
    assert clean.returncode == 0, clean.stdout + clean.stderr
    assert "Passed" in clean.stdout
