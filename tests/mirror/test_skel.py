"""Skeleton mirroring on synthetic rigs: every mode x plane (naming styles cycled), with
usd-core's own skeleton-space composition (UsdSkel.SkeletonQuery) as the oracle for
bind, rest and every animation sample."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from usd_xform.errors import UsageError
from usd_xform.mirror import MirrorOptions, mirror_file

from .rigs import (
    AXIS,
    STYLES,
    Layout,
    frames,
    locals_from_spaces,
    reference_mirror,
    skel_query,
    skel_spaces,
    write_skeleton_rig,
)

MODES = ["behavior", "orientation", "symmetric", "reflection"]
PLANES = ["yz", "xz", "xy"]
CASES = [(m, p, s) for (m, p), s in zip(itertools.product(MODES, PLANES), itertools.cycle(STYLES))]
TIMES = (0.0, 1.0, 2.0)
ATOL = 2e-4  # float32 translations / quaternions in SkelAnimation


def _rig(tmp_path, mode, plane, style, offset=0.4, seed=0, scramble_bind=False):
    rng = np.random.default_rng(seed)
    layout = Layout(style)
    bind = layout.symmetric(rng, plane, mode, offset)
    rest = layout.symmetric(rng, plane, mode, offset)
    rest[layout.right] = frames(rng, rng.normal(size=(len(layout.right), 3)))  # scrambled right rest
    if scramble_bind:
        bind[layout.right] = frames(rng, rng.normal(size=(len(layout.right), 3)))
    anim = np.stack([frames(rng, rng.normal(size=(len(layout.names), 3))) for _ in TIMES])
    path = tmp_path / "rig.usda"
    write_skeleton_rig(path, layout, bind, rest, anim, TIMES)
    return layout, path


def _assert_mirrored(layout, spaces_in, spaces_out, plane, mode, offset, sources=None, targets=None):
    sources = layout.left if sources is None else sources
    targets = layout.right if targets is None else targets
    expected = reference_mirror(spaces_in[..., sources, :, :], plane, mode, offset)
    np.testing.assert_allclose(spaces_out[..., targets, :, :], expected, atol=ATOL)
    untouched = [i for i in range(len(layout.names)) if i not in targets]
    np.testing.assert_allclose(spaces_out[..., untouched, :, :], spaces_in[..., untouched, :, :], atol=ATOL)


@pytest.mark.parametrize("mode,plane,style", CASES, ids=[f"{m}-{p}-{s}" for m, p, s in CASES])
def test_auto_finds_plane_and_mode_and_mirrors_bind_rest_and_every_sample(tmp_path, mode, plane, style):
    layout, path = _rig(tmp_path, mode, plane, style)
    out = tmp_path / "out.usda"
    report = mirror_file(path, MirrorOptions(), output=out)
    rig = report.rigs[0]
    assert (rig.kind, rig.path, rig.mode.mode, rig.plane.plane) == ("skeleton", "/Rig/Skel", mode, plane)
    assert rig.plane.offset == pytest.approx(0.4) and rig.plane.fitted and rig.mode.auto
    assert len(rig.pairs) == 5 and all(p.method.startswith("name:") for p in rig.pairs)
    assert rig.center == layout.names[:3] and rig.unpaired == []
    assert rig.animation.samples == len(TIMES) and rig.animation.joints == 5

    stage_in, before = skel_query(path)
    stage, after = skel_query(out)
    assert [str(j) for j in after.GetJointOrder()] == layout.names
    bind_in = np.array(before.GetSkeleton().GetBindTransformsAttr().Get())
    bind_out = np.array(after.GetSkeleton().GetBindTransformsAttr().Get())
    _assert_mirrored(layout, bind_in, bind_out, plane, mode, 0.4)
    _assert_mirrored(layout, skel_spaces(before, at_rest=True), skel_spaces(after, at_rest=True), plane, mode, 0.4)
    for t in TIMES:
        _assert_mirrored(layout, skel_spaces(before, t), skel_spaces(after, t), plane, mode, 0.4)
    anim = stage.GetPrimAtPath("/Rig/Skel/Anim")
    assert anim.GetAttribute("translations").GetTimeSamples() == list(TIMES)
    assert anim.GetAttribute("scales").GetTypeName() == "half3[]"


def test_scrambled_bind_is_restored_with_a_given_mode(tmp_path):
    layout, path = _rig(tmp_path, "behavior", "yz", "Left/Right", offset=0.0, scramble_bind=True)
    with pytest.raises(UsageError, match="no mirror mode fits"):
        mirror_file(path, MirrorOptions(), output=tmp_path / "refused.usda")
    assert not (tmp_path / "refused.usda").exists()
    out = tmp_path / "out.usda"
    report = mirror_file(path, MirrorOptions(mode="behavior", plane="yz"), output=out)
    assert not report.rigs[0].mode.auto and not report.rigs[0].plane.fitted
    assert all(p.moved > 0.1 for p in report.rigs[0].pairs)
    stage_in, before = skel_query(path)
    stage_out, after = skel_query(out)
    bind_in = np.array(before.GetSkeleton().GetBindTransformsAttr().Get())
    bind_out = np.array(after.GetSkeleton().GetBindTransformsAttr().Get())
    _assert_mirrored(layout, bind_in, bind_out, "yz", "behavior", 0.0)


def test_from_right_and_swap(tmp_path):
    layout, path = _rig(tmp_path, "symmetric", "xz", "_l", offset=0.0, scramble_bind=True)
    stage_in, before = skel_query(path)
    bind_in = np.array(before.GetSkeleton().GetBindTransformsAttr().Get())
    options = dict(mode="symmetric", plane="xz")

    mirror_file(path, MirrorOptions(source="right", **options), output=tmp_path / "right.usda")
    stage_out, after = skel_query(tmp_path / "right.usda")
    bind_out = np.array(after.GetSkeleton().GetBindTransformsAttr().Get())
    _assert_mirrored(layout, bind_in, bind_out, "xz", "symmetric", 0.0, layout.right, layout.left)

    report = mirror_file(path, MirrorOptions(swap=True, **options), output=tmp_path / "swap.usda")
    assert report.rigs[0].direction == "swap"
    stage_out, after = skel_query(tmp_path / "swap.usda")
    bind_out = np.array(after.GetSkeleton().GetBindTransformsAttr().Get())
    np.testing.assert_allclose(bind_out[layout.right], reference_mirror(bind_in[layout.left], "xz", "symmetric"), atol=1e-9)
    np.testing.assert_allclose(bind_out[layout.left], reference_mirror(bind_in[layout.right], "xz", "symmetric"), atol=1e-9)
    for t in TIMES:  # a swapped pose mirrored back is the original pose
        np.testing.assert_allclose(
            reference_mirror(skel_spaces(after, t)[layout.left], "xz", "symmetric"), skel_spaces(before, t)[layout.right], atol=ATOL
        )


def _rotation_degrees(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Degrees between the nearest rotations (SVD polar factors, handedness taken out)
    of the upper 3x3 of ``a`` and ``b`` (N, 4, 4)."""
    def rotation(m):
        u, _, vt = np.linalg.svd(m[:, :3, :3] * np.sign(np.linalg.det(m[:, :3, :3]))[:, None, None])
        return u @ vt

    relative = rotation(a) @ np.swapaxes(rotation(b), 1, 2)
    return np.degrees(np.arccos(np.clip((np.trace(relative, axis1=1, axis2=2) - 1) / 2, -1, 1)))


