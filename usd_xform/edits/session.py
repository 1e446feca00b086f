"""Where edits go and how they are written: :class:`EditSession`.

An edit session opens a stage on an input file, exposes it for authoring (``.stage``,
whose edit target is the layer that receives the edits) and writes the result with
:meth:`EditSession.save`.  Three modes:

``output`` (``-o OUT``)
    The input's root layer with the edits, written to ``OUT`` in the format of its
    extension: ``.usda`` (text), ``.usdc`` (crate), ``.usd`` (the input's own
    encoding, in every mode: text stays text, crate and packages give crate) or
    ``.usdz`` (a package).  Relative asset paths in the root layer (sublayers, references,
    payloads, asset-valued attributes) are re-anchored to ``OUT``'s directory, so
    everything the input referenced still resolves from the output.

    A ``.usdz`` input written to ``.usda/.usdc/.usd`` exports the package's *root
    layer* (not a flattened stage): composition arcs and asset paths that pointed
    into the package become package-relative paths into the input package
    (``../in/asset.usdz[geo/body.usdc]``), so the input package must stay where it
    is.  A ``.usdz`` input written to ``.usdz`` is re-packaged: the new root layer
    plus every other file of the input package, unchanged.  Any other input written
    to ``.usdz`` is packaged with ``UsdUtils.CreateNewUsdzPackage``, which gathers
    its dependencies into the package.

``overlay`` (``--overlay OUT``)
    A new layer holding only the edits, which sublayers the input by a path
    relative to ``OUT`` and repeats the input root layer's stage metadata
    (``upAxis``, ``metersPerUnit``, ``timeCodesPerSecond``, ...) so that the
    overlay composes to the same stage.  The stage is opened on the overlay and
    its edit target is the overlay.  ``OUT`` must be ``.usda``, ``.usdc`` or ``.usd``.
    An overlay cannot remove what the input authors, and its opinion on an attribute
    answers for every time: write with :func:`usd_xform.edits.set_value` and
    :func:`usd_xform.edits.author_local`, which keep the input's other samples and
    its op stacks (see there).

``in_place`` (``--in-place``)
    The input's root layer with the edits replaces the input (same encoding; a
    package is re-packaged as above).

Whatever the mode, :meth:`EditSession.save` writes to a temporary file in the
destination directory and moves it over the destination with :func:`os.replace`,
so a reader never sees a half-written file; on failure nothing is left behind.  The
input file is never written unless the mode is ``in_place``, and the input's layer is
not modified even in memory (other stages sharing it are unaffected).  Invalid
destinations are refused by :meth:`EditSession.open`, before any work is done.

The stage of ``output`` and ``in_place`` sessions is opened on a copy of the input's
root layer, made in one of two ways:

* a *work file*, when the destination keeps the input's encoding (text to ``.usda``,
  crate to ``.usdc``, either to ``.usd``): the input file is copied byte for byte to a
  hidden temporary file beside the destination and the layer is read from there (once,
  values on demand).  :meth:`EditSession.save` saves a text layer in place and renames
  the work file over the destination; an edited crate layer is exported to a second
  hidden file beside the destination, renamed over it, and the work file is removed
  (a crate saved in place would append the changed values and keep the replaced ones
  as dead bytes, so the file would grow with every edit; the export is as compact as
  any fresh export, for about the same CPU time, while usd-core holds a copy of the
  layer's data as it writes); with nothing edited the work file, the input's bytes, is
  the output.  A work file that is not saved is removed by :meth:`EditSession.close` (or
  on leaving a ``with`` block, or when the session is garbage-collected); only a
  process killed outright leaves it (``.OUT.*``);
* otherwise (a package, or a change of encoding) an unsaved in-memory copy of the
  input's root layer, identified as a file beside the input, exported on save.

Either way relative asset paths resolve as from the input.  ``mask`` (prim paths)
limits the composed stage to those prims with their ancestors and descendants
(``Usd.StagePopulationMask``): the layer is still read and written whole, but an
edit that touches a few prims of a large stage composes only those.

Examples
--------
>>> session = EditSession.open("shot.usda", "overlay", "shot.fix.usda")  # doctest: +SKIP
>>> prim = session.stage.GetPrimAtPath("/World/Chair")                   # doctest: +SKIP
>>> author_local(prim, local)                                            # doctest: +SKIP
>>> session.save()                                                       # doctest: +SKIP
"""

