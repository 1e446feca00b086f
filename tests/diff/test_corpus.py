"""Every corpus file diffed against itself: nothing changed, exit 0 (the files are read
in place by the ``corpus`` fixture, never copied)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.conftest import corpus_files, corpus_params

from usd_xform.diff import DiffOptions, diff_files

pytestmark = pytest.mark.corpus


@pytest.mark.parametrize("file", corpus_params())
def test_a_corpus_file_against_itself_changes_nothing(corpus, file):
    path = str(file)
    report = diff_files(path, path, DiffOptions(), isolated=False)
    assert not report.changed, report.changes[:3]
    assert report.changes == [] and report.restacked == []


def test_the_command_exits_0_on_a_corpus_file_against_itself(corpus):
    path = str(next(p for p in corpus_files() if p.suffix == ".usda"))
    result = subprocess.run([sys.executable, "-m", "usd_xform", "diff", path, path], capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stderr
