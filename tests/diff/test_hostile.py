"""``usd-xform diff`` on hostile versions (real subprocesses): a file usd-core crashes on
(a 100,000-deep usda overflows its stack) or refuses (a truncated crate) is one line
naming it, exit 2, read in its worker; the inputs stay byte for byte as they were."""

from __future__ import annotations

import hashlib

import pytest

from tests.hostile import files as F
from tests.hostile.conftest import cli


@pytest.mark.parametrize("make, reason", [(F.stack_overflow_usda, r"crash|signal|died|SIG"),
                                          (F.truncated_usdc, r"")])
def test_a_hostile_version_is_one_line_and_exit_2(tmp_path, make, reason):
    import re

    clean = F.clean(tmp_path / "clean.usda")
    bad = make(tmp_path / ("bad.usda" if make is F.stack_overflow_usda else "bad.usdc"))
    before = {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in (clean, bad)}
    for args in ((str(clean), str(bad)),):  # the new version (the old one goes through the same worker call)
        result = cli("diff", *args)
        assert result.returncode == 2, result
        lines = result.stderr.splitlines()
        assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
        assert lines[0].startswith(f"usd-xform diff: {bad}: ") and re.search(reason, lines[0], re.I), lines[0]
    assert before == {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in (clean, bad)}