from __future__ import annotations

import errno
import os
import shutil
import tempfile
import uuid
import weakref
from collections.abc import Iterable
from enum import Enum
from pathlib import Path

from pxr import Ar, Sdf, Tf, Usd, UsdUtils

from usd_xform.errors import InputError, OutputError, UsageError
from usd_xform.read import captured_diagnostics, open_stage
from usd_xform.read.opening import check_usd_file

__all__ = ["EditMode", "EditSession", "LAYER_SUFFIXES", "OUTPUT_SUFFIXES", "prim_paths"]

#: Extensions a plain layer can be written as.
LAYER_SUFFIXES = (".usda", ".usdc", ".usd")
#: Extensions accepted for ``output`` mode.
OUTPUT_SUFFIXES = LAYER_SUFFIXES + (".usdz",)

#: Root-layer metadata an overlay repeats so it composes to the same stage (the
#: stage reads these from its root layer only; ``timeCodesPerSecond`` also sets
#: the time scale applied to sublayers).
_STAGE_METADATA = (
    "defaultPrim",
    "upAxis",
    "metersPerUnit",
    "kilogramsPerUnit",
    "startTimeCode",
    "endTimeCode",
    "timeCodesPerSecond",
    "framesPerSecond",
)


class EditMode(str, Enum):
    """Where an :class:`EditSession` writes its edits."""

    OUTPUT = "output"
    OVERLAY = "overlay"
    IN_PLACE = "in_place"


