"""EditSession on crate files: an edited output (or in-place edit) is as compact as a fresh
export of the edited layer, however many times a file is edited, and a save that fails
half-way leaves nothing behind."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

from usd_xform.edits import EditSession

PRIMS, WEIGHTS = 40, 4000


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _array_scene(path: Path) -> Path:
    """A crate of Xforms, each with a translate and an array of ``WEIGHTS`` floats (the
    arrays weigh most of the file, as joint animation or points do)."""
    stage = Usd.Stage.CreateNew(str(path))
    for i in range(PRIMS):
        xf = UsdGeom.Xform.Define(stage, f"/World/P{i}")
        xf.AddTranslateOp().Set(Gf.Vec3d(i, 0, 0))
        xf.GetPrim().CreateAttribute("weights", Sdf.ValueTypeNames.FloatArray).Set(
            Vt.FloatArray.FromNumpy(np.linspace(0.0, 1.0, WEIGHTS, dtype=np.float32) + i))
    stage.GetRootLayer().Save()
    return path


def _values(round_: int, i: int) -> tuple[Gf.Vec3d, np.ndarray]:
    return Gf.Vec3d(i, round_, 0.25), np.linspace(0.0, 1.0, WEIGHTS, dtype=np.float32) * (round_ + 2) - i


def _edit_all(stage: Usd.Stage, round_: int) -> None:
    """Replace every prim's translate and array (every value of the file changes)."""
    for i in range(PRIMS):
        prim = stage.GetPrimAtPath(f"/World/P{i}")
        translate, weights = _values(round_, i)
        UsdGeom.Xformable(prim).GetOrderedXformOps()[0].Set(translate)
        prim.GetAttribute("weights").Set(Vt.FloatArray.FromNumpy(weights))


def _assert_holds(path: Path, round_: int) -> None:
    """usd-core reads back exactly the values of edit ``round_``."""
    stage = Usd.Stage.Open(str(path))
    for i in range(PRIMS):
        prim = stage.GetPrimAtPath(f"/World/P{i}")
        translate, weights = _values(round_, i)
        assert UsdGeom.Xformable(prim).GetOrderedXformOps()[0].Get() == translate
        assert np.array_equal(np.asarray(prim.GetAttribute("weights").Get()), weights)


def _fresh_export_size(path: Path, round_: int, tmp: Path) -> int:
    """The size of a fresh export of ``path``'s layer with edit ``round_`` made in memory."""
    reference = Usd.Stage.Open(Sdf.Layer.OpenAsAnonymous(str(path)))
    _edit_all(reference, round_)
    reference.GetRootLayer().Export(str(tmp))
    size = tmp.stat().st_size
    tmp.unlink()
    return size


@pytest.mark.parametrize("out_name", ["o.usdc", "o.usd"])
def test_successive_outputs_of_a_crate_stay_as_compact_as_a_fresh_export(tmp_path, out_name):
    src = _array_scene(tmp_path / "s.usdc")
    digest, size = _digest(src), src.stat().st_size
    current = src
    for round_ in range(3):  # each edit reads the previous output
        out = tmp_path / f"r{round_}" / out_name
        out.parent.mkdir()
        fresh = _fresh_export_size(current, round_, tmp_path / "fresh.usdc")
        with EditSession.open(current, "output", out) as session:
            _edit_all(session.stage, round_)
            session.save()
        assert out.read_bytes()[:8] == b"PXR-USDC"
        assert out.stat().st_size <= 1.01 * fresh, f"round {round_}: {out.stat().st_size} bytes, a fresh export {fresh}"
        assert out.stat().st_size < 1.1 * size, f"round {round_}: the output grew"
        _assert_holds(out, round_)
        assert sorted(p.name for p in out.parent.iterdir()) == [out_name], "no work file left"
        current = out
    assert _digest(src) == digest, "the input is never written"


def test_successive_in_place_edits_of_a_crate_do_not_grow_it(tmp_path):
    src = _array_scene(tmp_path / "s.usdc")
    size = src.stat().st_size
    os.chmod(src, 0o640)
    for round_ in range(3):
        with EditSession.open(src, "in_place") as session:
            _edit_all(session.stage, round_)
            session.save()
        assert src.stat().st_size < 1.1 * size, f"round {round_}: {src.stat().st_size} bytes from {size}"
        _assert_holds(src, round_)
        assert sorted(p.name for p in tmp_path.iterdir()) == ["s.usdc"]
        assert src.stat().st_mode & 0o777 == 0o640, "the file keeps its permissions"


def test_an_unedited_crate_output_is_the_input_byte_for_byte(tmp_path):
    src = _array_scene(tmp_path / "s.usdc")
    with EditSession.open(src, "output", tmp_path / "o.usdc") as session:
        session.save()
    assert _digest(tmp_path / "o.usdc") == _digest(src)


def test_a_crate_save_failing_half_way_leaves_the_old_output_and_no_work_file(tmp_path):
    """The process may write no file larger than the work copy (``RLIMIT_FSIZE``): the
    export of the edited layer, larger still, fails part-way through writing."""
    src = _array_scene(tmp_path / "s.usdc")
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    (out_dir / "o.usdc").write_bytes(b"the previous output")
    script = textwrap.dedent(f"""
        import resource, signal, sys
        import numpy as np
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from pxr import Vt
        from test_session_size import PRIMS
        from usd_xform.edits import EditSession
        from usd_xform.errors import OutputError
        session = EditSession.open({str(src)!r}, "output", {str(out_dir / "o.usdc")!r})
        rng = np.random.default_rng(0)
        for i in range(PRIMS):  # arrays ten times as long, of noise: the export outgrows the limit
            weights = rng.random(10 * {WEIGHTS}, dtype=np.float32)
            session.stage.GetPrimAtPath(f"/World/P{{i}}").GetAttribute("weights").Set(Vt.FloatArray.FromNumpy(weights))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, ({src.stat().st_size}, {src.stat().st_size}))
        try:
            session.save()
        except OutputError as exc:
            print(exc)
            sys.exit(3)
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert "o.usdc: cannot write" in proc.stdout
    assert sorted(p.name for p in out_dir.iterdir()) == ["o.usdc"], "no half-written output, no work file"
    assert (out_dir / "o.usdc").read_bytes() == b"the previous output"


def test_after_a_crate_output_the_stage_stays_readable_and_saves_again(tmp_path):
    src = _array_scene(tmp_path / "s.usdc")
    out = tmp_path / "o.usdc"
    session = EditSession.open(src, "output", out)
    _edit_all(session.stage, 0)
    session.save()
    first = out.read_bytes()
    out.unlink()
    np.testing.assert_array_equal(  # read from the layer whose work file is gone
        np.asarray(session.stage.GetPrimAtPath("/World/P7").GetAttribute("weights").Get()), _values(0, 7)[1])
    session.save()
    assert out.read_bytes() == first
    _assert_holds(out, 0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.usdc", "s.usdc"]
