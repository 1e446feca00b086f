"""The instancer screens: conservative (never clear what the exact float64 tests
flag), so the findings with screens are the findings without them; against
usd-core's matrices (Gf, ComputeInstanceTransformsAtTime)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pxr import Gf, Usd

from usd_xform.check import CheckOptions, check_file
from usd_xform.check import instances
from usd_xform.check.instance_screens import Screens, ShearScreen, quaternion_columns
from usd_xform.xmath import matrix_from_quaternion, quaternion_from_matrix, shear_angle

from .instancer_stages import oracle, unit_quaternions, write_instancer

HALF_TOL = (1.95e-3, 1e-9, 0.4476)  # quaternion, singular, shear (deg) tolerances of half orientations


def test_half_columns_are_exact_bit_for_bit():
    every = np.arange(65536, dtype=np.uint16).view(np.float16).reshape(-1, 4)
    columns = quaternion_columns(every, np.float32)
    expected = every.astype(np.float32).T
    finite = np.isfinite(expected)
    assert np.array_equal(columns[finite].view(np.int32), expected[finite].view(np.int32))  # zeros, subnormals, signs
    assert (np.abs(columns[~finite]) >= 65536).all()  # Inf and NaN: far outside every unit band
    assert quaternion_columns(every, np.float64).dtype == np.float64
    floats = np.random.default_rng(0).normal(size=(10, 4)).astype(np.float32)
    assert np.array_equal(quaternion_columns(floats, np.float32), floats.T)
    assert np.array_equal(quaternion_columns(floats.astype(np.float64), np.float32), floats.T.astype(np.float64))


def _exact_shear(q_xyzw: np.ndarray, world3: np.ndarray) -> np.ndarray:
    """Degrees: the shear of usd-core's world rows ``R(q) @ world3`` (float64)."""
    rotation = matrix_from_quaternion(q_xyzw[:, [3, 0, 1, 2]].astype(np.float64), normalize=False)
    return shear_angle(rotation @ world3)


def _gf_world3(rotate_xyz, scale) -> np.ndarray:
    """The 3x3 world of an instancer rotated by ``rotate_xyz`` under a parent scaled by
    ``scale``, by Gf (row vectors: the rotation first)."""
    m = Gf.Matrix4d().SetRotate(
        Gf.Rotation(Gf.Vec3d(1, 0, 0), rotate_xyz[0]) * Gf.Rotation(Gf.Vec3d(0, 1, 0), rotate_xyz[1])
        * Gf.Rotation(Gf.Vec3d(0, 0, 1), rotate_xyz[2])) * Gf.Matrix4d().SetScale(Gf.Vec3d(*scale))
    return np.array(m)[:3, :3]


WORLDS = {
    "stretched-y": np.diag([1.0, 3.0, 1.0]),
    "three-scales": np.diag([1.0, 2.0, 0.5]),
    "rotated-stretch": _gf_world3((10, 20, 30), (1, 3, 1)),
    "rotated-three": _gf_world3((35, -50, 5), (0.5, 1.5, 3.0)),
}


def _near_threshold(world3: np.ndarray, tolerance: float, n: int, seed: int) -> np.ndarray:
    """(n, 4) half quaternions ``(x, y, z, w)`` normalized then rounded, half of them
    rotations that keep the world unsheared, the rest rotated off them by small
    angles bracketing the tolerance."""
    rng = np.random.default_rng(seed)
    gram = world3 @ world3.T
    _, vectors = np.linalg.eigh(gram)
    # rows of R equal to eigenvectors of G keep H diagonal: R = V^T, then a spin about one
    base = vectors.T * np.sign(np.linalg.det(vectors.T))
    q = []
    for i in range(n):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = 0.0 if i % 2 == 0 else tolerance * rng.uniform(0.05, 3.0)
        tilt = np.array(Gf.Matrix3d().SetRotate(Gf.Rotation(Gf.Vec3d(*axis), angle)))
        q.append(quaternion_from_matrix(tilt @ base))
    q = np.array(q)[:, [1, 2, 3, 0]]
    return (q / np.linalg.norm(q, axis=1, keepdims=True)).astype(np.float16)