class EditSession:
    """A stage opened for editing and the rule for writing it back.

    Create with :meth:`open` (also a context manager: leaving the block calls
    :meth:`close`); author on :attr:`stage` (its edit target is :attr:`edit_layer`);
    write with :meth:`save`.

    Attributes
    ----------
    mode : EditMode
    input_path : Path
        The input file (absolute).
    destination : Path
        The file :meth:`save` writes (absolute): ``OUT``, or the input for ``in_place``.
    stage : Usd.Stage
        The stage to author on.
    edit_layer : Sdf.Layer
        The layer receiving the edits (the stage's root layer): a copy of the input's
        root layer (``output``, ``in_place``; read from the work file, or in memory)
        or the overlay (``overlay``).
    """

    def __init__(self, mode: EditMode, input_path: Path, destination: Path, stage: Usd.Stage,
                 package: bool, work: Path | None = None) -> None:
        self.mode = mode
        self.input_path = input_path
        self.destination = destination
        self.stage = stage
        self.edit_layer = stage.GetRootLayer()
        self._package = package
        self._work = work
        self._discard = weakref.finalize(self, _remove, work) if work is not None else None

    def __enter__(self) -> EditSession:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def close(self) -> None:
        """Remove the work file if it was not saved (nothing else is written).  The
        stage stays readable; a later :meth:`save` exports its layer."""
        if self._discard is not None:
            self._discard()
        self._work = self._discard = None

    # -- opening -------------------------------------------------------------------

    @classmethod
    def open(cls, input_path: str | os.PathLike, mode: EditMode | str,
             output_path: str | os.PathLike | None = None, *,
             mask: Iterable[str | Sdf.Path] | None = None) -> EditSession:
        """Open ``input_path`` for editing in ``mode``.

        Parameters
        ----------
        input_path : path-like
            A USD file (``.usda``, ``.usdc``, ``.usd``, ``.usdz``).
        mode : EditMode or {"output", "overlay", "in_place"}
        output_path : path-like, optional
            Required for ``output`` and ``overlay``; must be absent (or the input
            itself) for ``in_place``.
        mask : iterable of prim paths, optional
            Compose only these prims, their ancestors and their descendants (strings
            that are not absolute prim paths are left out, so a missing prim is simply
            absent from the stage).  None composes the whole stage.

        Raises
        ------
        UsageError
            Unknown mode, a missing ``output_path``, or an ``output_path`` with ``in_place``.
        OutputError
            The destination is the input (outside ``in_place``), has an unsupported
            extension, is a directory, or its directory is missing or not writable
            (also when the work file cannot be made there).
        InputError
            The input cannot be opened (from :func:`usd_xform.read.open_stage`).
        """
        try:
            mode = EditMode(mode)
        except ValueError:
            raise UsageError(f"unknown edit mode {mode!r} (expected output, overlay or in_place)") from None
        source = Path(os.path.abspath(input_path))
        destination = _destination(mode, source, output_path)
        population = _population(mask)
        check_usd_file(source)
        suffix = _work_suffix(mode, source, destination)
        if suffix is not None:
            work, stage = _open_work_file(source, destination, suffix, population)
            return cls(mode, source, destination, stage, False, work)
        # the input's layer stack only (nothing composed): errors as usd-core reports them
        base = open_stage(str(source), mask=Usd.StagePopulationMask())
        input_layer = base.GetRootLayer()
        if mode is EditMode.OVERLAY:
            root = _overlay_layer(input_layer, destination.suffix)
        else:
            root = _editable_copy(input_layer, source)
        return cls(mode, source, destination, _compose(root, population), _is_package(input_layer))

    # -- saving --------------------------------------------------------------------

    def save(self) -> Path:
        """Write the edits to :attr:`destination` atomically and return it.

        Raises
        ------
        OutputError
            The file cannot be written; the destination is left as it was.
        """
        dest = self.destination
        try:
            if self._work is not None:
                self._save_work_file(dest)
            elif dest.suffix.lower() == ".usdz":
                self._save_package(dest)
            else:
                layer = self._layer_for(dest.parent, dest.suffix)
                atomic_write(dest, lambda tmp: _export(layer, tmp, self._encoding(dest)))
        except OSError as exc:
            raise OutputError(f"{dest}: cannot write ({exc.strerror or exc})") from None
        except Tf.ErrorException as exc:
            raise OutputError(f"{dest}: cannot write ({' '.join(str(exc).split())})") from None
        return dest

    def _save_work_file(self, dest: Path) -> None:
        """Write the edit layer to ``dest`` through its work file, which is gone after.

        A text layer is saved into its work file (usd-core writes it whole) and that
        replaces ``dest``; so does the work file of a layer nothing edited (the input's
        bytes).  An edited crate layer is exported to a new file beside ``dest``
        instead (:func:`atomic_write`): a crate saved in place appends the changed
        values and keeps those they replace as dead bytes (a mirror of an animation
        doubles the file, and each later edit grows it again), an export writes only
        what the layer holds."""
        work, discard = self._work, self._discard
        self._work = self._discard = None
        try:
            if not work.is_file():  # usd-core would make the folders again, or read a file gone
                raise OSError(errno.ENOENT, f"its work file {work.name} was removed")
            if self.edit_layer.dirty and not _is_text(work):
                with captured_diagnostics():
                    atomic_write(dest, lambda tmp: _export(self.edit_layer, tmp, self._encoding(dest)))
                discard()
                return
            with captured_diagnostics():
                saved = self.edit_layer.Save()
            if not saved:
                raise OSError(0, "saving the layer failed")
            os.chmod(work, _file_mode(dest))
            os.replace(work, dest)
            discard.detach()
        except BaseException:
            discard()
            raise

    def _layer_for(self, directory: Path, suffix: str) -> Sdf.Layer:
        """The layer to write into ``directory``: the edit layer itself where its
        relative asset paths already resolve from there, else a copy of it whose paths
        do (re-anchored; an overlay's sublayer path to the input)."""
        overlay = self.mode is EditMode.OVERLAY
        if not overlay and directory == Path(self.edit_layer.identifier).parent:
            return self.edit_layer
        layer = Sdf.Layer.CreateAnonymous(suffix)
        layer.TransferContent(self.edit_layer)
        if overlay:
            layer.subLayerPaths = [_relative_path(str(self.input_path), directory)]
        else:
            _reanchor(layer, self.edit_layer, directory)
        return layer

    def _encoding(self, dest: Path) -> str | None:
        """Encoding for a ``.usd`` destination: the input's own (``usda`` or ``usdc``)."""
        if dest.suffix.lower() != ".usd":
            return None
        return "usda" if _is_text(self.input_path) else "usdc"

    def _save_package(self, dest: Path) -> None:
        with tempfile.TemporaryDirectory(dir=dest.parent, prefix=f".{dest.stem}.") as work:
            work = Path(work)
            if self._package:
                root_name = _repackage_members(self.input_path, work)
                layer = Sdf.Layer.CreateAnonymous(Path(root_name).suffix)
                layer.TransferContent(self.edit_layer)
                _unanchor_package(layer, self.edit_layer, self.input_path)
                _export(layer, work / root_name, None)
                _write_package(work, root_name, dest)
            else:
                root_name = dest.stem + ".usdc"
                _export(self._layer_for(work, ".usdc"), work / root_name, None)

                def package(tmp: Path) -> None:
                    if not UsdUtils.CreateNewUsdzPackage(str(work / root_name), str(tmp)):
                        raise OSError(0, "usdz packaging failed")

                atomic_write(dest, package)


