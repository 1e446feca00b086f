"""Dependency vetting: every layer-format asset path, resolved as composition does, stays inside."""

from __future__ import annotations

import pytest
from pxr import Sdf, Usd, UsdUtils

from service.layer_deps import DependenciesRefused, find_outside_dependencies, vet_dependencies


@pytest.fixture()
def dirs(tmp_path):
    inside, outside = tmp_path / "upload", tmp_path / "outside"
    inside.mkdir()
    outside.mkdir()
    (outside / "secret.usda").write_text('#usda 1.0\ndef Xform "Secret" {}\n')
    (inside / "part.usda").write_text('#usda 1.0\ndef Xform "Part" {}\n')
    return inside, outside


def _layer(path, body, metadata=""):
    path.write_text(f"#usda 1.0\n({metadata})\n{body}\n")
    return str(path)


@pytest.mark.parametrize(
    ("kind", "metadata", "body"),
    [
        ("sublayer", "subLayers = [@../outside/secret.usda@]", ""),
        ("sublayer", "subLayers = [@{outside}/secret.usda@]", ""),
        ("reference", "", 'def "A" (references = @../outside/secret.usda@</Secret>) {}'),
        ("payload", "", 'def "A" (payload = @../outside/secret.usda@) {}'),
        ("reference", "", 'def "A" (clips = { dictionary c = { asset[] assetPaths = [@../outside/secret.usda@] } }) {}'),
        ("reference", "", 'def "A" (clips = { dictionary c = { string templateAssetPath = "../outside/secret.#.usda"\n'
                          ' double templateStartTime = 1\n double templateEndTime = 2\n double templateStride = 1 } }) {}'),
        ("reference", "", 'def "A" (clips = { dictionary c = { asset manifestAssetPath = @../outside/secret.usda@ } }) {}'),
        ("reference", "", 'def "A" (\n  variantSets = "v"\n)\n{\n  variantSet "v" = {\n    "a" {\n'
                          '      def "B" (references = @../outside/secret.usda@) {\n      }\n    }\n  }\n}'),
    ],
)
def test_dependencies_outside_are_found_without_opening_them(dirs, kind, metadata, body):
    inside, outside = dirs
    root = _layer(inside / "root.usda", body, metadata.format(outside=outside))
    refused, _ = find_outside_dependencies(root, [str(inside)])
    assert [(r.kind, r.layer.endswith("root.usda")) for r in refused] == [(kind, True)]
    assert Sdf.Layer.Find(str(outside / "secret.usda")) is None  # never opened
    with pytest.raises(DependenciesRefused, match=r"root.usda: 1 dependencies resolve outside") as info:
        vet_dependencies(root, [str(inside)], "root.usda")
    assert info.value.http_status == 403
    assert "outside/secret." in info.value.details["not_opened"][0]["asset_path"]


def test_nested_layers_inside_are_walked(dirs):
    inside, outside = dirs
    _layer(inside / "mid.usda", 'def "M" (references = @../outside/secret.usda@) {}')
    root = _layer(inside / "root.usda", 'def "A" (references = @./mid.usda@) {}', "subLayers = [@part.usda@]")
    refused, opened = find_outside_dependencies(root, [str(inside)])
    assert [(r.kind, r.layer.endswith("mid.usda")) for r in refused] == [("reference", True)]
    assert {layer.identifier.rsplit("/", 1)[-1] for layer in opened} == {"root.usda", "mid.usda", "part.usda"}


def test_inside_dependencies_textures_and_missing_files_pass(dirs):
    inside, _ = dirs
    root = _layer(
        inside / "root.usda",
        'def "A" (references = [@./part.usda@, @./missing.usda@, @nowhere_search_path.usda@]) {\n'
        '  asset tex = @../outside/wood.png@\n}',
        "subLayers = [@./part.usda@]",
    )
    assert vet_dependencies(root, [str(inside)], "root.usda")
    assert Usd.Stage.Open(root).GetPrimAtPath("/Part")  # composition sees the inside sublayer


def test_a_package_and_its_entries_are_inside(dirs, tmp_path):
    inside, _ = dirs
    source = _layer(tmp_path / "src.usda", 'def "A" (references = @./part_src.usda@) {}')
    (tmp_path / "part_src.usda").write_text('#usda 1.0\ndef Xform "P" {}\n')
    package = inside / "asset.usdz"
    assert UsdUtils.CreateNewUsdzPackage(source, str(package))
    assert vet_dependencies(str(package), [str(inside)], "asset.usdz")
    root = _layer(inside / "root.usda", 'def "A" (references = @./asset.usdz@) {}')
    refused, opened = find_outside_dependencies(root, [str(inside)])
    assert refused == [] and len(opened) >= 2


def test_a_root_layer_that_does_not_parse_is_left_to_the_open(dirs):
    inside, _ = dirs
    (inside / "junk.usda").write_bytes(b"\x00\x01 not usd")
    assert find_outside_dependencies(str(inside / "junk.usda"), [str(inside)]) == ([], [])
