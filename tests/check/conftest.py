"""Fixtures of the check tests: writing usda stages to tmp_path."""

from __future__ import annotations

from pathlib import Path

import pytest

from .cases import HEADER


@pytest.fixture
def write_usda(tmp_path: Path):
    """``write_usda(name, body)`` writes ``HEADER + body`` to tmp_path/name; returns the path."""

    def write(name: str, body: str, header: bool = True) -> Path:
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text((HEADER if header else "") + body)
        return path

    return write