# -- destinations --------------------------------------------------------------------


def _destination(mode: EditMode, source: Path, output_path) -> Path:
    if mode is EditMode.IN_PLACE:
        if output_path is not None and not _same_file(Path(os.path.abspath(output_path)), source):
            raise UsageError("an in-place edit takes no output path")
        dest = source
        allowed = OUTPUT_SUFFIXES
    else:
        if output_path is None:
            raise UsageError(f"{mode.value} mode needs an output path")
        dest = Path(os.path.abspath(output_path))
        if _same_file(dest, source):
            raise OutputError(f"{dest}: the output is the input; use in-place mode to replace it")
        allowed = LAYER_SUFFIXES if mode is EditMode.OVERLAY else OUTPUT_SUFFIXES
    if dest.suffix.lower() not in allowed:
        raise OutputError(f"{dest}: unsupported output extension {dest.suffix or '(none)'!r} "
                          f"(expected one of {', '.join(allowed)})")
    if dest.is_dir():
        raise OutputError(f"{dest}: is a directory")
    if not dest.parent.is_dir():
        raise OutputError(f"{dest}: directory {dest.parent} does not exist")
    if not os.access(dest.parent, os.W_OK | os.X_OK):
        raise OutputError(f"{dest}: directory {dest.parent} is not writable")
    if dest.exists() and not os.access(dest, os.W_OK):
        raise OutputError(f"{dest}: file is not writable")
    return dest


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


# -- layers ----------------------------------------------------------------------------


def _population(mask: Iterable[str | Sdf.Path] | None) -> Usd.StagePopulationMask | None:
    """The population mask of ``mask``'s absolute prim paths (None: the whole stage)."""
    if mask is None:
        return None
    mask = list(mask)
    texts = [item for item in mask if not isinstance(item, Sdf.Path)]
    paths = [path for path in mask if isinstance(path, Sdf.Path) and path.IsAbsolutePath() and path.IsPrimPath()]
    return Usd.StagePopulationMask(paths + [path for path in prim_paths(map(str, texts)) if path is not None])


def prim_paths(texts: Iterable[str]) -> list[Sdf.Path | None]:
    """Each text as an absolute prim path, None where it is not one (parsed once,
    usd-core's warnings about ill-formed paths captured)."""
    with captured_diagnostics():
        paths = list(map(Sdf.Path, texts))
    return [path if path.IsAbsolutePath() and path.IsPrimPath() else None for path in paths]


def _compose(root: Sdf.Layer, population: Usd.StagePopulationMask | None) -> Usd.Stage:
    """A stage on ``root`` (masked to ``population`` if given), editing ``root``."""
    with captured_diagnostics():
        if population is None:
            stage = Usd.Stage.Open(root, Usd.Stage.LoadAll)
        else:
            stage = Usd.Stage.OpenMasked(root, population, Usd.Stage.LoadAll)
    stage.SetEditTarget(Usd.EditTarget(root))
    return stage