@pytest.mark.parametrize("bind", [True, False], ids=["bind", "rest-only"])
@pytest.mark.parametrize("direction", ["left", "right", "swap"])
def test_pair_changes_are_the_targets_changes_per_usd_core(tmp_path, bind, direction):
    """Each pair's ``moved`` / ``rotated`` is the largest change of its target joints'
    skeleton-space matrices (bind, or the rest pose without one), as usd-core reads
    the input and the output."""
    from pxr import Usd

    layout, path = _rig(tmp_path, "behavior", "yz", "Left/Right", offset=0.0, scramble_bind=True)
    if not bind:
        stage = Usd.Stage.Open(str(path))
        stage.GetPrimAtPath("/Rig/Skel").GetAttribute("bindTransforms").Clear()
        stage.Save()
    out = tmp_path / "out.usda"
    options = MirrorOptions(mode="behavior", plane="yz", source="right" if direction == "right" else "left",
                            swap=direction == "swap")
    report = mirror_file(path, options, output=out)

    def spaces(file):
        _, query = skel_query(file)
        if bind:
            return np.array(query.GetSkeleton().GetBindTransformsAttr().Get(), dtype=np.float64)
        return skel_spaces(query, at_rest=True)

    before, after = spaces(path), spaces(out)
    moved = np.linalg.norm(after[:, 3, :3] - before[:, 3, :3], axis=1)
    rotated = _rotation_degrees(before, after)
    targets = {"left": layout.right, "right": layout.left, "swap": layout.left + layout.right}[direction]
    names = layout.names
    pairs = report.rigs[0].pairs
    assert len(pairs) == len(layout.left) and max(p.rotated for p in pairs) > 1.0
    for pair in pairs:
        joints = [j for j in (names.index(pair.left), names.index(pair.right)) if j in targets]
        assert pair.moved == pytest.approx(max(moved[joints]), abs=1e-9)
        assert pair.rotated == pytest.approx(max(rotated[joints]), abs=1e-4)


