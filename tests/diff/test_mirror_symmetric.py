"""Mirroring a rig that is already symmetric moves nothing: ``usd-xform mirror`` then
``usd-xform diff`` of the input and the mirrored file (an Xform rig and a UsdSkel rig)."""

from __future__ import annotations

import json
import subprocess
import sys

from pxr import Gf, Usd, UsdGeom, UsdSkel, Vt

from usd_xform.diff import DiffOptions, diff_files
from usd_xform.mirror import MirrorOptions, mirror_file

LEGS = {"Hips": (0, 1, 0), "Hips/Spine": (0, 0.5, 0), "Hips/LeftLeg": (0.2, -0.1, 0), "Hips/RightLeg": (-0.2, -0.1, 0),
        "Hips/LeftLeg/LeftFoot": (0.05, -0.8, 0.1), "Hips/RightLeg/RightFoot": (-0.05, -0.8, 0.1)}
TURN = {"Hips/LeftLeg": 12.0, "Hips/RightLeg": -12.0}  # about Z: mirror images under the YZ plane


def write_rigs(path: str) -> str:
    stage = Usd.Stage.CreateNew(path)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.Xform.Define(stage, "/World")
    for name, t in LEGS.items():
        xf = UsdGeom.Xform.Define(stage, f"/World/Body/{name}")
        xf.AddTranslateOp().Set(Gf.Vec3d(*t))
        xf.AddRotateXYZOp().Set(Gf.Vec3f(0, 0, TURN.get(name, 0.0)))
    root = UsdSkel.Root.Define(stage, "/World/Rig")
    skel = UsdSkel.Skeleton.Define(stage, "/World/Rig/Skel")
    skel.CreateJointsAttr(list(LEGS))
    rest = [Gf.Matrix4d(Gf.Rotation(Gf.Vec3d(0, 0, 1), TURN.get(n, 0.0)), Gf.Vec3d(*t)) for n, t in LEGS.items()]
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray(rest))
    spaces = {}
    for name, local in zip(LEGS, rest):
        parent = name.rpartition("/")[0]
        spaces[name] = local * spaces[parent] if parent else local
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray([spaces[n] for n in LEGS]))
    assert root
    stage.GetRootLayer().Save()
    return path


def test_mirroring_a_symmetric_rig_then_diffing_moves_nothing(tmp_path):
    source = write_rigs(str(tmp_path / "rig.usda"))
    for options, name in ((MirrorOptions(root="/World/Body", plane="yz"), "body"),
                          (MirrorOptions(skeleton="/World/Rig/Skel", plane="yz"), "skel")):
        mirrored = str(tmp_path / f"rig.{name}.usda")
        report = mirror_file(source, options, output=mirrored)
        assert report.rigs and all(len(rig.pairs) == 2 for rig in report.rigs), (name, report.skipped)
        diff = diff_files(source, mirrored, DiffOptions(), isolated=False)
        assert diff.changes == [], (name, diff.changes[:2])
    result = subprocess.run([sys.executable, "-m", "usd_xform", "diff", source, str(tmp_path / "rig.body.usda"),
                             "--format", "json"], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["compared"]["joints"] == len(LEGS)
