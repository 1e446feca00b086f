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


def _in_variant(prim: str) -> str:
    """``prim`` (usda text) inside variant ``a`` of variant set ``v`` of prim ``/A``."""
    return f'def "A" (\n  variantSets = "v"\n)\n{{\n  variantSet "v" = {{\n    "a" {{\n      {prim}\n    }}\n  }}\n}}'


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
        ("payload", "", _in_variant('def "B" (payload = @../outside/secret.usda@) {}')),
        ("reference", "", _in_variant('def "B" (clips = { dictionary c = { asset[] assetPaths = [@../outside/secret.usda@] } }) {}')),
        ("reference", "", _in_variant('def "B" (clips = { dictionary c = { string templateAssetPath = "../outside/secret.#.usda"\n'
                                      ' double templateStartTime = 1\n double templateEndTime = 2\n double templateStride = 1 } }) {}')),
        ("reference", "", _in_variant('def "B" (clips = { dictionary c = { asset manifestAssetPath = @../outside/secret.usda@ } }) {}')),
        # composition opens no asset-valued attribute, but vetting refuses a layer-format one outside
        # (as the references of ExtractExternalReferences): nothing is read from beyond the roots
        ("reference", "", 'def "A" {\n  asset layer = @../outside/secret.usda@\n}'),
    ],
)
@pytest.mark.parametrize("encoding", ["usda", "usdc"])
def test_dependencies_outside_are_found_without_opening_them(dirs, kind, metadata, body, encoding):
    inside, outside = dirs
    root = _layer(inside / "root.usda", body, metadata.format(outside=outside))
    if encoding == "usdc":
        assert Sdf.Layer.FindOrOpen(root).Export(str(inside / "root.usdc"))
        root = str(inside / "root.usdc")
    refused, _ = find_outside_dependencies(root, [str(inside)])
    assert [(r.kind, r.layer.endswith(f"root.{encoding}")) for r in refused] == [(kind, True)]
    assert Sdf.Layer.Find(str(outside / "secret.usda")) is None  # never opened
    with pytest.raises(DependenciesRefused, match=rf"root.{encoding}: 1 dependencies resolve outside") as info:
        vet_dependencies(root, [str(inside)], f"root.{encoding}")
    assert info.value.http_status == 403
    assert "outside/secret." in info.value.details["not_opened"][0]["asset_path"]


def test_nested_layers_inside_are_walked(dirs):
    inside, outside = dirs
    _layer(inside / "mid.usda", 'def "M" (references = @../outside/secret.usda@) {}')
    root = _layer(inside / "root.usda", 'def "A" (references = @./mid.usda@) {}', "subLayers = [@part.usda@]")
    refused, opened = find_outside_dependencies(root, [str(inside)])
    assert [(r.kind, r.layer.endswith("mid.usda")) for r in refused] == [("reference", True)]
    assert {layer.identifier.rsplit("/", 1)[-1] for layer in opened} == {"root.usda", "mid.usda", "part.usda"}


@pytest.mark.parametrize(
    "clip",
    [
        "asset[] assetPaths = [@../outside/secret.usda@]",
        "asset manifestAssetPath = @../outside/secret.usda@",
        'string templateAssetPath = "../outside/secret.#.usda"\n double templateStartTime = 1\n'
        ' double templateEndTime = 2\n double templateStride = 1',
    ],
)
def test_a_nested_layer_whose_only_dependency_is_a_clip(dirs, clip):
    inside, outside = dirs
    (outside / "secret.1.usda").write_text('#usda 1.0\ndef Xform "Secret" {}\n')  # what the template matches
    _layer(inside / "clipped.usda", _in_variant(f'def "B" (clips = {{ dictionary c = {{ {clip} }} }}) {{}}'))
    _layer(inside / "mid.usda", 'def "M" (payload = @./clipped.usda@) {}')
    root = _layer(inside / "root.usda", "", "subLayers = [@./mid.usda@]")
    refused, opened = find_outside_dependencies(root, [str(inside)])
    assert [(r.layer.rsplit("/", 1)[-1], r.kind) for r in refused] == [("clipped.usda", "reference")]
    assert {layer.identifier.rsplit("/", 1)[-1] for layer in opened} == {"root.usda", "mid.usda", "clipped.usda"}
    assert not {"secret.usda", "secret.1.usda"} & {layer.identifier.rsplit("/", 1)[-1] for layer in Sdf.Layer.GetLoadedLayers()}


def test_a_package_whose_layer_depends_on_a_layer_outside(dirs, tmp_path):
    inside, outside = dirs
    source = _layer(tmp_path / "root.usda", _in_variant(
        f'def "B" (clips = {{ dictionary c = {{ asset[] assetPaths = [@{outside}/secret.usda@] }} }}) {{}}'))
    package = inside / "asset.usdz"
    writer = Sdf.ZipFileWriter.CreateNew(str(package))
    writer.AddFile(source, "root.usda")
    writer.Save()
    refused, _ = find_outside_dependencies(str(package), [str(inside)])
    assert [(r.kind, r.asset_path) for r in refused] == [("reference", f"{outside}/secret.usda")]
    assert Sdf.Layer.Find(str(outside / "secret.usda")) is None


def test_legacy_clip_metadata_is_not_composed(dirs):
    """usd-core no longer reads the pre-``clips`` keys (``clipAssetPaths``, ...): composition
    opens nothing they name, so vetting need not look at them (it would have to if this failed)."""
    inside, outside = dirs
    root = _layer(inside / "root.usda", 'def "A" (\n  clipAssetPaths = [@../outside/secret.usda@]\n  clipPrimPath = "/Secret"\n'
                                        '  clipActive = [(0, 0)]\n  clipManifestAssetPath = @../outside/secret.usda@\n)\n'
                                        '{\n  double v\n}')
    assert find_outside_dependencies(root, [str(inside)])[0] == []
    stage = Usd.Stage.Open(root)
    assert stage.GetPrimAtPath("/A").GetAttribute("v").Get(0) is None
    assert Sdf.Layer.Find(str(outside / "secret.usda")) is None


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
