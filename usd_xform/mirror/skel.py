"""Mirror a UsdSkel skeleton in skeleton space.

* ``bindTransforms`` are skeleton-space: each target joint gets its source's bind
  matrix mirrored.
* ``restTransforms`` are joint-local: the rest pose is composed to skeleton space
  through the hierarchy, each target gets its source's mirrored skel-space rest,
  and its local is recomputed against its parent's new skel-space rest
  (:func:`usd_xform.mirror.pose.repose`).
* ``SkelAnimation`` translations / rotations / scales, at every time sample: the
  animated local pose (rest for joints the animation does not drive) is composed to
  skeleton space, mirrored pair by pair, brought back to local and decomposed as
  UsdSkel composes it (``scale @ rotate @ translate``).  Attributes with time
  samples are written at each of their samples; an attribute with only a default
  value stays a default unless its mirrored values vary over time.

Joint order, and every joint that is not a target, are left as they are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pxr import Sdf, Usd, UsdSkel, Vt

from usd_xform.conventions import MirrorMode, Plane
from usd_xform.edits import set_value
from usd_xform.mirror.pose import mirror_targets, repose
from usd_xform.xmath import compose_matrix, decompose_matrix, mirror_matrix, worlds_from_locals


def _authored(skel, name: str) -> bool:
    attr = skel.prim.GetAttribute(name)
    return bool(attr) and attr.HasAuthoredValue()


def skel_space_reference(skel) -> np.ndarray:
    """The skeleton-space matrices that pairing and fitting measure, shape (J, 4, 4):
    ``bindTransforms`` when authored, else the rest pose composed to skeleton space."""
    if _authored(skel, "bindTransforms") or not _authored(skel, "restTransforms"):
        return np.asarray(skel.bind, dtype=np.float64)
    return worlds_from_locals(np.asarray(skel.rest, dtype=np.float64), skel.parent_index)


def _samples(anim) -> tuple[list, np.ndarray, np.ndarray, np.ndarray]:
    """Times (``None`` for the default value) and (T, K, ...) arrays of an animation:
    its time samples, or its default values when it has none."""
    if len(anim.times):
        return [float(t) for t in anim.times], anim.translations, anim.rotations, anim.scales
    k = len(anim.joints)
    t = anim.default_translations if anim.default_translations is not None else np.zeros((k, 3))
    q = anim.default_rotations if anim.default_rotations is not None else np.tile([1.0, 0, 0, 0], (k, 1))
    s = anim.default_scales if anim.default_scales is not None else np.ones((k, 3))
    return [None], t[None], q[None], s[None]


def _mirror(plane: Plane, mode: MirrorMode, offset: float):
    return lambda m: mirror_matrix(m, Plane(plane).value, MirrorMode(mode).value, offset)


@dataclass
class AnimationMirror:
    """The mirrored animation: the values of the animated target joints, and the
    animation's own arrays for the others (``(T, K, ...)``, the animation's joint
    order; not copied)."""

    times: list  # (T,) time codes; [None] for an animation with only default values
    written: list  # animation joint indices (into K) that were mirrored, (W,)
    translations: np.ndarray  # (T, W, 3) mirrored, of the written joints
    rotations: np.ndarray  # (T, W, 4) (w, x, y, z)
    scales: np.ndarray  # (T, W, 3)
    source: tuple  # the animation's (translations, rotations, scales), each (T, K, n)
    not_animated: list  # skeleton joint indices of targets the animation does not drive
    residual: float  # max |compose(t, q, s) - mirrored local| (shear UsdSkel cannot hold)

    def frame(self, channel: int, k: int) -> np.ndarray:
        """Channel ``channel`` (0 translations, 1 rotations, 2 scales) of sample ``k``
        with the mirrored joints in, shape (K, n)."""
        values = np.array(self.source[channel][k], dtype=np.float64)
        values[self.written] = (self.translations, self.rotations, self.scales)[channel][k]
        return values


@dataclass
class SkeletonMirror:
    """New bind (skel space) and rest (local) arrays, shape (J, 4, 4), and the animation."""

    bind: np.ndarray | None
    rest: np.ndarray | None
    rest_space_before: np.ndarray | None
    rest_space_after: np.ndarray | None
    animation: AnimationMirror | None


#: Local matrices composed at once when mirroring an animation: frames are taken in
#: chunks of about this many (frame, joint) matrices, so memory stays near one copy of
#: the animation whatever its length.
FRAME_CHUNK_MATRICES = 65536


def _animation_locals(skel, translations, rotations, scales, index) -> np.ndarray:
    """The full local pose per sample, shape (T, J, 4, 4): rest, overridden by the
    animation's joints."""
    rest = np.asarray(skel.rest, dtype=np.float64)
    local = np.broadcast_to(rest, (len(translations),) + rest.shape).copy()
    valid = index >= 0
    driven = compose_matrix(translate=translations[:, valid], quaternion=rotations[:, valid], scale=scales[:, valid])
    local[:, index[valid]] = driven
    return local


