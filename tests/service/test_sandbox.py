"""Asset-root containment: relative, absolute, '..', symlinks; upload file names."""

from __future__ import annotations

import os

import pytest

from service.sandbox import PathNotFound, PathRefused, is_inside, resolve_input, resolve_output
from service.uploads import safe_filename
from usd_xform.errors import OutputError


@pytest.fixture()
def tree(tmp_path):
    root, other, outside = tmp_path / "root", tmp_path / "other", tmp_path / "outside"
    for folder in (root / "a", other, outside):
        folder.mkdir(parents=True)
    (root / "a" / "x.usda").write_text("#usda 1.0\n")
    (other / "y.usda").write_text("#usda 1.0\n")
    (outside / "secret.usda").write_text("#usda 1.0\n")
    (root / "a" / "escape.usda").symlink_to(outside / "secret.usda")
    (root / "a" / "to_other.usda").symlink_to(other / "y.usda")
    (root / "linkdir").symlink_to(outside, target_is_directory=True)
    return [root.resolve(), other.resolve()], outside


def test_relative_and_absolute_paths_inside_resolve(tree):
    roots, _ = tree
    assert resolve_input("a/x.usda", roots) == roots[0] / "a" / "x.usda"
    assert resolve_input("y.usda", roots) == roots[1] / "y.usda"  # the first root that has it
    assert resolve_input(str(roots[0] / "a" / "x.usda"), roots) == roots[0] / "a" / "x.usda"
    assert resolve_input("a/./../a/x.usda", roots) == roots[0] / "a" / "x.usda"
    assert resolve_input("a/to_other.usda", roots) == roots[1] / "y.usda"  # a link between roots


@pytest.mark.parametrize(
    ("path", "why"),
    [
        ("../outside/secret.usda", "'..'"),
        ("a/../../outside/secret.usda", "'..'"),
        ("a/escape.usda", "symlink"),
        ("linkdir/secret.usda", "symlink"),
    ],
)
def test_escapes_are_refused(tree, path, why):
    roots, _ = tree
    with pytest.raises(PathRefused, match=why) as info:
        resolve_input(path, roots)
    assert info.value.http_status == 403


def test_absolute_paths_outside_and_disabled_roots_are_refused(tree):
    roots, outside = tree
    with pytest.raises(PathRefused, match="outside the asset roots"):
        resolve_input(str(outside / "secret.usda"), roots)
    with pytest.raises(PathRefused, match="USD_XFORM_ASSET_ROOTS"):
        resolve_input("a/x.usda", [])
    with pytest.raises(PathRefused):
        resolve_input(str(roots[0]) + "-sibling/x.usda", roots)  # a prefix is not a parent


def test_missing_inputs_are_404(tree):
    roots, _ = tree
    with pytest.raises(PathNotFound) as info:
        resolve_input("a/none.usda", roots)
    assert info.value.http_status == 404


def test_outputs_need_an_existing_directory_inside(tree):
    roots, _ = tree
    assert resolve_output("a/new.usda", roots) == roots[0] / "a" / "new.usda"
    with pytest.raises(OutputError, match="does not exist"):
        resolve_output("nowhere/new.usda", roots)
    with pytest.raises(PathRefused):
        resolve_output("linkdir/new.usda", roots)
    with pytest.raises(PathRefused):
        resolve_output("a/escape.usda", roots)  # would overwrite through a link outside


def test_is_inside_resolves_links(tree):
    roots, outside = tree
    assert is_inside(roots[0] / "a" / "x.usda", roots)
    assert not is_inside(roots[0] / "a" / "escape.usda", roots)
    assert not is_inside(outside, roots)


@pytest.mark.parametrize(
    ("name", "safe"),
    [
        ("rig.usda", "rig.usda"),
        ("../../etc/passwd.USDA", "passwd.usda"),
        ("C:\\assets\\my rig (v2).usdc", "my_rig_v2.usdc"),
        ("-rf .usdz", "rf.usdz"),
        (".usda", "upload.usda"),
        ("ünïcode\nname.usd", "n_code_name.usd"),
    ],
)
def test_upload_names_are_made_safe(name, safe):
    assert safe_filename(name) == safe
    assert os.sep not in safe_filename(name)
