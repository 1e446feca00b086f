"""``usd-xform diff --git`` as git's external diff driver, in a real repository: ``git
init`` in tmp, ``diff.usd.command`` and ``.gitattributes`` configured, commits of .usda
and .usdc versions, ``git diff`` / ``git log -p`` / ``git show`` run as subprocesses."""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys

import pytest

from .scenes import build

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")


def git(repo, *args: str) -> str:
    env = {**os.environ, "GIT_PAGER": "cat", "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@example.com",
           "GIT_COMMITTER_NAME": "t", "GIT_COMMITTER_EMAIL": "t@example.com", "GIT_CONFIG_NOSYSTEM": "1",
           "HOME": str(repo)}
    result = subprocess.run(["git", *args], cwd=repo, capture_output=True, text=True, timeout=300, env=env)
    assert result.returncode == 0, result.stderr
    return result.stdout


@pytest.fixture(scope="module")
def repo(tmp_path_factory):
    """A repository with the driver configured (the README's two lines) and three commits
    of ``asset.usda`` and ``asset.usdc``: the base, a moved parent, and the same
    transforms re-authored as matrix ops (plus ``new.usdc`` added)."""
    path = tmp_path_factory.mktemp("repo")
    git(path, "init", "-q")
    driver = f"{shlex.quote(sys.executable)} -m usd_xform diff --git"
    git(path, "config", "diff.usd.command", driver)
    (path / ".gitattributes").write_text("*.usd* diff=usd\n")
    for ext in ("usda", "usdc"):
        build(str(path / f"asset.{ext}"))
    git(path, "add", "-A")
    git(path, "commit", "-qm", "base")
    for ext in ("usda", "usdc"):
        build(str(path / f"asset.{ext}"), parent_move=0.5)
    git(path, "commit", "-qam", "move the parent")
    for ext in ("usda", "usdc"):
        build(str(path / f"asset.{ext}"), parent_move=0.5, as_matrix=True)
    build(str(path / "new.usdc"))
    git(path, "add", "-A")
    git(path, "commit", "-qm", "restack")
    return path


def test_git_diff_of_a_commit_reports_the_move_for_usda_and_usdc(repo):
    out = git(repo, "diff", "HEAD~2", "HEAD~1")
    for ext in ("usda", "usdc"):
        header = f"diff --usd-xform a/asset.{ext} b/asset.{ext}"
        assert header in out, out
        block = out.split(header, 1)[1].split("diff --usd-xform", 1)[0]
        assert "/World/Parent: translated  (+10 moved with it)" in block
        assert "translation (0.5, 0, 0)" in block and "1 change(s)" in block


def test_git_log_p_shows_every_commit_and_the_restack_moves_nothing(repo):
    out = git(repo, "log", "-p", "--ext-diff", "--format=commit %s")
    commits = out.split("commit ")[1:]
    assert [c.splitlines()[0] for c in commits] == ["restack", "move the parent", "base"]
    restack = commits[0]
    for ext in ("usda", "usdc"):
        block = restack.split(f"diff --usd-xform a/asset.{ext} b/asset.{ext}", 1)[1].split("diff --usd-xform", 1)[0]
        assert "0 change(s), 1 restacked" in block
        assert "/World/Stack: restacked" in block and "(same place)" in block
    added = restack.split("diff --usd-xform a/new.usdc b/new.usdc", 1)[1]
    assert "/World: added" in added  # the old side is /dev/null: everything is new
    assert "Traceback" not in out


def test_a_worktree_change_and_an_unreadable_version_keep_git_going(repo):
    (repo / "asset.usda").write_text("#usda 1.0\n(\n  not usd at all\n")
    try:
        out = git(repo, "diff")
        assert "diff --usd-xform a/asset.usda b/asset.usda" in out
        [error] = [line for line in out.splitlines() if line.startswith("usd-xform diff:")]
        assert "b/asset.usda" in error and str(repo) not in error
    finally:
        git(repo, "checkout", "--", "asset.usda")
    assert git(repo, "diff") == ""
