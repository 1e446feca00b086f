"""Hostile USD files, generated with usd-core (or byte surgery on its output) into a folder.

Each builder writes one file and returns its path.  The catalogue :data:`MALFORMED`
lists the files no reader can make sense of (the CLI must exit 2 with one line naming
the file and the problem, the service must answer 422); the other builders write files
that are valid but hostile by size or content (NaN floods, 10,000-deep nesting, ten
million joint matrices, odd names) or that try to escape the asset roots.
"""

from __future__ import annotations

import hashlib
import os
import random
import struct
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, UsdUtils, Vt

#: The matrix of ``sheared``: row 1 leans 26.6 degrees towards x (XF001 sheared-local).
SHEAR = Gf.Matrix4d(1, 0, 0, 0, 0.5, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1)


def sheared(path: Path) -> Path:
    """/World (translated) and /World/Sheared (a sheared matrix op): one XF001 error."""
    stage = Usd.Stage.CreateNew(str(path))
    world = UsdGeom.Xform.Define(stage, "/World")
    world.AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    UsdGeom.Xform.Define(stage, "/World/Sheared").AddTransformOp().Set(SHEAR)
    stage.GetRootLayer().Save()
    return path


def clean(path: Path) -> Path:
    """One translated, rotated Xform: no findings."""
    stage = Usd.Stage.CreateNew(str(path))
    xform = UsdGeom.Xform.Define(stage, "/Clean")
    xform.AddTranslateOp().Set(Gf.Vec3d(0, 1, 0))
    xform.AddRotateXYZOp().Set(Gf.Vec3f(10, 20, 30))
    stage.GetRootLayer().Save()
    return path


def as_usdc(source: Path, path: Path) -> Path:
    assert Sdf.Layer.FindOrOpen(str(source)).Export(str(path))
    return path


def as_usdz(source: Path, path: Path) -> Path:
    assert UsdUtils.CreateNewUsdzPackage(str(source), str(path))
    return path


# -- malformed ------------------------------------------------------------------------


def _usdc_bytes(folder: Path) -> bytes:
    source = sheared(folder / ".seed.usda")
    data = as_usdc(source, folder / ".seed.usdc").read_bytes()
    source.unlink()
    (folder / ".seed.usdc").unlink()
    return data


