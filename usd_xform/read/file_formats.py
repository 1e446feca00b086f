"""Layer formats that common USD builds read through a file-format plugin this
usd-core may lack.

usd-core (the PyPI wheel) reads ``usda``, ``usdc``, ``usd`` and ``usdz`` only.  Other
builds add ``Sdf.FileFormat`` plugins, and an arc to such an asset composes there: a
MaterialX look referenced as ``@./look.mtlx@``, an Alembic cache as a sublayer or a
value clip.  Here the same arc composes nothing, and usd-core says only "Cannot
determine file format".  :data:`PLUGIN_FORMATS` lists the formats with a plugin in
OpenUSD's own tree (built into the usual DCC and studio builds) and the widely deployed
third-party ones; :func:`missing_plugin` tells, by ``Sdf.FileFormat.FindByExtension``,
whether this build reads an asset's format.

Not listed, so an arc to them stays a failed layer: formats no USD build composes as
layers.  OpenVDB ``.vdb`` is one: ``UsdVolOpenVDBAsset`` names it in its ``filePath``
attribute, which no arc opens, and OpenUSD has no layer plugin for it; so are images
(``.exr``, ``.png``) and any other file an arc points at by mistake.
"""

from __future__ import annotations

from dataclasses import dataclass

from pxr import Ar, Sdf

__all__ = ["PLUGIN_FORMATS", "FormatPlugin", "missing_plugin"]


@dataclass(frozen=True)
class FormatPlugin:
    """A layer format read through a plugin.

    Attributes
    ----------
    extension : str
        Without the dot, lower case (``mtlx``).
    name : str
        The format's name (``MaterialX``).
    plugin : str
        The ``Sdf.FileFormat`` plugin that reads it, and where it comes from.
    holds : str
        What such a layer brings to a stage (what is absent when it is not composed).
    """

    extension: str
    name: str
    plugin: str
    holds: str


_OPENUSD = "OpenUSD's {} plugin"
_ADOBE = "a third-party plugin ({} of Adobe's USD file format plugins)"

#: The formats common USD builds read with a plugin, by extension.
PLUGIN_FORMATS: dict[str, FormatPlugin] = {p.extension: p for p in (
    FormatPlugin("mtlx", "MaterialX", _OPENUSD.format("usdMtlx"), "materials and shading networks (looks)"),
    FormatPlugin("abc", "Alembic", _OPENUSD.format("usdAbc"), "geometry, transforms and their animation"),
    FormatPlugin("drc", "Draco", _OPENUSD.format("usdDraco"), "compressed meshes"),
    FormatPlugin("gltf", "glTF", _ADOBE.format("usdGltf"), "meshes, materials, skeletons and animation"),
    FormatPlugin("glb", "glTF binary", _ADOBE.format("usdGltf"), "meshes, materials, skeletons and animation"),
    FormatPlugin("fbx", "FBX", _ADOBE.format("usdFbx"), "meshes, materials, skeletons and animation"),
    FormatPlugin("obj", "Wavefront OBJ", _ADOBE.format("usdObj"), "meshes and materials"),
    FormatPlugin("ply", "PLY", _ADOBE.format("usdPly"), "meshes and point clouds"),
    FormatPlugin("stl", "STL", _ADOBE.format("usdStl"), "meshes"),
    FormatPlugin("sbsar", "Substance archive", _ADOBE.format("usdSbsar"), "procedural materials"),
)}


def missing_plugin(asset: str) -> FormatPlugin | None:
    """The :data:`PLUGIN_FORMATS` entry of ``asset``'s format when this usd-core has no
    file format for its extension (``Sdf.FileFormat.FindByExtension``), else None (a
    format this build reads, or one no USD build reads as a layer)."""
    extension = Ar.GetResolver().GetExtension(asset).lower()
    plugin = PLUGIN_FORMATS.get(extension)
    if plugin is None or Sdf.FileFormat.FindByExtension(extension) is not None:
        return None
    return plugin