def _work_suffix(mode: EditMode, source: Path, destination: Path) -> str | None:
    """The extension of a work file for this edit (``.usda`` or ``.usdc``, the input's
    encoding), or None when the edit needs the in-memory copy: an overlay, a package, a
    change of encoding, or an input whose name does not say how it is encoded."""
    if mode is EditMode.OVERLAY:
        return None
    with open(source, "rb") as f:
        magic = f.read(8)
    encoding = ".usda" if magic.startswith(b"#usda") else ".usdc" if magic == b"PXR-USDC" else None
    keeps = {source.suffix.lower(), destination.suffix.lower()} <= {".usd", encoding}
    return encoding if encoding and keeps else None


def _open_work_file(source: Path, destination: Path, suffix: str,
                    population: Usd.StagePopulationMask | None) -> tuple[Path, Usd.Stage]:
    """Copy ``source`` to a new hidden file beside ``destination`` and open a stage on
    it, its relative asset paths re-anchored to resolve from there as from ``source``.
    Nothing is left behind when this fails."""
    try:
        fd, name = tempfile.mkstemp(dir=destination.parent, prefix=f".{destination.stem}.", suffix=suffix)
    except OSError as exc:
        raise OutputError(f"{destination}: cannot write ({exc.strerror or exc})") from None
    os.close(fd)
    work = Path(name)
    try:
        try:
            shutil.copyfile(source, work)
        except OSError as exc:
            if exc.filename == str(source):
                raise InputError(f"{source}: cannot read ({exc.strerror or exc})") from None
            raise OutputError(f"{destination}: cannot write ({exc.strerror or exc})") from None
        with captured_diagnostics():
            try:
                layer = Sdf.Layer.FindOrOpen(str(work))
            except Tf.ErrorException:
                layer = None
        if not layer:
            open_stage(str(source), mask=Usd.StagePopulationMask())  # raises the input's own error
            raise InputError(f"{source}: usd-core cannot read a copy of it")
        if destination.parent != source.parent:
            anchor = Sdf.Layer.New(layer.GetFileFormat(), str(source.parent / f".{source.name}.{uuid.uuid4().hex[:12]}{suffix}"))
            _reanchor(layer, anchor, destination.parent)
        return work, _compose(layer, population)
    except BaseException:
        _remove(work)
        raise


def _remove(path: Path) -> None:
    path.unlink(missing_ok=True)


def _overlay_layer(input_layer: Sdf.Layer, suffix: str) -> Sdf.Layer:
    """An anonymous layer that sublayers ``input_layer`` and repeats its stage metadata."""
    overlay = Sdf.Layer.CreateAnonymous(suffix)
    source, target = input_layer.pseudoRoot, overlay.pseudoRoot
    for key in _STAGE_METADATA:
        if source.HasInfo(key):
            target.SetInfo(key, source.GetInfo(key))
    overlay.documentation = f"usd-xform edits over {os.path.basename(input_layer.realPath)}"
    overlay.subLayerPaths = [input_layer.identifier]
    return overlay


def _editable_copy(input_layer: Sdf.Layer, source: Path) -> Sdf.Layer:
    """An unsaved copy of the input's root layer, identified as a file beside the input
    (so relative asset paths resolve as from the input; nothing is written there).

    A package's root layer becomes a crate layer whose paths into the package are
    package-relative (``./asset.usdz[geo.usdc]``)."""
    package = _is_package(input_layer)
    suffix = ".usdc" if package else source.suffix
    file_format = Sdf.FileFormat.FindByExtension(suffix[1:]) if package else input_layer.GetFileFormat()
    identifier = source.parent / f".{source.name}.edit-{uuid.uuid4().hex[:12]}{suffix}"
    layer = Sdf.Layer.New(file_format, str(identifier))
    layer.TransferContent(input_layer)
    if package:
        _reanchor(layer, input_layer, source.parent)
    return layer


def _is_package(layer: Sdf.Layer) -> bool:
    return layer.GetFileFormat().IsPackage()


def _is_text(path: Path) -> bool:
    with open(path, "rb") as f:
        return f.read(5) == b"#usda"


