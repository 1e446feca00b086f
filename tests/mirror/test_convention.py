"""Convention fitting: each mode is recognised from pairs it generated, on every plane."""

from __future__ import annotations

import numpy as np
import pytest

from usd_xform.conventions import MirrorMode, Plane
from usd_xform.errors import UsageError
from usd_xform.mirror.convention import choose_mode, fit_modes, frame_angles
from usd_xform.xmath import mirror_matrix

from .rigs import frames, reference_mirror

RNG = np.random.default_rng(7)


@pytest.mark.parametrize("plane", [p.value for p in Plane])
@pytest.mark.parametrize("mode", [m.value for m in MirrorMode])
def test_library_mirror_matches_the_documented_conventions(plane, mode):
    m = frames(RNG, RNG.normal(size=(5, 3)), scale=1.7)
    np.testing.assert_allclose(mirror_matrix(m, plane, mode, 0.3), reference_mirror(m, plane, mode, 0.3), atol=1e-12)


def test_frame_angles_ignore_scale_and_flag_handedness():
    a = frames(RNG, np.zeros((4, 3)))
    b = a.copy()
    b[:, :3, :3] *= 3.0
    angles, mismatch = frame_angles(a, b)
    np.testing.assert_allclose(angles, 0, atol=1e-6)
    assert not mismatch.any()
    c = a.copy()
    c[:, 0, :3] *= -1
    angles, mismatch = frame_angles(a, c)
    assert mismatch.all() and (angles == 180).all()
    rot = np.eye(4)
    rot[:2, :2] = [[np.cos(0.5), np.sin(0.5)], [-np.sin(0.5), np.cos(0.5)]]
    angles, _ = frame_angles(np.eye(4), rot)
    assert angles == pytest.approx(np.degrees(0.5))
    singular, _ = frame_angles(np.eye(4), np.zeros((4, 4)))
    assert np.isnan(singular)


@pytest.mark.parametrize("plane", list(Plane))
@pytest.mark.parametrize("mode", list(MirrorMode))
def test_fit_modes_recognises_the_generating_mode(plane, mode):
    left = frames(RNG, RNG.normal(size=(8, 3)) * 3)
    right = reference_mirror(left, plane.value, mode.value, 0.5)
    right[0, :3, :3] = frames(RNG, np.zeros((1, 3)))[0, :3, :3]  # one odd pair
    fits = fit_modes(left, right, plane, 0.5)
    assert fits[0].mode is mode and fits[0].count == 7 and not fits[0].fits[0]
    assert all(f.count < 7 for f in fits[1:])
    assert choose_mode(fits) is mode


def test_choose_mode_refuses_with_every_fit():
    left = frames(RNG, RNG.normal(size=(5, 3)))
    right = frames(RNG, RNG.normal(size=(5, 3)))
    fits = fit_modes(left, right, Plane.YZ)
    with pytest.raises(UsageError) as err:
        choose_mode(fits, where="/Rig/Skel")
    message = str(err.value)
    assert message.startswith("/Rig/Skel: no mirror mode fits")
    assert all(m.value in message for m in MirrorMode) and "\n" not in message
    with pytest.raises(UsageError, match="needs left/right pairs"):
        choose_mode(fit_modes(np.zeros((0, 4, 4)), np.zeros((0, 4, 4)), Plane.YZ))


@pytest.mark.parametrize("plane", [p.value for p in Plane])
def test_fit_modes_equals_frame_angles_of_each_mirrored_source(plane):
    """fit_modes orthonormalises each side once; the angles are frame_angles of every
    mode's mirrored sources (scaled, sheared, reflected, singular frames)."""
    rng = np.random.default_rng(11)
    source = frames(rng, rng.normal(size=(60, 3)) * 5)
    target = frames(rng, rng.normal(size=(60, 3)) * 5)
    for m in (source, target):
        m[:, :3, :3] = m[:, :3, :3] @ (np.eye(3) + 0.3 * rng.normal(size=(60, 3, 3)))  # scale and shear
        m[::7, 0, :3] *= -1.0  # reflections
    source[5, :3, :3] = 0.0  # singular
    for fit in fit_modes(source, target, plane, offset=1.5):
        expected, mismatch = frame_angles(mirror_matrix(source, plane, fit.mode.value, 1.5), target)
        np.testing.assert_allclose(fit.angles, expected, atol=1e-9, equal_nan=True)
        np.testing.assert_array_equal(fit.mismatch, mismatch)


def test_fit_modes_over_more_pairs_than_one_batch_is_the_batches_joined():
    """fit_modes measures the pairs in batches of ``_PAIRS_CHUNK``: over more pairs,
    every mode's angles and mismatches are those of each batch alone, in order."""
    from usd_xform.mirror.convention import _PAIRS_CHUNK

    rng = np.random.default_rng(3)
    n = 2 * _PAIRS_CHUNK + 5
    source = frames(rng, rng.normal(size=(n, 3)))
    target = reference_mirror(source, "yz", "behavior", 0.0)
    target[::3] = frames(rng, rng.normal(size=(len(target[::3]), 3)))
    target[1::11, 0, :3] *= -1.0
    whole = {fit.mode: fit for fit in fit_modes(source, target, Plane.YZ)}
    pieces = [{fit.mode: fit for fit in fit_modes(source[k:k + _PAIRS_CHUNK], target[k:k + _PAIRS_CHUNK], Plane.YZ)}
              for k in range(0, n, _PAIRS_CHUNK)]
    for mode, fit in whole.items():
        np.testing.assert_array_equal(fit.angles, np.concatenate([p[mode].angles for p in pieces]))
        np.testing.assert_array_equal(fit.mismatch, np.concatenate([p[mode].mismatch for p in pieces]))
    assert len(whole) == len(MirrorMode) and whole[MirrorMode.BEHAVIOR].count >= n // 2


def test_fit_modes_of_rows_is_fit_modes_of_the_gathered_pairs():
    rng = np.random.default_rng(4)
    matrices = frames(rng, rng.normal(size=(40, 3)))
    lefts, rights = rng.permutation(40)[:15], rng.permutation(40)[:15]
    by_rows = {f.mode: f for f in fit_modes(matrices, matrices, Plane.XY, 0.2, rows=(lefts, rights))}
    for fit in fit_modes(matrices[lefts], matrices[rights], Plane.XY, 0.2):
        np.testing.assert_array_equal(by_rows[fit.mode].angles, fit.angles)
        np.testing.assert_array_equal(by_rows[fit.mode].mismatch, fit.mismatch)
