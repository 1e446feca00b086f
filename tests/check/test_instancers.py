"""PointInstancer checks: every array type and precision, against usd-core's
ComputeInstanceTransformsAtTime, on usda and usdc stages written by usd-core."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom

from usd_xform.check import CheckOptions, check_file
from usd_xform.check import instances
from usd_xform.read import open_stage, read_instancers, read_stage

from .instancer_stages import oracle, unit_quaternions, write_instancer

FORMATS = pytest.mark.parametrize("suffix", [".usda", ".usdc"])
SHEAR_TOL_HALF = 0.4476  # degrees, docs/rules.md
IDENTITY = (1.0, 0.0, 0.0, 0.0)


def _check(path, **options):
    report = check_file(path, CheckOptions(ignore=["asymmetric-pair"], **options))
    assert report.error is None
    return report


def _by_rule(report, rule):
    return [(f.time, f.attr, f.instance) for f in report.findings if f.rule == rule]


def _bad_instancer(n: int, orient: str) -> dict:
    """``n`` instances, unit orientations, with problems planted at known indices."""
    q = unit_quaternions(n, seed=3)
    q[1] = (0.0, 2.0, 0.0, 0.0)        # non-unit: usd-core gives diag(1, -7, -7)
    q[2] = 0.0                          # the zero quaternion
    q[3] = q[3] * 1.01                  # 1% off
    scales = np.ones((n, 3))
    scales[4] = (1.0, 0.0, 1.0)         # singular
    scales[5] = (-1.0, 1.0, 1.0)        # reflection
    scales[6] = (-1.0, -1.0, 1.0)       # two negatives: a rotation, not a reflection
    positions = np.arange(n * 3, dtype=np.float64).reshape(n, 3)
    positions[7, 1] = np.nan
    scales[8, 2] = np.inf
    return {"positions": positions, orient: q, "scales": scales, "protoIndices": np.zeros(n)}


@FORMATS
@pytest.mark.parametrize("orient, precision", [("orientations", "half"), ("orientationsf", "float")])
def test_every_array_and_precision(tmp_path, suffix, orient, precision):
    path = write_instancer(tmp_path / f"inst{suffix}", _bad_instancer(50, orient))
    report = _check(path)
    assert _by_rule(report, "non-unit-quaternion") == [(None, orient, 1), (None, orient, 2), (None, orient, 3)]
    assert _by_rule(report, "singular") == [(None, "scales", 4)]
    assert _by_rule(report, "negative-determinant") == [(None, "scales", 5)]
    assert _by_rule(report, "non-finite") == [(None, "positions", 7), (None, "scales", 8)]
    finding = next(f for f in report.findings if f.rule == "non-unit-quaternion")
    assert finding.prim == "/World/Inst" and finding.data["precision"] == precision
    assert finding.data["value"] == pytest.approx(2.0, rel=1e-3)
    assert finding.layer == str(path)
    assert report.checked.instances == 50
    stage = Usd.Stage.Open(str(path))
    found = oracle(stage, "/World/Inst", None, 1e-9, 1e-3)
    assert found["singular"] == {4} and found["reflection"] == {5}


def test_orientationsf_takes_precedence_as_in_usd_core(tmp_path):
    q = np.tile(IDENTITY, (3, 1))
    bad = q.copy()
    bad[0] = (0.0, 2.0, 0.0, 0.0)
    path = write_instancer(tmp_path / "both.usda", {"positions": np.zeros((3, 3)), "orientations": bad,
                                                   "orientationsf": q, "protoIndices": np.zeros(3)})
    assert _by_rule(_check(path), "non-unit-quaternion") == []  # usd-core ignores `orientations`
    stage = Usd.Stage.Open(str(path))
    matrices = UsdGeom.PointInstancer(stage.GetPrimAtPath("/World/Inst")).ComputeInstanceTransformsAtTime(
        Usd.TimeCode.Default(), Usd.TimeCode.Default(), UsdGeom.PointInstancer.ExcludeProtoXform)
    assert np.allclose(np.asarray(matrices)[0], np.eye(4))
    (inst,) = read_instancers(stage, [stage.GetPrimAtPath("/World/Inst")])
    assert inst.orientation_attr == "orientationsf"


@FORMATS
def test_half_rounded_unit_quaternions_stay_quiet(tmp_path, suffix):
    """Normalized then rounded to half, as exporters write them: no finding, not even
    under a uniformly scaled, rotated instancer; yet half of them miss 1e-4."""
    n = 5000
    q = unit_quaternions(n, seed=7)
    rounded = q.astype(np.float16).astype(np.float64)
    assert (np.abs(np.linalg.norm(rounded, axis=1) - 1) > 1e-4).mean() > 0.4

    def ops(inst):
        inst.AddRotateXYZOp().Set(Gf.Vec3f(10, 20, 30))
        inst.AddScaleOp().Set(Gf.Vec3f(2, 2, 2))

    path = write_instancer(tmp_path / f"half{suffix}", {
        "positions": np.zeros((n, 3)), "orientations": q, "scales": np.full((n, 3), 0.5),
        "protoIndices": np.zeros(n)}, instancer_ops=ops, parent_scale=(3, 3, 3))
    assert _check(path).findings == []
    # usd-core's matrices of those quaternions are sheared beyond the double tolerance
    stage = Usd.Stage.Open(str(path))
    assert oracle(stage, "/World/Inst", None, 1e-9, 1e-3)["sheared-world"] == set()


@pytest.mark.parametrize("orient", ["orientations", "orientationsf"])
@pytest.mark.parametrize("factor", [0.99, 1.01, 0.0])
def test_real_quaternion_errors_are_always_found(tmp_path, orient, factor):
    n = 5000
    q = unit_quaternions(n, seed=11) * factor
    path = write_instancer(tmp_path / "off.usdc", {"positions": np.zeros((n, 3)), orient: q,
                                                  "protoIndices": np.zeros(n)})
    found = _by_rule(_check(path, max_instance_findings=None), "non-unit-quaternion")
    assert [i for _, _, i in found] == list(range(n))


def test_half_orient_ops_stay_quiet(write_usda):
    """xformOp:orient in half precision, rounded from unit: no XF006 and, as usd-core
    normalizes orient ops, no shear."""
    q = unit_quaternions(200, seed=5).astype(np.float16)
    body = "".join(
        f'def Xform "P{i}"\n{{\n    quath xformOp:orient = ({w}, {x}, {y}, {z})\n'
        f'    uniform token[] xformOpOrder = ["xformOp:orient"]\n}}\n'
        for i, (w, x, y, z) in enumerate(q.tolist()))
    body += 'def Xform "Off"\n{\n    quath xformOp:orient = (1.01, 0, 0, 0)\n    uniform token[] xformOpOrder = ["xformOp:orient"]\n}\n'
    report = _check(write_usda("orient.usda", body))
    found = [(f.rule, f.prim) for f in report.findings if f.rule != "xform-common-api-incompatible"]
    assert found == [("non-unit-quaternion", "/Off")]


@FORMATS
def test_findings_agree_with_usd_core(tmp_path, suffix):
    """Random instances (non-unit orientations, zero and negative scales) under a
    non-uniformly scaled parent, at the default value and two samples."""
    rng = np.random.default_rng(2)
    n = 400

    def arrays(seed):
        q = unit_quaternions(n, seed)
        q[rng.random(n) < 0.1] *= 1.5
        q[rng.random(n) < 0.05] = IDENTITY
        s = rng.uniform(0.5, 2.0, (n, 3)) * rng.choice([-1.0, 1.0], (n, 3), p=[0.2, 0.8])
        s[rng.random(n) < 0.05, 1] = 0.0
        return {"orientationsf": q, "scales": s}

    path = write_instancer(tmp_path / f"random{suffix}",
                           {"positions": rng.normal(size=(n, 3)), "protoIndices": np.zeros(n), **arrays(1)},
                           samples={1.0: arrays(2), 2.0: arrays(3)}, parent_scale=(1, 2.5, 1))
    report = _check(path, max_instance_findings=None)
    stage = Usd.Stage.Open(str(path))
    first_sheared: dict[int, float | None] = {}
    for time in (None, 1.0, 2.0):
        expected = oracle(stage, "/World/Inst", time, 1e-9, 1e-3)
        assert expected["singular"] and expected["reflection"] and expected["sheared-world"]
        for rule, kind in (("singular", "singular"), ("negative-determinant", "reflection")):
            assert {i for t, _, i in _by_rule(report, rule) if t == time} == expected[kind], (rule, time)
        for i in expected["sheared-world"]:
            first_sheared.setdefault(i, time)
    assert {i: t for t, _, i in _by_rule(report, "sheared-world")} == first_sheared
    sheared = next(f for f in report.findings if f.rule == "sheared-world")
    assert sheared.data["ancestor"] == "/World" and sheared.attr == "orientationsf"


def test_animated_instancer_reports_at_the_right_times(tmp_path):
    n = 10
    good = {"positions": np.zeros((n, 3)), "scales": np.ones((n, 3))}
    nan = np.zeros((n, 3))
    nan[3, 0] = np.nan
    zero = np.ones((n, 3))
    zero[6] = 0.0
    path = write_instancer(tmp_path / "anim.usdc", {"protoIndices": np.zeros(n), **good},
                           samples={1.0: good, 2.0: {"positions": nan}, 3.0: {"scales": zero}, 4.0: good})
    report = _check(path)
    assert _by_rule(report, "non-finite") == [(2.0, "positions", 3)]
    assert _by_rule(report, "singular") == [(3.0, "scales", 6)]
    assert report.checked.time_samples == 4
    assert _by_rule(_check(path, time=3.0), "singular") == [(3.0, "scales", 6)]
    assert _by_rule(_check(path, time=3.5), "singular") == []  # interpolated half way to (1, 1, 1)


def test_mismatched_lengths(tmp_path):
    n = 4
    path = write_instancer(tmp_path / "short.usda", {
        "positions": np.zeros((n, 3)), "scales": np.ones((n, 3)), "protoIndices": np.zeros(n)},
        samples={5.0: {"scales": np.ones((n - 1, 3))}, 6.0: {"scales": np.ones((n - 1, 3))},
                 7.0: {"scales": np.ones((n, 3))}})
    report = _check(path)
    (f,) = [f for f in report.findings if f.rule == "instancer-array-mismatch"]
    assert (f.prim, f.time, f.attr, f.code) == ("/World/Inst", 5.0, "scales", "XF017")
    assert "at time 5" in f.message and "protoIndices has 4" in f.message and "scales has 3" in f.message
    assert f.data["lengths"] == {"protoIndices": 4, "positions": 4, "scales": 3}
    assert f.data["times"] == [5.0, 6.0]
    # where the lengths agree usd-core is the oracle, and agrees that nothing is wrong
    stage = Usd.Stage.Open(str(path))
    assert oracle(stage, "/World/Inst", 7.0, 1e-9, 1e-3) == {"singular": set(), "reflection": set(), "sheared-world": set()}


def test_positions_missing_is_a_mismatch(tmp_path):
    path = write_instancer(tmp_path / "nopos.usda", {"protoIndices": np.zeros(3), "positions": np.zeros((2, 3))})
    (f,) = [f for f in _check(path).findings if f.rule == "instancer-array-mismatch"]
    assert (f.time, f.attr, f.data["expected"]) == (None, "positions", 3)


def test_proto_indices_and_missing_prototype(tmp_path):
    path = write_instancer(tmp_path / "protos.usdc", {"positions": np.zeros((5, 3)),
                                                     "protoIndices": np.array([0, 1, 2, -1, 1])},
                           prototypes=("/World/Inst/Proto", "/World/Inst/Gone"))
    report = _check(path)
    found = [(f.attr, f.instance, f.data.get("value"), f.data.get("target")) for f in report.findings
             if f.rule == "instancer-proto-index"]
    assert found == [("protoIndices", 2, 2, None), ("protoIndices", 3, -1, None),
                     ("prototypes", None, None, "/World/Inst/Gone")]


def test_cap_counts_what_it_leaves_out(tmp_path):
    n = 1000
    path = write_instancer(tmp_path / "many.usdc", {"positions": np.zeros((n, 3)), "scales": np.zeros((n, 3)),
                                                   "protoIndices": np.zeros(n)})
    report = _check(path, max_instance_findings=10)
    singular = [f for f in report.findings if f.rule == "singular"]
    assert [f.instance for f in singular] == [*range(10), None]
    assert singular[-1].data == {"left_out": 990, "total": 1000, "limit": 10, "first_left_out": 10}
    assert "990 more instances" in singular[-1].message
    assert len([f for f in _check(path, max_instance_findings=None).findings if f.rule == "singular"]) == n


def test_million_instances(tmp_path, monkeypatch):
    """A 1M-instance usdc instancer, checked in several chunks, with planted problems."""
    n = 1_000_000
    chunk = 300_000
    monkeypatch.setattr(instances, "CHUNK", chunk)
    q = np.tile(np.array(IDENTITY), (n, 1))
    q[999_999] = 0.0
    scales = np.ones((n, 3), dtype=np.float32)
    scales[chunk + 5] = (1, -1, 1)
    positions = np.zeros((n, 3), dtype=np.float32)
    positions[12, 2] = np.inf
    path = write_instancer(tmp_path / "million.usdc", {"positions": positions, "orientations": q, "scales": scales,
                                                      "protoIndices": np.zeros(n)})
    report = _check(path)
    assert [(f.rule, f.instance) for f in report.findings] == [
        ("negative-determinant", chunk + 5), ("non-finite", 12), ("non-unit-quaternion", 999_999)]
    assert report.checked.instances == n


def test_instancer_is_read_in_the_one_traversal(tmp_path):
    path = write_instancer(tmp_path / "t.usda", {"positions": np.zeros((2, 3)), "protoIndices": np.zeros(2)})
    xforms = read_stage(open_stage(str(path)))
    assert [p.GetPath().pathString for p in xforms.instancer_prims] == ["/World/Inst"]


def test_cli_reports_instance_findings_in_text_and_json(tmp_path):
    n = 300
    scales = np.ones((n, 3))
    scales[[5, 7, *range(100, 300)]] = 0.0
    path = write_instancer(tmp_path / "cli.usdc", {"positions": np.zeros((n, 3)), "scales": scales,
                                                  "protoIndices": np.zeros(n)})

    def run(*args):
        return subprocess.run([sys.executable, "-m", "usd_xform", "check", str(path), "--select", "singular", *args],
                              capture_output=True, text=True, timeout=120)

    text = run("--max-instance-findings", "3")
    assert text.returncode == 1, text.stderr
    lines = text.stdout.splitlines()
    assert lines[0] == (f"{path}: /World/Inst (instance 5): XF004 singular: instance transform is singular "
                        "(determinant 0): a zero scale")
    assert lines[3].startswith(f"{path}: /World/Inst: XF004 singular: ... and 199 more instances of scales")
    assert "  checked 3 prims, 0 joints, 300 instances, 0 time samples" in lines
    data = json.loads(run("--format", "json").stdout)
    assert [f["instance"] for f in data["findings"]] == [5, 7, *range(100, 198), None]
    assert data["findings"][0]["attr"] == "scales" and data["findings"][0]["prim"] == "/World/Inst"
    assert data["summary"]["checked"] == {"prims": 3, "joints": 0, "instances": 300, "time_samples": 0}
    assert len(json.loads(run("--format", "json", "--max-instance-findings", "0").stdout)["findings"]) == 202
    bad = run("--max-instance-findings", "-1")
    assert bad.returncode == 2 and "--max-instance-findings must be >= 0" in bad.stderr
