"""The curated public surface of usd_xform.xmath."""

from __future__ import annotations

import subprocess
import sys

import usd_xform.xmath as xmath


def test_every_exported_name_exists_once():
    assert len(xmath.__all__) == len(set(xmath.__all__))
    missing = [name for name in xmath.__all__ if not hasattr(xmath, name)]
    assert not missing


def test_public_functions_are_documented():
    undocumented = [
        n
        for n in xmath.__all__
        if callable(getattr(xmath, n)) and not (getattr(xmath, n).__doc__ or "").strip()
    ]
    assert not undocumented


def test_imports_neither_pxr_nor_fastapi():
    code = "import sys, usd_xform.xmath; print(sorted(m for m in ('pxr', 'fastapi') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