def truncated_usdc(path: Path) -> Path:
    """A crate file cut in half: its table of contents points past the end."""
    data = _usdc_bytes(path.parent)
    path.write_bytes(data[: len(data) // 2])
    return path


def truncated_header_usdc(path: Path) -> Path:
    """The first 16 bytes of a crate file: too short for its bootstrap header."""
    path.write_bytes(_usdc_bytes(path.parent)[:16])
    return path


def bitflipped_magic_usdc(path: Path) -> Path:
    """A crate file with one bit of its ``PXR-USDC`` magic flipped."""
    data = bytearray(_usdc_bytes(path.parent))
    data[3] ^= 0x01
    path.write_bytes(bytes(data))
    return path


def bitflipped_toc_usdc(path: Path) -> Path:
    """A crate file whose table-of-contents offset (bootstrap bytes 16-24) has its
    top bit flipped: an offset 2**63 bytes past the end."""
    data = bytearray(_usdc_bytes(path.parent))
    data[23] ^= 0x80
    path.write_bytes(bytes(data))
    return path


def random_bytes_usda(path: Path) -> Path:
    """64 KiB of (seeded) random bytes named .usda."""
    path.write_bytes(random.Random(7).randbytes(65536))
    return path


def random_bytes_usdc(path: Path) -> Path:
    """Random bytes after a valid ``PXR-USDC`` magic and version."""
    path.write_bytes(b"PXR-USDC\x00\x0a\x00\x00\x00\x00\x00\x00" + random.Random(8).randbytes(4096))
    return path


def syntax_error_usda(path: Path) -> Path:
    """A usda file whose tuple is never closed (the parser stops at line 5)."""
    path.write_text('#usda 1.0\ndef Xform "A"\n{\n    double3 xformOp:translate = (1, 2\n}\n')
    return path


def not_utf8_usda(path: Path) -> Path:
    """A usda whose prim name holds a byte sequence that is not UTF-8 (usd-core's error
    message then quotes it, and cannot be turned into a Python string)."""
    path.write_bytes(b'#usda 1.0\ndef Xform "A\xe4(B"\n{\n}\n')
    return path


def bad_header_usda(path: Path) -> Path:
    """Text that is not usda at all (no ``#usda`` header)."""
    path.write_text('def Xform "A" {}\n')
    return path


def empty_usda(path: Path) -> Path:
    path.write_bytes(b"")
    return path


def usdc_named_usda(path: Path) -> Path:
    """A crate file under a .usda name (usd-core picks the parser by extension)."""
    path.write_bytes(_usdc_bytes(path.parent))
    return path


def deflated_usdz(path: Path) -> Path:
    """A zip whose USD entry is deflate-compressed (usdz entries must be stored)."""
    source = sheared(path.parent / ".deflated.usda")
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.write(source, "sheared.usda")
    source.unlink()
    return path


def _patch_zip_headers(data: bytes, local: bool, central: bool, size: int) -> bytes:
    """``data`` with every local / central zip header's sizes set to ``size``."""
    patched = bytearray(data)
    for signature, offset, wanted in ((b"PK\x03\x04", 18, local), (b"PK\x01\x02", 20, central)):
        start = patched.find(signature)
        while wanted and start >= 0:
            struct.pack_into("<II", patched, start + offset, size, size)
            start = patched.find(signature, start + 4)
    return bytes(patched)


def huge_sizes_usdz(path: Path) -> Path:
    """A usdz whose entries declare 2 GiB (compressed and uncompressed) in their
    local and central headers, in a 1 KiB file."""
    source = sheared(path.parent / ".huge.usda")
    packed = as_usdz(source, path.parent / ".huge.usdz")
    path.write_bytes(_patch_zip_headers(packed.read_bytes(), True, True, 0x7FFFFF00))
    source.unlink()
    packed.unlink()
    return path


def not_a_zip_usdz(path: Path) -> Path:
    """A usda text named .usdz."""
    path.write_text('#usda 1.0\ndef Xform "A"\n{\n}\n')
    return path


@dataclass(frozen=True)
class Malformed:
    """A file that cannot be read and the words its one-line error must contain."""

    name: str
    build: Callable[[Path], Path]
    reason: str  #: a regex the error message (after the file name) matches


MALFORMED: tuple[Malformed, ...] = (
    Malformed("truncated.usdc", truncated_usdc, r"truncated|corrupt"),
    Malformed("truncated-header.usdc", truncated_header_usdc, r"too small|bootstrap"),
    Malformed("bitflip-magic.usdc", bitflipped_magic_usdc, r"cannot read|not a|usdc|crate|magic|bootstrap|layer"),
    Malformed("bitflip-toc.usdc", bitflipped_toc_usdc, r"corrupt|truncated|offset|table of contents|cannot read"),
    Malformed("random.usda", random_bytes_usda, r"not a valid usda|cannot read|parse|syntax"),
    Malformed("random-crate.usdc", random_bytes_usdc, r"corrupt|truncated|cannot read|crate|bootstrap|version"),
    Malformed("syntax.usda", syntax_error_usda, r"line 5, column 1: parse error"),
    Malformed("crate-named.usda", usdc_named_usda, r"not a valid usda"),
    Malformed("not-utf8.usda", not_utf8_usda, r"not UTF-8"),
    Malformed("no-header.usda", bad_header_usda, r"not a valid usda|cannot read|header|parse"),
    Malformed("empty.usda", empty_usda, r"empty file"),
    Malformed("deflated.usdz", deflated_usdz, r"compressed files are not supported"),
    Malformed("huge-sizes.usdz", huge_sizes_usdz, r"usdz package|cannot read|zip"),
    Malformed("text.usdz", not_a_zip_usdz, r"usdz package|cannot read|zip"),
)


# -- valid but hostile ------------------------------------------------------------------


def unaligned_usdz(path: Path) -> Path:
    """``sheared`` (as usdc) in a zip written by Python's zipfile: stored, but its data
    does not start on the 64-byte boundary the usdz spec asks for."""
    source = sheared(path.parent / ".unaligned.usda")
    crate = as_usdc(source, path.parent / ".unaligned.usdc")
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as archive:
        archive.write(crate, "x.usdc")  # a 5-character name: offset 30 + 6 = 36, not aligned
    with zipfile.ZipFile(path) as archive:
        info = archive.infolist()[0]
    assert (info.header_offset + 30 + len(info.filename)) % 64 != 0
    source.unlink()
    crate.unlink()
    return path


def nan_flood_usdc(path: Path, prims: int = 1000, samples: int = 5) -> Path:
    """``prims`` Xforms whose matrix op is NaN/Inf at the default time and at
    ``samples`` time samples each (every finite-looking value poisoned)."""
    layer = Sdf.Layer.CreateNew(str(path))
    poison = [Gf.Matrix4d(float("nan")), Gf.Matrix4d(float("inf")), Gf.Matrix4d(-float("inf"))]
    with Sdf.ChangeBlock():
        root = Sdf.PrimSpec(layer, "Flood", Sdf.SpecifierDef, "Xform")
        for i in range(prims):
            prim = Sdf.PrimSpec(root, f"P{i}", Sdf.SpecifierDef, "Xform")
            attr = Sdf.AttributeSpec(prim, "xformOp:transform", Sdf.ValueTypeNames.Matrix4d)
            attr.default = poison[i % 3]
            for t in range(samples):
                layer.SetTimeSample(attr.path, float(t), poison[(i + t) % 3])
            order = Sdf.AttributeSpec(prim, "xformOpOrder", Sdf.ValueTypeNames.TokenArray, variability=Sdf.VariabilityUniform)
            order.default = Vt.TokenArray(["xformOp:transform"])
    layer.Save()
    return path


def deep_usda(path: Path, depth: int = 10_000) -> Path:
    """Xforms nested ``depth`` deep (each translated by 1 along x), written as text."""
    opening = (
        f'def Xform "N{i}"\n{{\n    double3 xformOp:translate = (1, 0, 0)\n'
        '    uniform token[] xformOpOrder = ["xformOp:translate"]\n'
        for i in range(depth)
    )
    path.write_text("#usda 1.0\n" + "".join(opening) + "}\n" * depth)
    return path


def stack_overflow_usda(path: Path, depth: int = 100_000) -> Path:
    """Xforms nested ``depth`` deep (12 MB of usda): past about 50,000 levels
    ``Usd.Stage.Open`` overflows an 8 MiB stack and the process dies with SIGSEGV."""
    return deep_usda(path, depth)


#: Joints of :func:`giant_skeleton_usdc`.
GIANT_JOINTS = 10_000_000


def giant_skeleton_usdc(path: Path, joints: int = GIANT_JOINTS) -> Path:
    """A Skeleton with ``joints`` joints and as many identity bind transforms (1.3 GB
    of crate file, written from Vt arrays without a numpy copy)."""
    stage = Usd.Stage.CreateNew(str(path))
    skel = UsdSkel.Skeleton.Define(stage, "/Rig/Skel")
    skel.GetJointsAttr().Set(Vt.TokenArray(joints, "j"))
    skel.GetBindTransformsAttr().Set(Vt.Matrix4dArray(joints, Gf.Matrix4d(1)))
    stage.GetRootLayer().Save()
    return path


#: File names a shell, argparse or a terminal may trip over.
ODD_NAMES = ("with space.usda", "ünïcødé ✓ 資産.usda", "-x.usda", "new\nline.usda", "semi;colon$(x).usda", "tab\there.usdc")


# -- escapes ---------------------------------------------------------------------------

#: A string that only the sentinel layer holds (its prim name).
SENTINEL_TOKEN = "SentinelOutsideTheRoots_7f3a9c"


def sentinel(path: Path) -> Path:
    path.write_text(f'#usda 1.0\n(\n    doc = "{SENTINEL_TOKEN}"\n)\n\ndef Xform "{SENTINEL_TOKEN}"\n{{\n    double3 xformOp:translate = (1, 2, 3)\n    uniform token[] xformOpOrder = ["xformOp:translate"]\n}}\n')
    return path


def escaping(path: Path, kind: str, asset: str) -> Path:
    """A usda whose /World depends on ``asset`` (as authored) by ``kind``
    (``sublayer``, ``reference`` or ``payload``)."""
    if kind == "sublayer":
        text = f'#usda 1.0\n(\n    subLayers = [@{asset}@]\n)\n\ndef Xform "World"\n{{\n}}\n'
    else:
        arc = {"reference": "references", "payload": "payload"}[kind]
        text = f'#usda 1.0\n\ndef Xform "World" (\n    prepend {arc} = @{asset}@</{SENTINEL_TOKEN}>\n)\n{{\n}}\n'
    path.write_text(text)
    return path


def nested_escape(path: Path, asset: str) -> Path:
    """A usda that sublayers a sibling layer (inside) which references ``asset``."""
    inner = escaping(path.with_name(path.stem + "-inner.usda"), "reference", asset)
    path.write_text(f'#usda 1.0\n(\n    subLayers = [@./{inner.name}@]\n)\n')
    return path


def usdz_with_escape(path: Path, asset: str) -> Path:
    """A usdz whose root layer references ``asset`` outside the package."""
    source = escaping(path.parent / ".escape-in-usdz.usda", "reference", asset)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as archive:
        info = zipfile.ZipInfo("root.usda")
        data = source.read_bytes()
        # pad the local header's extra field so the data starts on a 64-byte boundary
        info.extra = b"\x00" * (-(30 + len(info.filename)) % 64)
        archive.writestr(info, data)
    source.unlink()
    return path


def digests(folder: Path) -> dict[str, str]:
    """sha256 of every file below ``folder`` (links not followed), by relative path."""
    found = {}
    for root, _, names in os.walk(folder):
        for name in names:
            file = Path(root) / name
            if file.is_symlink() or not file.is_file():
                continue
            digest = hashlib.sha256()
            with open(file, "rb") as handle:
                for block in iter(lambda: handle.read(1 << 22), b""):
                    digest.update(block)
            found[str(file.relative_to(folder))] = digest.hexdigest()
    return found

