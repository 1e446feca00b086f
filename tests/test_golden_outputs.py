"""Outputs and reports byte for byte: the check's text, JSON and SARIF reports of the
corpus and of generated stages, and what ``mirror -o`` and ``rewrite --overlay``/``-o``
write, as real subprocesses of the CLI, against the SHA-256 digests in
``tests/golden_outputs.json`` (recorded from the code before the speed work on the
start-up, the report writers, the edits and the reads, which must not change a byte).

Paths are made location-free before hashing (the corpus folder becomes ``<CORPUS>``,
the test's own folder ``<TMP>``, also as ``file://`` URIs), so the digests hold in any
clone.  A deliberate change of an output records new digests with
``USD_XFORM_GOLDEN_UPDATE=1 pytest tests/test_golden_outputs.py`` (and says why in its
commit).
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import CORPUS, corpus_files
from tests.check.cases import CASES, HEADER

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))
from bench_mirror import build_skeleton  # noqa: E402
from bench_read import build as build_nested  # noqa: E402
from bench_scale import build as build_rig  # noqa: E402

GOLDEN = Path(__file__).with_name("golden_outputs.json")
UPDATE = os.environ.get("USD_XFORM_GOLDEN_UPDATE") == "1"
FORMATS = ("text", "json", "sarif")


def _cli(*args, cwd: Path) -> subprocess.CompletedProcess:
    done = subprocess.run([sys.executable, "-m", "usd_xform", *map(str, args)], capture_output=True, cwd=cwd,
                          timeout=300)
    assert done.returncode in (0, 1), done.stderr.decode()[-2000:]
    return done


def _located(data: bytes, tmp: Path) -> bytes:
    """``data`` with the corpus, test and checkout folders (paths and file URIs) as
    placeholders (the generated cases name files of the checkout, such as a MaterialX look)."""
    for folder, name in ((CORPUS.resolve(), b"<CORPUS>"), (tmp.resolve(), b"<TMP>"), (REPO, b"<REPO>")):
        data = data.replace(folder.as_uri().encode(), b"file://" + name).replace(str(folder).encode(), name)
    return data


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@pytest.fixture(scope="module")
def stages(tmp_path_factory) -> dict:
    """The generated inputs: every rule's bad stage, the flood and few stages of
    ``bench_read.py``, a mirror rig (``bench_scale.py``), a skeleton with animation
    (``bench_mirror.py``) and a targets file (every 10th Xformable of the flood stage)."""
    tmp = tmp_path_factory.mktemp("golden")
    cases = []
    for case in CASES:
        path = tmp / f"{case.slug}.usda"
        path.write_text(HEADER + case.bad)
        cases.append(path)
    build_nested(str(tmp / "flood.usdc"), 3000)
    build_nested(str(tmp / "few.usdc"), 3000, uniform=True)
    build_rig(str(tmp / "rig2000.usdc"), 2000)
    build_skeleton(str(tmp / "skel.usda"), 200, 6)
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(tmp / "flood.usdc"))
    paths = [str(p.GetPath()) for p in stage.Traverse() if p.IsA(UsdGeom.Xformable)][1::10]
    targets = [{"prim": p, "world": [[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 1, 0], [i * 0.5, 2.0, -1.0, 1]]}
               for i, p in enumerate(paths)]
    (tmp / "targets.json").write_text(json.dumps({"targets": targets}))
    return {"tmp": tmp, "cases": cases}


def _outputs(stages: dict) -> dict[str, bytes]:
    """Every output under its name, paths made location-free."""
    tmp, out = stages["tmp"], {}
    generated = [*stages["cases"], tmp / "flood.usdc", tmp / "few.usdc"]
    for fmt in FORMATS:
        out[f"check-generated.{fmt}"] = _cli("check", *generated, "--format", fmt, "--select", "ALL", cwd=tmp).stdout
        out[f"check-corpus.{fmt}"] = _cli("check", *corpus_files(), "--format", fmt, cwd=tmp).stdout
    out["check-flood-default.json"] = _cli("check", tmp / "flood.usdc", "--format", "json", cwd=tmp).stdout
    for name, source in (("rig", tmp / "rig2000.usdc"), ("skel", tmp / "skel.usda")):
        written = tmp / f"{name}.mirrored.usda"
        out[f"mirror-{name}.json"] = _cli("mirror", source, "-o", written, "--plane", "yz", "--mode", "behavior",
                                          "--format", "json", cwd=tmp).stdout
        out[f"mirror-{name}.usda"] = written.read_bytes()
    for mode, written in (("--overlay", tmp / "flood.overlay.usda"), ("-o", tmp / "flood.rewritten.usda")):
        out[f"rewrite-{mode.lstrip('-')}.json"] = _cli("rewrite", tmp / "flood.usdc", "--targets", tmp / "targets.json",
                                                      mode, written, "--format", "json", cwd=tmp).stdout
        out[f"rewrite-{mode.lstrip('-')}.usda"] = written.read_bytes()
    return {name: _located(data, tmp) for name, data in out.items()}


def test_outputs_are_byte_identical_to_the_golden_digests(stages):
    if not CORPUS.is_dir():
        pytest.skip(f"corpus folder {CORPUS} is absent")
    outputs = _outputs(stages)
    assert all(outputs.values()), [name for name, data in outputs.items() if not data]
    digests = {name: _digest(data) for name, data in outputs.items()}
    if UPDATE:
        GOLDEN.write_text(json.dumps(digests, indent=1, sort_keys=True) + "\n")
    golden = json.loads(GOLDEN.read_text())
    changed = sorted(name for name in golden.keys() | digests.keys() if golden.get(name) != digests.get(name))
    assert not changed, f"outputs differ from the golden digests: {changed}"


def test_outputs_are_reproducible_and_location_free(stages, tmp_path):
    """The digests can catch a change only if two runs agree: the same rule stage checked
    from two folders gives the same bytes once located."""
    case = stages["cases"][0]
    copy = tmp_path / case.name
    copy.write_bytes(case.read_bytes())
    first = _located(_cli("check", case, "--format", "sarif", "--select", "ALL", cwd=stages["tmp"]).stdout, stages["tmp"])
    second = _located(_cli("check", copy, "--format", "sarif", "--select", "ALL", cwd=tmp_path).stdout, tmp_path)
    assert first == second
    assert b"<TMP>" in first