@pytest.mark.parametrize("world", WORLDS)
def test_shear_screen_never_misses(world):
    """Half quaternions around the tolerance, under each kind of world: every instance
    whose exact (float64) world shear exceeds the tolerance is a candidate, and the
    chunk-wide test clears only chunks where none does."""
    world3 = WORLDS[world]
    qtol, _, stol = HALF_TOL
    screen = ShearScreen.of(world3, stol, (1 + qtol) ** 2 - 1)
    assert isinstance(screen, ShearScreen) and screen.dtype == np.float32
    q = _near_threshold(world3, stol, 4000, seed=len(world))
    shear = _exact_shear(q.astype(np.float64), world3)
    exact = shear > stol
    assert exact.any() and (~exact).any()  # both sides of the tolerance are exercised
    columns = quaternion_columns(q, np.float32)
    squares = columns * columns
    n2 = squares.sum(axis=0)
    candidates = screen.candidates(columns, squares, n2)
    assert candidates[exact].all()
    assert candidates.sum() < 1.2 * exact.sum()  # and it is a useful screen
    bounds = (float(n2.min()) * (1 - 1e-6), float(n2.max()) * (1 + 1e-6))
    for chunk in np.array_split(np.random.default_rng(0).permutation(len(q)), 200):  # mostly clean chunks, some not
        chunk = np.sort(chunk[shear[chunk] < stol] if len(chunk) % 3 else chunk)
        if screen.clears(columns[:, chunk], squares[:, chunk], bounds):
            assert not exact[chunk].any()
    clean = shear < stol / 4
    if world in ("stretched-y", "rotated-stretch"):  # one stretch axis: the chunk-wide bound is tight enough
        assert screen.clears(columns[:, clean], squares[:, clean], bounds)


def test_screen_h_is_usd_cores_gram():
    """``H = R G R^T`` of the screen's closed form against Gf matrices of non-unit
    quaternions, in float64: the candidates at tolerance t are the rows Gf puts above t."""
    rng = np.random.default_rng(4)
    q = unit_quaternions(500, seed=4) * rng.uniform(0.999, 1.001, (500, 1))  # (w, x, y, z), near unit
    world3 = WORLDS["rotated-three"]
    rows = []
    for w, x, y, z in q:
        m = Gf.Matrix3d(Gf.Quatd(w, x, y, z)) * Gf.Matrix3d(*world3.ravel().tolist())
        r = [m.GetRow(k) for k in range(3)]
        rows.append(max(abs(Gf.Dot(r[a], r[b])) / (r[a].GetLength() * r[b].GetLength())
                        for a, b in ((0, 1), (0, 2), (1, 2))))
    cosines = np.array(rows)
    tolerance = float(np.degrees(np.arcsin(np.median(cosines))))
    screen = ShearScreen.of(world3, tolerance, 0.01)
    screen = dataclasses.replace(screen, threshold=np.sin(np.radians(tolerance)), dtype=np.float64)  # no margin
    columns = np.ascontiguousarray(q[:, [1, 2, 3, 0]].T)
    squares = columns * columns
    found = screen.candidates(columns, squares, squares.sum(axis=0))
    far = np.abs(cosines - np.sin(np.radians(tolerance))) > 1e-12
    assert np.array_equal(found[far], (cosines > np.sin(np.radians(tolerance)))[far])


def test_scale_screen_is_conservative():
    screens = Screens.of(*HALF_TOL, None)
    tol = HALF_TOL[1]
    rng = np.random.default_rng(1)
    s = rng.uniform(0.5, 2.0, (20000, 3)).astype(np.float32)
    s[:5000, 0] = np.float32(1e-9) * rng.uniform(0.1, 10.0, 5000).astype(np.float32)  # around the singular tolerance
    s[5000:6000, 1] *= -1
    s[6000, 2] = np.nan
    s[6001, 2] = np.inf
    clear = screens.scales_clear(s.min(axis=1), s.max(axis=1))
    s64 = s.astype(np.float64)
    det, largest = s64.prod(axis=1), np.abs(s64).max(axis=1)
    flagged = ~np.isfinite(det) | (det < 0) | (np.abs(det) <= tol * (largest * (1 + 2 * screens.band)) ** 3)
    assert not (clear & flagged).any()
    assert clear[6002:].all()
    assert screens.scales_clear(0.5, 2.0) and not screens.scales_clear(-0.5, 2.0)
    assert not screens.scales_clear(float("nan"), 2.0) and not screens.scales_clear(0.5, float("inf"))


def test_float_orientations_screen_in_float64():
    """At the float precision's tolerance float32 rounding is too coarse for the shear
    screen: it runs in float64."""
    screens = Screens.of(1e-4, 1e-9, 1e-3, WORLDS["stretched-y"])
    assert screens.dtype == np.float64 and screens.shear.dtype == np.float64
    assert Screens.of(*HALF_TOL, WORLDS["stretched-y"]).dtype == np.float32
    assert ShearScreen.of(np.diag([1.0, 0.0, 1.0]), 0.4476, 0.004) is True  # a singular world: measure all
    assert ShearScreen.of(WORLDS["stretched-y"], 90.0, 0.004) is False


