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
from pxr import Usd, UsdSkel, Vt

from usd_xform.conventions import MirrorMode, Plane
from usd_xform.mirror.pose import mirror_targets, repose
from usd_xform.xmath import compose_matrix, decompose_matrix, mirror_matrix, worlds_from_locals


def skel_space_reference(skel) -> np.ndarray:
    """The skeleton-space matrices that pairing and fitting measure, shape (J, 4, 4):
    ``bindTransforms`` when authored, else the rest pose composed to skeleton space."""
    if skel.bind is not None and len(skel.bind) == len(skel.joints):
        return np.asarray(skel.bind, dtype=np.float64)
    return worlds_from_locals(np.asarray(skel.rest, dtype=np.float64), skel.parent_index)


def _mirror(plane: Plane, mode: MirrorMode, offset: float):
    return lambda m: mirror_matrix(m, Plane(plane).value, MirrorMode(mode).value, offset)


@dataclass
class AnimationMirror:
    """The mirrored animation arrays (``(T, K, ...)`` in the animation's joint order)."""

    translations: np.ndarray
    rotations: np.ndarray  # (w, x, y, z)
    scales: np.ndarray
    written: list  # animation joint indices (into K) that were mirrored
    not_animated: list  # skeleton joint indices of targets the animation does not drive
    residual: float  # max |compose(t, q, s) - mirrored local| (shear UsdSkel cannot hold)


@dataclass
class SkeletonMirror:
    """New bind (skel space) and rest (local) arrays, shape (J, 4, 4), and the animation."""

    bind: np.ndarray | None
    rest: np.ndarray | None
    rest_space_before: np.ndarray | None
    rest_space_after: np.ndarray | None
    animation: AnimationMirror | None


def _animation_locals(skel, anim) -> np.ndarray:
    """The full local pose per sample, shape (T, J, 4, 4): rest, overridden by the
    animation's joints."""
    times = max(len(anim.times), 1)
    rest = np.asarray(skel.rest, dtype=np.float64)
    local = np.broadcast_to(rest, (times,) + rest.shape).copy()
    index = np.asarray(anim.joint_index, dtype=np.int64)
    valid = index >= 0
    driven = compose_matrix(
        translate=np.asarray(anim.translations, dtype=np.float64).reshape(times, -1, 3),
        quaternion=np.asarray(anim.rotations, dtype=np.float64).reshape(times, -1, 4),
        scale=np.asarray(anim.scales, dtype=np.float64).reshape(times, -1, 3),
    )
    local[:, index[valid]] = driven[:, valid]
    return local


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
    if skel.bind is not None and len(skel.bind) == len(skel.joints):
        bind = mirror_targets(np.asarray(skel.bind, dtype=np.float64), sources, targets, mirror)
    rest = before = after = None
    if skel.rest is not None and len(skel.rest) == len(skel.joints):
        local = np.asarray(skel.rest, dtype=np.float64)
        before = worlds_from_locals(local, parent)
        after, rest = repose(local, parent, mirror_targets(before, sources, targets, mirror), is_target)
    animation = None
    anim = skel.animation
    if anim is not None and rest is not None and len(anim.joint_index):
        local = _animation_locals(skel, anim)
        spaces = np.stack([worlds_from_locals(sample, parent) for sample in local]) if len(local) else local
        _, new_local = repose(local, parent, mirror_targets(spaces, sources, targets, mirror), is_target)
        index = np.asarray(anim.joint_index, dtype=np.int64)
        written = [k for k, j in enumerate(index) if j >= 0 and is_target[j]]
        parts = decompose_matrix(new_local[:, index[written]])
        translations = np.array(anim.translations, dtype=np.float64, copy=True).reshape(len(local), -1, 3)
        rotations = np.array(anim.rotations, dtype=np.float64, copy=True).reshape(len(local), -1, 4)
        scales = np.array(anim.scales, dtype=np.float64, copy=True).reshape(len(local), -1, 3)
        translations[:, written] = parts.translate
        rotations[:, written] = parts.quaternion
        scales[:, written] = parts.scale
        recomposed = compose_matrix(translate=parts.translate, quaternion=parts.quaternion, scale=parts.scale)
        residual = float(np.abs(recomposed - new_local[:, index[written]]).max()) if written else 0.0
        animated = set(index[index >= 0].tolist())
        animation = AnimationMirror(
            translations, rotations, scales, written, [int(t) for t in targets if int(t) not in animated], residual
        )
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


def _write_samples(attr: Usd.Attribute, times: np.ndarray, values: np.ndarray) -> int:
    """Write ``values`` (T, K, n) at ``times`` (T,) keeping the attribute's shape of
    data (time samples vs default); returns the number of values written."""
    authored = set(attr.GetTimeSamples())
    if authored:
        count = 0
        for t, value in zip(times, values):
            if float(t) in authored:
                attr.Set(_vt_array(attr, value), Usd.TimeCode(float(t)))
                count += 1
        return count
    if len(values) and np.allclose(values, values[:1], rtol=0, atol=1e-9):
        attr.Set(_vt_array(attr, values[0]))
        return 1
    for t, value in zip(times, values):
        attr.Set(_vt_array(attr, value), Usd.TimeCode(float(t)))
    return len(values)


def write_skeleton(stage: Usd.Stage, skel, result: SkeletonMirror) -> int:
    """Author ``result`` on ``stage`` (an edit session's stage) for ``skel``; returns
    the number of animation samples written."""
    skeleton = UsdSkel.Skeleton(stage.GetPrimAtPath(skel.path))
    if result.bind is not None:
        skeleton.GetBindTransformsAttr().Set(_matrix_array(result.bind))
    if result.rest is not None:
        skeleton.GetRestTransformsAttr().Set(_matrix_array(result.rest))
    samples = 0
    anim_result, anim = result.animation, skel.animation
    if anim_result is not None and anim_result.written:
        animation = UsdSkel.Animation(stage.GetPrimAtPath(anim.path))
        times = np.asarray(anim.times, dtype=np.float64)
        for attr, values in (
            (animation.GetTranslationsAttr(), anim_result.translations),
            (animation.GetRotationsAttr(), anim_result.rotations),
            (animation.GetScalesAttr(), anim_result.scales),
        ):
            if attr.HasAuthoredValue():
                samples = max(samples, _write_samples(attr, times, values))
    return samples