def test_overlay_holds_only_the_edits_and_the_input_is_untouched(tmp_path):
    layout, path = _rig(tmp_path, "reflection", "yz", "L/R")
    original = path.read_bytes()
    overlay = tmp_path / "overlay.usda"
    report = mirror_file(path, MirrorOptions(), output=overlay, mode="overlay")
    assert report.edit_mode == "overlay" and report.output == str(overlay)
    assert path.read_bytes() == original
    text = overlay.read_text()
    assert "rig.usda" in text and "bindTransforms" in text and "joints = " not in text
    stage_in, before = skel_query(path)
    stage_out, after = skel_query(overlay)
    _assert_mirrored(layout, skel_spaces(before, 1.0), skel_spaces(after, 1.0), "yz", "reflection", 0.4)


def test_skeleton_option_selects_and_unknown_skeleton_is_refused(tmp_path):
    from usd_xform.errors import TargetError

    _, path = _rig(tmp_path, "behavior", "yz", "Left/Right")
    report = mirror_file(path, MirrorOptions(skeleton="/Rig/Skel"), output=tmp_path / "a.usda")
    assert [r.path for r in report.rigs] == ["/Rig/Skel"]
    with pytest.raises(TargetError, match="--skeleton /Rig/Nope: not a Skeleton"):
        mirror_file(path, MirrorOptions(skeleton="/Rig/Nope"), output=tmp_path / "b.usda")
    assert not (tmp_path / "b.usda").exists()


def test_broken_skeletons_are_refused_with_their_reason(tmp_path):
    from pxr import Usd, UsdSkel

    layout, path = _rig(tmp_path, "behavior", "yz", "Left/Right")
    stage = Usd.Stage.Open(str(path))
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/Rig/Skel"))
    bind = np.array(skel.GetBindTransformsAttr().Get())
    bind[layout.right[0], 0, 0] = np.nan
    from pxr import Vt

    skel.GetBindTransformsAttr().Set(Vt.Matrix4dArray.FromNumpy(bind))
    stage.GetRootLayer().Export(str(tmp_path / "nan.usda"))
    with pytest.raises(UsageError, match=r"nothing to mirror \(/Rig/Skel: non-finite transform on Hips/Spine/RightShoulder"):
        mirror_file(tmp_path / "nan.usda", MirrorOptions(), output=tmp_path / "out.usda")
    joints = list(skel.GetJointsAttr().Get())
    skel.GetJointsAttr().Set(joints[1:] + joints[:1])  # "Hips" listed after its children
    stage.GetRootLayer().Export(str(tmp_path / "order.usda"))
    with pytest.raises(UsageError, match="invalid joint order: Hips/Spine is listed before its parent"):
        mirror_file(tmp_path / "order.usda", MirrorOptions(), output=tmp_path / "out.usda")
    assert not (tmp_path / "out.usda").exists()