def _mirror_animation(skel, sources, targets, is_target, mirror) -> AnimationMirror:
    """Mirror the animation of ``skel`` frame chunk by frame chunk (see
    :data:`FRAME_CHUNK_MATRICES`): compose each sample's pose to skeleton space, mirror
    the pairs, bring the targets back to local and decompose them as UsdSkel composes
    (``scale @ rotate @ translate``)."""
    anim = skel.animation
    parent = np.asarray(skel.parent_index, dtype=np.int64)
    times, translations, rotations, scales = _samples(anim)
    index = np.asarray(anim.joint_index, dtype=np.int64)
    written = [k for k, j in enumerate(index) if j >= 0 and is_target[j]]
    joints = index[written]
    count = len(translations)
    out = [np.empty((count, len(written), n)) for n in (3, 4, 3)]
    residual = 0.0
    step = max(1, FRAME_CHUNK_MATRICES // max(1, len(parent)))
    none_moved = np.zeros(len(parent), dtype=bool)
    for begin in range(0, count if written else 0, step):
        frames = slice(begin, min(count, begin + step))
        local = _animation_locals(skel, np.asarray(translations[frames], dtype=np.float64),
                                  np.asarray(rotations[frames], dtype=np.float64),
                                  np.asarray(scales[frames], dtype=np.float64), index)
        spaces, _ = repose(local, parent, local, none_moved)  # composed, batched over the frames
        new_local = repose(local, parent, mirror_targets(spaces, sources, targets, mirror), is_target)[1][:, joints]
        del local, spaces
        parts = decompose_matrix(new_local)
        out[0][frames], out[1][frames], out[2][frames] = parts.translate, parts.quaternion, parts.scale
        recomposed = compose_matrix(translate=parts.translate, quaternion=parts.quaternion, scale=parts.scale)
        residual = max(residual, float(np.abs(recomposed - new_local).max()))
    animated = set(index[index >= 0].tolist())
    return AnimationMirror(times, written, out[0], out[1], out[2], (translations, rotations, scales),
                           [int(t) for t in targets if int(t) not in animated], residual)


def mirror_skeleton(skel, sources, targets, plane: Plane, mode: MirrorMode, offset: float) -> SkeletonMirror:
    """Mirror ``skel`` (a :class:`usd_xform.read.SkeletonData`) from ``sources`` to
    ``targets`` (joint indices, shape (P,)).

    Returns
    -------
    SkeletonMirror
    """
    sources = np.asarray(sources, dtype=np.int64)
    targets = np.asarray(targets, dtype=np.int64)
    mirror = _mirror(plane, mode, offset)
    parent = np.asarray(skel.parent_index, dtype=np.int64)
    is_target = np.zeros(len(skel.joints), dtype=bool)
    is_target[targets] = True
    bind = None
    if _authored(skel, "bindTransforms"):
        bind = mirror_targets(np.asarray(skel.bind, dtype=np.float64), sources, targets, mirror)
    local = np.asarray(skel.rest, dtype=np.float64)
    before = worlds_from_locals(local, parent)
    after, rest = repose(local, parent, mirror_targets(before, sources, targets, mirror), is_target)
    if not _authored(skel, "restTransforms"):
        rest = None
    animation = None
    anim = skel.animation
    if anim is not None and len(anim.joint_index):
        animation = _mirror_animation(skel, sources, targets, is_target, mirror)
    return SkeletonMirror(bind, rest, before, after, animation)


def _matrix_array(matrices: np.ndarray) -> Vt.Matrix4dArray:
    return Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(matrices, dtype=np.float64))