def _no_screens(monkeypatch):
    """Make the screens vouch for nothing: every instance goes through the exact tests."""
    real = Screens.of

    def of(*args):
        screens = real(*args)
        return dataclasses.replace(screens, n2_band=(np.inf, -np.inf), shear=None if screens.shear is None else True,
                                   singular_tolerance=np.inf)

    monkeypatch.setattr(instances.Screens, "of", staticmethod(of))


def _mixed_arrays(n: int, orient: str, seed: int) -> dict:
    """Random instances: most clean (yaw about the stretch axis, positive scales), some
    tilted, non-unit, zero, negative, NaN, with protoIndices out of range."""
    rng = np.random.default_rng(seed)
    yaw = rng.uniform(0, 2 * np.pi, n)
    q = np.zeros((n, 4))
    q[:, 0], q[:, 2] = np.cos(yaw / 2), np.sin(yaw / 2)  # (w, x, y, z) about Y
    tilted = rng.random(n) < 0.05
    q[tilted] = unit_quaternions(int(tilted.sum()), seed)
    q[rng.random(n) < 0.01] *= 1.02
    q[rng.random(n) < 0.005] = 0.0
    s = rng.uniform(0.5, 2.0, (n, 3))
    s[rng.random(n) < 0.01, 0] *= -1
    s[rng.random(n) < 0.005, 2] = 0.0
    s[rng.random(n) < 0.002, 1] = np.nan
    positions = rng.normal(size=(n, 3))
    positions[rng.random(n) < 0.002, 0] = np.inf
    protos = np.zeros(n)
    protos[rng.random(n) < 0.003] = 5
    return {"positions": positions, orient: q, "scales": s, "protoIndices": protos}


def _findings(path, **options):
    report = check_file(path, CheckOptions(ignore=["asymmetric-pair"], max_instance_findings=None, **options))
    assert report.error is None
    return [(f.rule, f.time, f.attr, f.instance, repr(sorted(f.data.items()))) for f in report.findings]


@pytest.mark.parametrize("orient", ["orientations", "orientationsf"])
def test_findings_with_and_without_screens_are_identical(tmp_path, monkeypatch, orient):
    """Several chunks, some clean and some not, at the default value and a sample,
    under a rotated non-uniformly scaled instancer: the screened check reports
    exactly what checking every instance in float64 reports, and usd-core agrees."""
    n = 6000
    monkeypatch.setattr(instances, "CHUNK", 1024)
    clean = {"positions": np.zeros((n, 3)), orient: np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)), "scales": np.ones((n, 3)),
             "protoIndices": np.zeros(n)}

    def ops(inst):
        inst.AddRotateXYZOp().Set(Gf.Vec3f(0, 30, 0))

    path = write_instancer(tmp_path / "mixed.usdc", _mixed_arrays(n, orient, 1),
                           samples={1.0: clean, 2.0: _mixed_arrays(n, orient, 2)}, parent_scale=(1, 3, 1), instancer_ops=ops)
    screened = _findings(path)
    rules = {rule for rule, *_ in screened}
    assert {"sheared-world", "singular", "negative-determinant", "non-finite", "non-unit-quaternion",
            "instancer-proto-index"} <= rules
    with monkeypatch.context() as m:
        _no_screens(m)
        assert _findings(path) == screened
    stage = Usd.Stage.Open(str(path))
    tolerance = 0.4476 if orient == "orientations" else 1e-3
    for time in (None, 2.0):
        expected = oracle(stage, "/World/Inst", time, 1e-9, tolerance)
        found = {i for rule, t, _, i, _ in screened if rule == "singular" and t == time}
        assert found == expected["singular"]
    first = {}
    for time in (None, 1.0, 2.0):
        for i in oracle(stage, "/World/Inst", time, 1e-9, tolerance)["sheared-world"]:
            first.setdefault(i, time)
    # usd-core's matrix of an instance at an infinite position is not finite: the oracle
    # skips it, while its rotation and scale (all that shears) are checked
    moved = {i for rule, _, attr, i, _ in screened if rule == "non-finite" and attr == "positions"}
    assert {i: t for rule, t, _, i, _ in screened if rule == "sheared-world" and i not in moved} == \
        {i: t for i, t in first.items() if i not in moved}