def _anim_values(path, name):
    from pxr import Usd

    stage = Usd.Stage.Open(str(path))
    attr = stage.GetPrimAtPath("/Rig/Skel/Anim").GetAttribute(name)
    return np.stack([np.asarray(attr.Get(t)) for t in attr.GetTimeSamples()])


LOCAL_CASES = [(m, p) for m in ("behavior", "symmetric", "reflection") for p in PLANES]


@pytest.mark.parametrize("mode,plane", LOCAL_CASES, ids=[f"{m}-{p}" for m, p in LOCAL_CASES])
def test_targets_under_mirrored_parents_take_their_sources_local_values(tmp_path, monkeypatch, mode, plane):
    """A target whose parent is the mirror of its source's parent is written from its
    source's own translations/rotations/scales (signs only, bit for bit); the result is
    what mirroring every target through skeleton space gives, per usd-core's skeleton
    transforms, and what the oracle asks."""
    from usd_xform.mirror import skel

    layout, path = _rig(tmp_path, mode, plane, "Left/Right")
    options = MirrorOptions(mode=mode, plane=plane, offset=0.4)
    report = mirror_file(path, options, output=tmp_path / "local.usda")
    with monkeypatch.context() as patch:
        patch.setattr(skel, "_local_rule", lambda plane, mode: None)  # every target through skeleton space
        composed = mirror_file(path, options, output=tmp_path / "composed.usda")
    one, other = report.rigs[0].animation, composed.rigs[0].animation
    assert one.model_dump(exclude={"residual"}) == other.model_dump(exclude={"residual"})
    stage_in, before = skel_query(path)
    stage_local, local = skel_query(tmp_path / "local.usda")
    stage_through, through = skel_query(tmp_path / "composed.usda")
    for t in TIMES:
        np.testing.assert_allclose(skel_spaces(local, t), skel_spaces(through, t), atol=2e-5)
        _assert_mirrored(layout, skel_spaces(before, t), skel_spaces(local, t), plane, mode, 0.4)

    # Arm, Hand and Leg hang under mirrored parents: their values are their sources' with signs
    names = layout.names
    anim_joints = [i for i in range(len(names)) if i != 2][::-1]  # write_skeleton_rig's animation order
    row = {j: k for k, j in enumerate(anim_joints)}
    pairs = [(row[s], row[t]) for s, t in zip(layout.left, layout.right)
             if not names[s].endswith(("Shoulder", "UpLeg"))]
    a = AXIS[plane]
    reflect = np.where(np.arange(3) == a, -1.0, 1.0)
    t_sign = {"behavior": -np.ones(3), "symmetric": reflect, "reflection": np.ones(3)}[mode]
    q_sign = {"behavior": np.ones(4), "symmetric": np.r_[1.0, -t_sign], "reflection": np.ones(4)}[mode]
    q_sign = np.r_[q_sign[1:], q_sign[0]]  # Vt quaternions are (x, y, z, w)
    for name, sign in (("translations", t_sign), ("rotations", q_sign), ("scales", np.ones(3))):
        values_in, values_out = _anim_values(path, name), _anim_values(tmp_path / "local.usda", name)
        for s, t in pairs:
            np.testing.assert_array_equal(values_out[:, t], values_in[:, s] * sign.astype(values_in.dtype))