#: Vt array class and numpy dtype per SkelAnimation attribute type.
_VT_ARRAYS = {
    "float3[]": (Vt.Vec3fArray, np.float32),
    "double3[]": (Vt.Vec3dArray, np.float64),
    "half3[]": (Vt.Vec3hArray, np.float16),
    "quatf[]": (Vt.QuatfArray, np.float32),
    "quatd[]": (Vt.QuatdArray, np.float64),
    "quath[]": (Vt.QuathArray, np.float16),
}


def _vt_array(attr: Usd.Attribute, values: np.ndarray):
    """A Vt array of ``attr``'s type holding ``values`` ((K, 3), or (K, 4) as wxyz)."""
    array_type, dtype = _VT_ARRAYS[str(attr.GetTypeName())]
    if str(attr.GetTypeName()).startswith("quat"):
        values = np.roll(values, -1, axis=-1)  # Vt quaternion arrays are laid out (x, y, z, w)
    return array_type.FromNumpy(np.ascontiguousarray(values, dtype=dtype))


def _write_samples(attr: Usd.Attribute, animation: AnimationMirror, channel: int) -> int:
    """Write channel ``channel`` of ``animation`` (one Vt array per time) keeping the
    attribute's shape of data (time samples vs default); returns the number of values
    written.  Samples the animation has at other times (in any layer) keep their
    values."""
    times = animation.times
    if times == [None]:
        set_value(attr, _vt_array(attr, animation.frame(channel, 0)))
        return 1
    authored = set(attr.GetTimeSamples())
    if authored:
        frames = [(k, float(t)) for k, t in enumerate(times) if float(t) in authored]
        _write_frames(attr, animation, channel, frames)
        return len(frames)
    first = animation.frame(channel, 0)
    if all(np.allclose(animation.frame(channel, k), first, rtol=0, atol=1e-9) for k in range(1, len(times))):
        set_value(attr, _vt_array(attr, first))
        return 1
    _write_frames(attr, animation, channel, [(k, float(t)) for k, t in enumerate(times)])
    return len(times)


def _write_frames(attr: Usd.Attribute, animation: AnimationMirror, channel: int, frames: list) -> None:
    """Write the samples ``frames`` (``(sample index, time)``) of one channel: the first
    through :func:`usd_xform.edits.set_value` (which copies a weaker layer's samples into
    the edit layer first), the others straight into the edit layer's track, which then
    holds the attribute's samples (what ``set_value`` would do for each, without reading
    the whole track again per sample)."""
    if not frames:
        return
    (k, t), rest = frames[0], frames[1:]
    set_value(attr, _vt_array(attr, animation.frame(channel, k)), t)
    target = attr.GetStage().GetEditTarget()
    layer, path = target.GetLayer(), target.MapToSpecPath(attr.GetPath())
    with Sdf.ChangeBlock():
        for k, t in rest:
            layer.SetTimeSample(path, t, _vt_array(attr, animation.frame(channel, k)))


def write_skeleton(stage: Usd.Stage, skel, result: SkeletonMirror) -> int:
    """Author ``result`` on ``stage`` (an edit session's stage) for ``skel``; returns
    the number of animation samples written."""
    skeleton = UsdSkel.Skeleton(stage.GetPrimAtPath(skel.path))
    if result.bind is not None:
        set_value(skeleton.GetBindTransformsAttr(), _matrix_array(result.bind))
    if result.rest is not None:
        set_value(skeleton.GetRestTransformsAttr(), _matrix_array(result.rest))
    samples = 0
    anim_result, anim = result.animation, skel.animation
    if anim_result is not None and anim_result.written:
        animation = UsdSkel.Animation(stage.GetPrimAtPath(anim.path))
        attrs = (animation.CreateTranslationsAttr(), animation.CreateRotationsAttr(), animation.CreateScalesAttr())
        for channel, attr in enumerate(attrs):
            samples = max(samples, _write_samples(attr, anim_result, channel))
    return samples
