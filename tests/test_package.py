"""Packaging and layering: the console script, the version, and what each layer imports."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import usd_xform
from usd_xform.cli import SUBCOMMANDS


def test_console_script_lists_every_subcommand():
    exe = shutil.which("usd-xform", path=str(Path(sys.executable).parent))
    assert exe, "console script usd-xform is not installed beside the interpreter"
    result = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0
    for name in SUBCOMMANDS:
        assert name in result.stdout


def test_version():
    result = subprocess.run([sys.executable, "-m", "usd_xform", "--version"], capture_output=True, text=True, timeout=60)
    assert result.stdout.strip() == f"usd-xform {usd_xform.__version__}"


def test_usage_error_exits_2():
    result = subprocess.run([sys.executable, "-m", "usd_xform", "frobnicate"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert "invalid choice" in result.stderr


def test_math_layer_imports_neither_pxr_nor_fastapi():
    code = "import sys, usd_xform.xmath; bad = {'pxr', 'fastapi'} & set(sys.modules); assert not bad, bad"
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


def test_public_all_is_exact():
    assert len(usd_xform.__all__) == len(set(usd_xform.__all__))
    for name in usd_xform.__all__:
        assert hasattr(usd_xform, name), name


def test_import_is_light():
    code = (
        "import sys, usd_xform, usd_xform.errors; "
        "heavy = {'pxr', 'numpy'} & {m.split('.')[0] for m in sys.modules}; assert not heavy, heavy"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


def test_lazy_exports_are_the_layers_own_objects():
    from usd_xform.check import check_file
    from usd_xform.mirror import mirror_file

    assert usd_xform.check_file is check_file
    assert usd_xform.mirror_file is mirror_file