def test_animation_without_some_joints(tmp_path):
    """An animation in its own joint order that leaves out a left leaf (its right
    twin is placed from the source's rest pose through skeleton space) and a right
    leaf (not animated: reported, not written), and drives a joint the skeleton does
    not have: every animated target still lands on the mirror of its source at every
    time, per usd-core; the joints the mirror does not target keep their poses."""
    rng = np.random.default_rng(3)
    layout = Layout()
    names = layout.names
    bind = layout.symmetric(rng, "yz", "behavior", 0.0)
    rest = layout.symmetric(rng, "yz", "behavior", 0.0)
    anim = np.stack([frames(rng, rng.normal(size=(len(names), 3))) for _ in TIMES])
    left_leg = names.index("Hips/LeftUpLeg/LeftLeg")
    right_hand = names.index("Hips/Spine/RightShoulder/RightArm/RightHand")
    driven = [j for j in range(len(names)) if j not in (left_leg, right_hand)]
    driven = driven[1::2] + driven[::2]  # another order than the skeleton's
    path = tmp_path / "rig.usda"
    write_skeleton_rig(path, layout, bind, rest, locals_from_spaces(anim, layout.parents), TIMES, anim_joints=driven)
    from pxr import Usd

    stage = Usd.Stage.Open(str(path))
    joints = stage.GetPrimAtPath("/Rig/Skel/Anim").GetAttribute("joints")
    joints.Set(list(joints.Get()) + ["Hips/Tail"])  # not a joint of the skeleton
    for attr in ("translations", "rotations", "scales"):
        a = stage.GetPrimAtPath("/Rig/Skel/Anim").GetAttribute(attr)
        for t in TIMES:
            a.Set(type(a.Get(t))(list(a.Get(t)) + [a.Get(t)[0]]), t)
    stage.Save()

    report = mirror_file(path, MirrorOptions(mode="behavior", plane="yz"), output=tmp_path / "out.usda")
    animation = report.rigs[0].animation
    assert animation.not_animated == [names[right_hand]] and animation.joints == 4
    stage_in, before = skel_query(path)
    stage_out, after = skel_query(tmp_path / "out.usda")
    placed = [(s, t) for s, t in zip(layout.left, layout.right) if t != right_hand]
    kept = [j for j in range(len(names)) if j not in layout.right]
    for t in TIMES:
        spaces_in, spaces_out = skel_spaces(before, t), skel_spaces(after, t)
        expected = reference_mirror(spaces_in[[s for s, _ in placed]], "yz", "behavior")
        np.testing.assert_allclose(spaces_out[[t for _, t in placed]], expected, atol=ATOL)
        np.testing.assert_allclose(spaces_out[kept], spaces_in[kept], atol=1e-9)


@pytest.mark.parametrize("only_defaults", [False, True], ids=["scales-default", "all-defaults"])
def test_animation_defaults_stay_defaults(tmp_path, only_defaults):
    """An animation attribute with a default value and no samples stays a default when
    its mirrored values do not vary (scales here); an animation of defaults only is
    mirrored at the default time.  usd-core's skeleton transforms are the oracle."""
    from pxr import Usd

    layout, path = _rig(tmp_path, "behavior", "yz", "Left/Right", offset=0.0)
    stage = Usd.Stage.Open(str(path))
    anim = stage.GetPrimAtPath("/Rig/Skel/Anim")
    for name in ("translations", "rotations", "scales") if only_defaults else ("scales",):
        attr = anim.GetAttribute(name)
        first = attr.Get(TIMES[0])
        attr.Clear()
        attr.Set(first)
    stage.Save()
    out = tmp_path / "out.usdc"
    report = mirror_file(path, MirrorOptions(mode="behavior", plane="yz"), output=out)
    assert report.rigs[0].animation.samples == (1 if only_defaults else len(TIMES))
    stage_out = Usd.Stage.Open(str(out))
    anim_out = stage_out.GetPrimAtPath("/Rig/Skel/Anim")
    assert anim_out.GetAttribute("scales").GetTimeSamples() == []
    assert anim_out.GetAttribute("translations").GetTimeSamples() == ([] if only_defaults else list(TIMES))
    stage_in, before = skel_query(path)
    stage_after, after = skel_query(out)
    for t in (None,) if only_defaults else TIMES:
        _assert_mirrored(layout, skel_spaces(before, t), skel_spaces(after, t), "yz", "behavior", 0.0)
