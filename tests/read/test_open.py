"""open_stage: one-line InputErrors for bad files, usd-core's chatter captured."""

from __future__ import annotations

import subprocess
import sys
import zipfile

import pytest
from pxr import Sdf, Usd, UsdGeom

from tests.conftest import CORPUS
from usd_xform.errors import InputError
from usd_xform.read import composition_errors, open_stage


def good_usdc(tmp_path, name="good.usdc"):
    path = tmp_path / name
    stage = Usd.Stage.CreateNew(str(path))
    for i in range(50):
        UsdGeom.Xform.Define(stage, f"/W/x{i}").AddTranslateOp().Set((float(i), 0.0, 0.0))
    stage.Save()
    return path


def bad_files(tmp_path):
    """(path, expected text in the reason) for every kind of unreadable input."""
    random_bytes = tmp_path / "random.usdc"
    random_bytes.write_bytes(bytes(range(256)) * 8)
    truncated = tmp_path / "truncated.usdc"
    truncated.write_bytes(good_usdc(tmp_path).read_bytes()[:700])
    syntax = tmp_path / "syntax.usda"
    syntax.write_text('#usda 1.0\ndef Xform "A" {\n    double3 xformOp:translate = (1, 2\n}\n')
    not_usda = tmp_path / "text.usda"
    not_usda.write_text("hello, world\n")
    bad_zip = tmp_path / "broken.usdz"
    bad_zip.write_bytes(b"PK\x03\x04" + b"\x00" * 64)
    zip_of_text = tmp_path / "text.usdz"
    with zipfile.ZipFile(zip_of_text, "w") as z:
        z.writestr("readme.txt", "not usd")
    empty = tmp_path / "empty.usd"
    empty.write_bytes(b"")
    wrong_ext = tmp_path / "model.obj"
    wrong_ext.write_text("v 0 0 0\n")
    return [
        (tmp_path / "missing.usda", "no such file"),
        (tmp_path, "is a directory"),
        (wrong_ext, "not a USD file name"),
        (empty, "empty file"),
        (random_bytes, ""),
        (truncated, "truncated"),
        (syntax, "parse error"),
        (not_usda, ""),
        (bad_zip, ""),
        (zip_of_text, ""),
    ]


def test_bad_files_raise_one_line(tmp_path, capfd):
    for path, why in bad_files(tmp_path):
        with pytest.raises(InputError) as caught:
            open_stage(path)
        message = str(caught.value)
        assert message.startswith(f"{path}: "), message
        assert why in message, message
        assert "\n" not in message and "pxrInternal" not in message and "Error in" not in message, message
        assert len(message) < len(str(path)) + 260, message
    assert capfd.readouterr().err == ""


def test_syntax_error_names_the_line(tmp_path):
    path = tmp_path / "syntax.usda"
    path.write_text('#usda 1.0\ndef Xform "A" {\n    double3 xformOp:translate = (1, 2\n}\n')
    with pytest.raises(InputError, match=r"syntax\.usda: line 4, column 1: parse error"):
        open_stage(path)


def test_good_file_opens_silently(tmp_path, capfd):
    stage = open_stage(good_usdc(tmp_path))
    assert len(list(stage.Traverse())) == 51
    assert composition_errors(stage) == []
    assert capfd.readouterr().err == ""


def test_composition_errors_are_collected_not_printed(tmp_path, capfd):
    path = tmp_path / "refs.usda"
    path.write_text('#usda 1.0\ndef Xform "A" (references = @missing_asset.usda@) {\n}\n')
    diagnostics: list[str] = []
    stage = open_stage(path, diagnostics=diagnostics)
    errors = composition_errors(stage)
    assert len(errors) == 1 and "missing_asset.usda" in errors[0] and "\n" not in errors[0]
    assert any("missing_asset.usda" in d for d in diagnostics)
    assert capfd.readouterr().err == ""


@pytest.mark.corpus
def test_deprecated_crate_warning_is_captured(corpus, capfd):
    diagnostics: list[str] = []
    stage = open_stage(CORPUS / "openusd/extras/usd/tutorials/animatedTop/top.geom.usd", diagnostics=diagnostics)
    assert stage.GetPrimAtPath("/Top")
    assert any("deprecated version" in d for d in diagnostics)
    assert capfd.readouterr().err == ""


def test_usdz_opens(tmp_path):
    inner = good_usdc(tmp_path, "inner.usdc")
    package = tmp_path / "pkg.usdz"
    from pxr import UsdUtils

    assert UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(str(inner)), str(package))
    stage = open_stage(package)
    assert stage.GetPrimAtPath("/W/x3")


def test_subprocess_shows_only_our_line(tmp_path):
    """In a fresh interpreter, a corrupt file gives our one line and nothing from usd-core."""
    path = tmp_path / "random.usdc"
    path.write_bytes(b"\x01\x02garbage" * 100)
    code = ("import sys\nfrom usd_xform.read import open_stage\nfrom usd_xform.errors import InputError\n"
            "try:\n    open_stage(sys.argv[1])\nexcept InputError as e:\n    print(e, file=sys.stderr)\n")
    done = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0
    assert done.stdout == ""
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{path}: "), done.stderr