def _relative_path(target: str, directory: Path) -> str:
    """``target`` (absolute) relative to ``directory``, anchored (``./`` or ``../``)."""
    rel = os.path.relpath(target, directory).replace(os.sep, "/")
    return rel if rel.startswith("../") else "./" + rel


def _reanchor(layer: Sdf.Layer, source: Sdf.Layer, directory: Path) -> None:
    """Rewrite the relative asset paths of ``layer`` (a copy of ``source``) so that
    they resolve from ``directory`` to the assets they resolved to from ``source``."""

    def remap(path: str) -> str:
        if not path:
            return path
        anchored = Sdf.ComputeAssetPathRelativeToLayer(source, path)
        if anchored == path or not os.path.isabs(Ar.SplitPackageRelativePathOuter(anchored)[0]):
            return path  # absolute already, a URI, or a search path not found beside the layer
        outer, inner = Ar.SplitPackageRelativePathOuter(anchored)
        rel = _relative_path(outer, directory)
        return Ar.JoinPackageRelativePath(rel, inner) if inner else rel

    UsdUtils.ModifyAssetPaths(layer, remap)


def _unanchor_package(layer: Sdf.Layer, source: Sdf.Layer, package: Path) -> None:
    """Turn the paths of ``layer`` (a copy of ``source``) that point into ``package``
    back into paths relative to the package root, for its new root layer."""

    def remap(path: str) -> str:
        if not path:
            return path
        outer, inner = Ar.SplitPackageRelativePathOuter(Sdf.ComputeAssetPathRelativeToLayer(source, path))
        return inner if inner and os.path.abspath(outer) == str(package) else path

    UsdUtils.ModifyAssetPaths(layer, remap)


def _export(layer: Sdf.Layer, path: Path, encoding: str | None) -> None:
    args = {"format": encoding} if encoding else {}
    if not layer.Export(str(path), args=args):
        raise OSError(0, f"exporting the layer to {path.name} failed")


# -- packages ---------------------------------------------------------------------------


def _repackage_members(package: Path, work: Path) -> str:
    """Extract every file of ``package`` but its root layer into ``work``; return the
    root layer's name in the package (the package's first file)."""
    zf = Sdf.ZipFile.Open(str(package))
    names = list(zf.GetFileNames())
    for name in names[1:]:
        target = work / name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(bytes(zf.GetFile(name)))
    return names[0]


def _write_package(work: Path, root_name: str, dest: Path) -> None:
    """Package the files under ``work`` as ``dest``, ``root_name`` first."""
    members = [root_name] + sorted(
        p.relative_to(work).as_posix() for p in work.rglob("*")
        if p.is_file() and p.relative_to(work).as_posix() != root_name)

    def write(tmp: Path) -> None:
        writer = Sdf.ZipFileWriter.CreateNew(str(tmp))
        for name in members:
            writer.AddFile(str(work / name), name)
        if not writer.Save():
            raise OSError(0, "writing the usdz package failed")

    atomic_write(dest, write)


# -- atomic writes ----------------------------------------------------------------------


def atomic_write(dest: Path, write) -> None:
    """Call ``write(tmp)`` on a temporary path beside ``dest`` (same extension), then
    move it over ``dest``.  The temporary file is removed when anything fails."""
    fd, tmp_name = tempfile.mkstemp(dir=dest.parent, prefix=f".{dest.stem}.", suffix=dest.suffix)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        os.chmod(tmp, _file_mode(dest))
        os.replace(tmp, dest)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text_file(dest: Path, text: str, option: str) -> None:
    """Write ``text`` to ``dest`` with :func:`atomic_write`; an :class:`OutputError`
    naming ``option`` (``--report FILE``) when its directory is missing or it cannot be written."""
    if not dest.parent.is_dir():
        raise OutputError(f"{option}: directory {dest.parent} does not exist")
    try:
        atomic_write(dest, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    except OSError as exc:
        raise OutputError(f"{option}: cannot write: {exc.strerror or exc}") from None


def _file_mode(dest: Path) -> int:
    """Permissions for ``dest``: those of the file it replaces, else 0o666 less the umask."""
    try:
        return dest.stat().st_mode & 0o7777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask
