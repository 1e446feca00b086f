"""Mirror a UsdSkel skeleton in skeleton space.

* ``bindTransforms`` are skeleton-space: each target joint gets its source's bind
  matrix mirrored.
* ``restTransforms`` are joint-local: the rest pose is composed to skeleton space
  through the hierarchy, each target gets its source's mirrored skel-space rest,
  and its local is recomputed against its parent's new skel-space rest
  (:func:`usd_xform.mirror.pose.repose`).
* ``SkelAnimation`` translations / rotations / scales, at every time sample, on
  whole (T, W) arrays of the animated targets: the mirrored skeleton-space pose of
  each target's source, brought back to local against its parent's new pose.  Where
  the target's parent is the mirror of the source's parent that local depends on
  the source's local only (:func:`_local_rule`), and is taken from the source's own
  values with signs; the other targets go through skeleton space: the animated
  local pose (rest for joints the animation does not drive) composed through the
  hierarchy, mirrored pair by pair, brought back to local and decomposed as UsdSkel
  composes it (``scale @ rotate @ translate``).  Attributes with time samples are
  written at each of their samples; an attribute with only a default value stays a
  default unless its mirrored values vary over time.

Joint order, and every joint that is not a target, are left as they are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pxr import Sdf, Usd, UsdSkel, Vt

from usd_xform.conventions import MirrorMode, Plane
from usd_xform.mirror.pose import mirror_targets, repose
from usd_xform.read.skeletons import channel_float64
from usd_xform.xmath import (
    affine_inverse,
    compose_matrix,
    decompose_matrix,
    depths_from_parents,
    mirror_matrix,
    worlds_from_locals,
)


def _authored(skel, name: str) -> bool:
    attr = skel.prim.GetAttribute(name)
    return bool(attr) and attr.HasAuthoredValue()


def skel_space_reference(skel) -> np.ndarray:
    """The skeleton-space matrices that pairing and fitting measure, shape (J, 4, 4):
    ``bindTransforms`` when authored, else the rest pose composed to skeleton space."""
    if _authored(skel, "bindTransforms") or not _authored(skel, "restTransforms"):
        return np.asarray(skel.bind, dtype=np.float64)
    return worlds_from_locals(np.asarray(skel.rest, dtype=np.float64), skel.parent_index)


def _samples(anim) -> tuple[list, tuple]:
    """Times (``None`` for the default value) and the (T, K, n) arrays of an animation
    as read (:attr:`usd_xform.read.AnimationData.samples`: float32, float32 ``(x, y, z,
    w)``, float16): its time samples, or its default values when it has none."""
    if len(anim.times):
        return [float(t) for t in anim.times], anim.samples
    k = len(anim.joints)
    t = anim.default_translations if anim.default_translations is not None else np.zeros((k, 3))
    q = anim.default_rotations if anim.default_rotations is not None else np.tile([1.0, 0, 0, 0], (k, 1))
    s = anim.default_scales if anim.default_scales is not None else np.ones((k, 3))
    xyzw = np.empty((k, 4), dtype=np.float32)
    _vt_order(xyzw, q, True)
    return [None], (t.astype(np.float32)[None], xyzw[None], s.astype(np.float16)[None])  # read as these: exact


def _mirror(plane: Plane, mode: MirrorMode, offset: float):
    return lambda m: mirror_matrix(m, Plane(plane).value, MirrorMode(mode).value, offset)


@dataclass
class AnimationMirror:
    """The mirrored animation: which animated target joints are written and their
    values, and the animation's own arrays for the others (``(T, K, ...)``, the
    animation's joint order; not copied).

    The first ``len(direct_rows)`` of ``written`` take the values of their sources'
    rows ``direct_rows`` times ``signs`` (:func:`_local_rule`: no array of their own);
    the others' values are ``translations`` / ``rotations`` / ``scales``.
    """

    times: list  # (T,) time codes; [None] for an animation with only default values
    written: list  # animation joint indices (into K) that were mirrored, (W,): the direct ones first
    direct_rows: np.ndarray  # (D,) animation rows of the sources of written[:D]
    signs: tuple | None  # per channel, the direct ones' signs: translation (3,), quaternion (4,) wxyz, scale (3,)
    translations: np.ndarray  # (T, W - D, 3) mirrored, of written[D:]
    rotations: np.ndarray  # (T, W - D, 4) (w, x, y, z)
    scales: np.ndarray  # (T, W - D, 3)
    source: tuple  # the animation's (translations, rotations, scales) as read (:func:`_samples`), each (T, K, n)
    not_animated: list  # skeleton joint indices of targets the animation does not drive
    residual: float  # max |compose(t, q, s) - mirrored local| (shear UsdSkel cannot hold)

    def mirrored(self, channel: int) -> np.ndarray:
        """Channel ``channel`` (0 translations, 1 rotations, 2 scales) of every written
        joint, (T, W, n) float64, in the order of ``written``."""
        composed = (self.translations, self.rotations, self.scales)[channel]
        if not len(self.direct_rows):
            return composed
        direct = channel_float64(np.take(self.source[channel], self.direct_rows, axis=1)) * self.signs[channel]
        return np.concatenate([direct, composed], axis=1)


@dataclass
class SkeletonMirror:
    """New bind (skel space) and rest (local) arrays, shape (J, 4, 4), and the animation."""

    bind: np.ndarray | None
    rest: np.ndarray | None
    rest_space_before: np.ndarray | None
    rest_space_after: np.ndarray | None
    animation: AnimationMirror | None


#: Local matrices composed at once on the composed path: frames are taken in chunks
#: of about this many (frame, joint) matrices of the joints that path needs, so
#: memory stays near one copy of the animation whatever its length.
FRAME_CHUNK_MATRICES = 65536


def _local_rule(plane: Plane, mode: MirrorMode) -> tuple[np.ndarray, np.ndarray] | None:
    """Signs ``(translation (3,), quaternion (4,) wxyz)`` that mirror a target's local
    TRS straight from its source's, for the modes where a mirrored pair under a
    mirrored parent pair has a local that depends on the source's local only:
    ``mirror(A) @ inv(mirror(B)) = C @ (A @ inv(B)) @ inv(C)`` (the plane's offset
    cancels).  ``behavior`` (``C = diag(-1, -1, -1, 1)``): the rotation is kept, the
    translation negated; ``symmetric`` (``C = P``): the translation reflected, the
    rotation conjugated by the reflection (``(w, v) -> (w, -P v)``); ``reflection``
    (``C = I``): the local is kept.  Scales are kept (``C S inv(C) = S`` for a
    diagonal ``S``).  ``orientation`` has no such rule (None): its local depends on
    the parent's skeleton-space rotation."""
    axis = Plane(plane).normal_axis
    mode = MirrorMode(mode)
    if mode is MirrorMode.BEHAVIOR:
        return -np.ones(3), np.ones(4)
    if mode is MirrorMode.SYMMETRIC:
        reflect = np.ones(3)
        reflect[axis] = -1.0
        return reflect, np.concatenate([[1.0], -reflect])
    if mode is MirrorMode.REFLECTION:
        return np.ones(3), np.ones(4)
    return None


def _needed(joints: np.ndarray, parent: np.ndarray, source_of: np.ndarray) -> np.ndarray:
    """The joints whose skeleton-space pose the composed path needs to place ``joints``
    (targets): closed under parents and under the sources of the targets among them.
    Sorted, so parents still come before children."""
    need = np.zeros(len(parent), dtype=bool)
    need[joints] = True
    while True:
        rows = np.flatnonzero(need)
        more = np.concatenate([parent[rows], source_of[rows]])
        more = more[more >= 0]
        if need[more].all():
            return rows
        need[more] = True


@dataclass
class _SubSkeleton:
    """The joints ``joints`` (skeleton rows, sorted) of a skeleton, renumbered 0..M-1:
    ``parent`` (-1 for roots, and for joints whose parent is not among them), the
    mirrored pairs among them (``sources``, ``targets``), ``is_target`` (M,), the
    levels of the hierarchy as ``(rows, parent rows)`` of the non-roots, depth by depth,
    ``to_sources`` (M,): the sources and their ancestors, the joints whose pose
    before mirroring is read, and ``to_parents`` (M,): the parents of ``placed`` (the
    targets placed) and their ancestors, the joints whose pose after mirroring is read."""

    joints: np.ndarray
    parent: np.ndarray
    sources: np.ndarray
    targets: np.ndarray
    is_target: np.ndarray
    levels: list
    to_sources: np.ndarray
    to_parents: np.ndarray

    @classmethod
    def of(cls, joints, parent, sources, targets, is_target, placed) -> _SubSkeleton:
        position = np.full(len(parent), -1, dtype=np.int64)
        position[joints] = np.arange(len(joints))
        sub_parent = np.where(parent[joints] >= 0, position[np.maximum(parent[joints], 0)], -1)
        pairs = position[targets] >= 0
        depth = depths_from_parents(sub_parent)
        levels = []
        for level in range(1, int(depth.max(initial=0)) + 1):
            rows = np.flatnonzero(depth == level)
            levels.append((rows, sub_parent[rows]))
        sub_sources = position[sources[pairs]]
        under = sub_parent[position[placed]]
        ancestors = [np.zeros(len(joints), dtype=bool) for _ in range(2)]
        for mask, rows in zip(ancestors, (sub_sources, under[under >= 0])):
            mask[rows] = True
            for level, parents in reversed(levels):
                mask[parents[mask[level]]] = True
        return cls(joints, sub_parent, sub_sources, position[targets[pairs]], is_target[joints], levels, *ancestors)

    def spaces(self, spaces: np.ndarray, composed: np.ndarray) -> np.ndarray:
        """Compose joint-major locals ``(M, F, 4, 4)`` to spaces in place, level by
        level (``space = local @ parent_space``), on the rows where ``composed`` (M,)
        is True; the others are left as they are."""
        for rows, parents in self.levels:
            chosen = composed[rows]
            rows, parents = rows[chosen], parents[chosen]
            spaces[rows] = spaces[rows] @ spaces[parents]
        return spaces


def _joint_major_locals(skel, channels, frames: slice, sub: _SubSkeleton, animated_rows) -> np.ndarray:
    """Local matrices ``(M, F, 4, 4)`` (joint-major) of the sub-skeleton's joints at
    ``frames``: the rest pose, overridden where the animation drives a joint; the
    targets that are no source's ancestor keep the rest pose (their pose is replaced
    by the mirror and nothing reads it)."""
    rest = np.asarray(skel.rest, dtype=np.float64)[sub.joints]
    local = np.repeat(rest[:, None], frames.stop - frames.start, axis=1)
    rows = animated_rows[sub.joints]
    driven = np.flatnonzero((rows >= 0) & (sub.to_sources | ~sub.is_target))
    translations, rotations, scales = (channel_float64(np.swapaxes(c[frames, rows[driven]], 0, 1)) for c in channels)
    local[driven] = compose_matrix(translate=translations, quaternion=rotations, scale=scales)
    return local


def _animated_rows(anim, count: int) -> np.ndarray:
    """The animation row driving each of the skeleton's ``count`` joints, -1 for none."""
    index = np.asarray(anim.joint_index, dtype=np.int64)
    rows = np.full(count, -1, dtype=np.int64)
    rows[index[index >= 0]] = np.flatnonzero(index >= 0)
    return rows


def _mirror_composed(skel, channels, joints, sources, targets, source_of, is_target, animated_rows, mirror,
                     out) -> float:
    """Mirror the targets ``joints`` through skeleton space, frame chunk by frame chunk
    (:data:`FRAME_CHUNK_MATRICES`), on the sub-skeleton they need (:func:`_needed`):
    compose each sample's pose to skeleton space, mirror the pairs, bring the targets
    back to local against their parents' new pose (as :func:`usd_xform.mirror.pose.repose`)
    and decompose them as UsdSkel composes (``scale @ rotate @ translate``) into
    ``out`` (the (T, N, 3/4/3) channels of ``joints``).  ``source_of`` and
    ``animated_rows`` (J,) are each joint's source (-1 for none) and animation row
    (:func:`_animated_rows`).  Returns the largest matrix difference TRS cannot hold
    (shear)."""
    count = len(channels[0])
    if not len(joints):
        return 0.0
    parent = np.asarray(skel.parent_index, dtype=np.int64)
    sub = _SubSkeleton.of(_needed(joints, parent, source_of), parent, sources, targets, is_target, joints)
    wanted = np.searchsorted(sub.joints, joints)
    under = sub.parent[wanted]
    residual = 0.0
    step = max(1, FRAME_CHUNK_MATRICES // len(sub.joints))
    for begin in range(0, count, step):
        frames = slice(begin, min(count, begin + step))
        local = _joint_major_locals(skel, channels, frames, sub, animated_rows)
        spaces = sub.spaces(local.copy(), sub.to_sources)
        local[sub.targets] = mirror(spaces[sub.sources])  # the new spaces of the targets
        new = sub.spaces(local, sub.to_parents & ~sub.is_target)
        del spaces
        new_local = new[wanted]
        rooted = under >= 0
        parents, slot = np.unique(under[rooted], return_inverse=True)
        new_local[rooted] = new_local[rooted] @ affine_inverse(new[parents])[slot]  # each parent inverted once
        new_local[..., :, 3] = (0.0, 0.0, 0.0, 1.0)  # affine by construction; drop rounding noise
        new_local = np.swapaxes(new_local, 0, 1)
        del local, new
        parts = decompose_matrix(new_local)
        out[0][frames], out[1][frames], out[2][frames] = parts.translate, parts.quaternion, parts.scale
        recomposed = compose_matrix(translate=parts.translate, quaternion=parts.quaternion, scale=parts.scale)
        residual = max(residual, float(np.abs(recomposed - new_local).max()))
    return residual


def _mirror_animation(skel, sources, targets, is_target, plane: Plane, mode: MirrorMode,
                      offset: float) -> AnimationMirror:
    """Mirror the animation of ``skel``: each animated target gets the mirrored pose of
    its source.  Where the target's parent is the mirror of the source's parent and the
    source is animated, its local is the source's with the signs of
    :func:`_local_rule` (whole (T, N) arrays, no matrices); every other target goes
    through skeleton space (:func:`_mirror_composed`)."""
    anim = skel.animation
    parent = np.asarray(skel.parent_index, dtype=np.int64)
    times, channels = _samples(anim)
    index = np.asarray(anim.joint_index, dtype=np.int64)
    animated_rows = _animated_rows(anim, len(parent))
    source_of = np.full(len(parent), -1, dtype=np.int64)
    source_of[targets] = sources
    written = np.flatnonzero((index >= 0) & is_target[np.maximum(index, 0)])
    joints = index[written]
    source = source_of[joints]
    target_parent, source_parent = parent[joints], parent[source]
    rule = _local_rule(plane, mode)
    direct = ((target_parent >= 0) & (source_parent >= 0) & (source_of[np.maximum(target_parent, 0)] == source_parent)
              & (animated_rows[source] >= 0) & (rule is not None))
    order = np.concatenate([np.flatnonzero(direct), np.flatnonzero(~direct)])  # the direct ones first
    written, joints, source, split = written[order], joints[order], source[order], int(direct.sum())
    out = [np.empty((len(times), len(written) - split, n)) for n in (3, 4, 3)]
    residual = _mirror_composed(skel, channels, joints[split:], sources, targets, source_of, is_target, animated_rows,
                                _mirror(plane, mode, offset), out)
    signs = None if rule is None else (rule[0], rule[1], np.ones(3))
    return AnimationMirror(times, written.tolist(), animated_rows[source[:split]], signs, out[0], out[1], out[2],
                           channels, targets[animated_rows[targets] < 0].tolist(), residual)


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
        animation = _mirror_animation(skel, sources, targets, is_target, plane, mode, offset)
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


def _vt_order(out: np.ndarray, values: np.ndarray, quaternion: bool) -> None:
    """``out[...] = values``, quaternions turned from ``(w, x, y, z)`` to Vt's ``(x, y, z, w)``."""
    if quaternion:
        out[..., :3], out[..., 3] = values[..., 1:], values[..., 0]
    else:
        out[...] = values


def _vt_arrays(type_name: str, animation: AnimationMirror, channel: int, frames: list[int]) -> list:
    """Channel ``channel`` of ``animation`` at the samples ``frames`` with the mirrored
    joints in, as Vt arrays of the attribute type ``type_name`` (Vt's component order).
    Built frame by frame in one (K, n) buffer of its dtype, which each Vt array copies
    (a frame stays in cache): the animation's values as read, the direct joints'
    sources' values times their signs (exact: a sign change), the composed joints'
    values cast."""
    array_type, dtype = _VT_ARRAYS[type_name]
    quaternion = type_name.startswith("quat")
    source = animation.source[channel]
    written = np.asarray(animation.written, dtype=np.int64)
    split = len(animation.direct_rows)
    direct, rows, placed = written[:split], animation.direct_rows, written[split:]
    sign = np.empty(source.shape[-1], dtype=dtype)
    if split:
        _vt_order(sign, np.asarray(animation.signs[channel]), quaternion)
    composed = (animation.translations, animation.rotations, animation.scales)[channel]
    buffer = np.empty(source.shape[1:], dtype=dtype)
    sources = np.empty((split, source.shape[-1]), dtype=dtype)
    in_order = np.empty((len(placed), source.shape[-1]), dtype=dtype)
    row = np.dtype((np.void, buffer.itemsize * buffer.shape[-1]))  # a joint's n values as one item: whole rows copied
    buffer_rows, source_rows, placed_rows = (a.view(row)[:, 0] for a in (buffer, sources, in_order))
    arrays = []
    for k in frames:
        buffer[...] = source[k]
        if split:
            np.take(buffer_rows, rows, out=source_rows)  # the sources' values, read before any is replaced
            np.multiply(sources, sign, out=sources)
            buffer_rows[direct] = source_rows
        if len(placed):
            _vt_order(in_order, composed[k], quaternion)
            buffer_rows[placed] = placed_rows
        arrays.append(array_type.FromNumpy(buffer))
    return arrays


def _channel_edits(type_name: str, authored: set, animation: AnimationMirror,
                   channel: int) -> list[tuple[float | None, object]]:
    """The ``(time, Vt array)`` values to author for channel ``channel`` on an
    attribute of type ``type_name`` with the time samples ``authored``, keeping its
    shape of data: at each of its time samples (the animation's times hold them all),
    or a default for an attribute without samples unless its mirrored values vary over
    time (then a sample at every time); ``None`` is the default time (:func:`_vt_arrays`)."""
    times = animation.times
    if times == [None]:
        return [(None, _vt_arrays(type_name, animation, channel, [0])[0])]
    if authored:
        frames = [k for k, t in enumerate(times) if float(t) in authored]
    else:
        mirrored = animation.mirrored(channel)
        if np.abs(mirrored - mirrored[:1]).max(initial=0.0) <= 1e-9:
            return [(None, _vt_arrays(type_name, animation, channel, [0])[0])]
        frames = list(range(len(times)))
    return [(float(times[k]), value) for k, value in zip(frames, _vt_arrays(type_name, animation, channel, frames))]


def _edit_spec(attr: Usd.Attribute) -> Sdf.AttributeSpec:
    """The spec of ``attr`` in its stage's edit target (created as an ``over`` when
    missing)."""
    target = attr.GetStage().GetEditTarget()
    path = target.MapToSpecPath(attr.GetPath())
    layer = target.GetLayer()
    spec = layer.GetAttributeAtPath(path)
    if spec is None:
        spec = Sdf.AttributeSpec(Sdf.CreatePrimInLayer(layer, path.GetPrimPath()), path.name, attr.GetTypeName())
    return spec


def write_skeleton(stage: Usd.Stage, skel, result: SkeletonMirror) -> int:
    """Author ``result`` on ``stage`` (an edit session's stage) for ``skel``; returns
    the number of animation samples written.

    The animation's values go straight into the edit layer's specs, one Vt array per
    attribute and time, in one ``Sdf.ChangeBlock``: the attribute's every time sample
    is rewritten, so the edit layer's track is complete without copying weaker
    layers' samples first (what :func:`usd_xform.edits.set_value` would do)."""
    from usd_xform.edits import set_value  # (only a write needs the edits: not the check's asymmetric-pair)

    skeleton = UsdSkel.Skeleton(stage.GetPrimAtPath(skel.path))
    if result.bind is not None:
        set_value(skeleton.GetBindTransformsAttr(), _matrix_array(result.bind))
    if result.rest is not None:
        set_value(skeleton.GetRestTransformsAttr(), _matrix_array(result.rest))
    anim_result, anim = result.animation, skel.animation
    if anim_result is None or not anim_result.written:
        return 0
    animation = UsdSkel.Animation(stage.GetPrimAtPath(anim.path))
    attrs = (animation.CreateTranslationsAttr(), animation.CreateRotationsAttr(), animation.CreateScalesAttr())
    channels = [(_edit_spec(attr), str(attr.GetTypeName()), set(attr.GetTimeSamples())) for attr in attrs]
    samples = 0
    with Sdf.ChangeBlock():
        for channel, (spec, type_name, authored) in enumerate(channels):  # one channel's buffer at a time
            values = _channel_edits(type_name, authored, anim_result, channel)
            for time, value in values:
                if time is None:
                    spec.default = value
                else:
                    spec.layer.SetTimeSample(spec.path, time, value)
            samples = max(samples, len(values))
    return samples
