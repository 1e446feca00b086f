"""UsdSkel skeletons and their bound animations as numpy arrays.

Conventions (UsdSkel's): ``joints`` are path tokens (``"Hips/Spine"``); a joint's
parent is its nearest ancestor path that is a joint (``Hips/xform3/Toe`` hangs under
``Hips`` when ``Hips/xform3`` is not a joint, as ``UsdSkel.Topology`` has it), and a
joint with no joint among its ancestors is a root (``parent_index`` -1).  ``bindTransforms`` are skeleton-space
(``bind[j]`` maps joint ``j``'s frame to the skeleton prim's space), ``restTransforms``
are joint-local (``skel_space[j] = rest[j] @ skel_space[parent[j]]``).  A
SkelAnimation's joint-local transform is ``scale @ rotate @ translate`` (row vectors),
its quaternions ``(w, x, y, z)`` exactly as authored (quatf, not normalized).

Malformed data (missing attributes, arrays of the wrong length, an invalid joint
topology) is reported in ``issues`` with one line each, never raised: the arrays are
then filled with identity values (zero translation, unit quaternion, unit scale,
identity matrix) so that their shapes always hold.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pxr import Usd, UsdGeom, UsdSkel

from usd_xform.read.opening import captured_diagnostics
from usd_xform.xmath import worlds_from_locals

__all__ = ["AnimationData", "SkeletonData", "read_skeletons"]

_IDENTITY_QUATERNION = np.array([1.0, 0.0, 0.0, 0.0])


@dataclass(eq=False)
class AnimationData:
    """A SkelAnimation as bound to one skeleton.

    Attributes
    ----------
    path : str
        The SkelAnimation prim.
    joints : list of str
        The animation's own joint tokens (K of them, any subset/order of the skeleton's).
    joint_index : ndarray, shape (K,) int64
        Row of each animation joint in the skeleton's ``joints``; -1 where the skeleton
        has no such joint.
    times : ndarray, shape (T,) float64
        Sorted union of the time samples of translations, rotations and scales.
    translations, scales : ndarray, shape (T, K, 3) float64
    rotations : ndarray, shape (T, K, 4) float64
        ``(w, x, y, z)`` as authored.
    valid : ndarray, shape (T,) bool
        False at a time where some array is missing or of the wrong length (and was
        filled with identity values).
    default_translations, default_scales : ndarray, shape (K, 3), or None
    default_rotations : ndarray, shape (K, 4), or None
        The values at the default time (None where not authored).
    issues : list of str
    """

    path: str
    joints: list[str]
    joint_index: np.ndarray
    times: np.ndarray
    translations: np.ndarray
    rotations: np.ndarray
    scales: np.ndarray
    valid: np.ndarray
    default_translations: np.ndarray | None
    default_rotations: np.ndarray | None
    default_scales: np.ndarray | None
    issues: list[str] = field(default_factory=list)


@dataclass(eq=False)
class SkeletonData:
    """One UsdSkel.Skeleton.

    Attributes
    ----------
    path : str
    prim : Usd.Prim
    joints : list of str
        Joint path tokens (J of them).
    parent_index : ndarray, shape (J,) int64
        Row of the nearest ancestor joint; -1 for a root (no ancestor path is a joint).
    bind : ndarray, shape (J, 4, 4) float64
        ``bindTransforms``: skeleton space.
    rest : ndarray, shape (J, 4, 4) float64
        ``restTransforms``: joint-local.
    animation : AnimationData or None
        The bound SkelAnimation (``skel:animationSource``, as ``UsdSkel.SkeletonQuery``
        resolves it).
    parent : str or None
        Path of the nearest Xformable ancestor of the skeleton prim.
    world : ndarray, shape (4, 4) float64
        The skeleton prim's local-to-world matrix at the default time: joint world
        matrices are ``skel_space[j] @ world``.
    issues : list of str
    """

    path: str
    prim: Usd.Prim = field(repr=False)
    joints: list[str]
    parent_index: np.ndarray
    bind: np.ndarray
    rest: np.ndarray
    animation: AnimationData | None
    parent: str | None
    world: np.ndarray
    issues: list[str] = field(default_factory=list)

    def joint_locals(self, time: float | None = None, at_rest: bool = False) -> np.ndarray:
        """Joint-local matrices, shape (J, 4, 4), as ``UsdSkel.SkeletonQuery.ComputeJointLocalTransforms``.

        Parameters
        ----------
        time : float, optional
            One of ``animation.times``, or None for the animation's default values.
        at_rest : bool
            The rest pose (``rest``) whatever the animation.

        Joints the animation does not drive keep their rest transform; without an
        animation, or where its arrays are missing or short at ``time``, the result is
        the rest pose (as usd-core).  Animated joints are ``scale @ rotate @ translate``
        computed in float32 from the quatf, as usd-core does (``GfMatrix3f(quat)``, no
        normalization), so that the result matches it exactly.

        Raises
        ------
        ValueError
            ``time`` is not one of the animation's sample times.
        """
        local = self.rest.copy()
        anim = self.animation
        if at_rest or anim is None:
            return local
        if time is None:
            channels = (anim.default_translations, anim.default_rotations, anim.default_scales)
            if any(c is None for c in channels):
                return local
        else:
            k = int(np.searchsorted(anim.times, time))
            if k >= len(anim.times) or anim.times[k] != time:
                raise ValueError(f"{self.path}: {time:g} is not a sample time of {anim.path}")
            if not anim.valid[k]:
                return local
            channels = (anim.translations[k], anim.rotations[k], anim.scales[k])
        driven = anim.joint_index >= 0
        local[anim.joint_index[driven]] = _skel_local_matrices(*(c[driven] for c in channels))
        return local

    def joint_skel_transforms(self, time: float | None = None, at_rest: bool = False) -> np.ndarray:
        """Skeleton-space joint matrices, shape (J, 4, 4), as ``ComputeJointSkelTransforms``:
        ``skel[j] = local[j] @ skel[parent_index[j]]`` (see :meth:`joint_locals`)."""
        return worlds_from_locals(self.joint_locals(time, at_rest), self.parent_index)


def _skel_local_matrices(translations: np.ndarray, rotations: np.ndarray, scales: np.ndarray) -> np.ndarray:
    """``UsdSkelMakeTransforms``: (K, 4, 4) float64 from (K, 3), (K, 4) wxyz, (K, 3),
    with the rotation and scale product in float32 like usd-core."""
    w, x, y, z = np.moveaxis(rotations.astype(np.float32), -1, 0)
    one, two = np.float32(1.0), np.float32(2.0)
    R = np.empty(rotations.shape[:-1] + (3, 3), dtype=np.float32)
    R[..., 0, 0] = one - two * (y * y + z * z)
    R[..., 0, 1] = two * (x * y + z * w)
    R[..., 0, 2] = two * (z * x - y * w)
    R[..., 1, 0] = two * (x * y - z * w)
    R[..., 1, 1] = one - two * (z * z + x * x)
    R[..., 1, 2] = two * (y * z + x * w)
    R[..., 2, 0] = two * (z * x + y * w)
    R[..., 2, 1] = two * (y * z - x * w)
    R[..., 2, 2] = one - two * (y * y + x * x)
    M = np.zeros(rotations.shape[:-1] + (4, 4))
    M[..., :3, :3] = scales.astype(np.float32)[..., :, None] * R
    M[..., 3, :3] = translations
    M[..., 3, 3] = 1.0
    return M


def _matrices(attribute: Usd.Attribute, count: int, what: str, where: str, issues: list[str]) -> np.ndarray:
    """A matrix4d[] attribute as (count, 4, 4), identity-filled and reported if missing/short."""
    value = attribute.Get() if attribute else None
    out = np.broadcast_to(np.eye(4), (count, 4, 4)).copy()
    if value is None:
        if count:
            issues.append(f"{where}: {what} not authored ({count} joints)")
        return out
    array = np.asarray(value, dtype=np.float64).reshape(-1, 4, 4)
    if len(array) != count:
        issues.append(f"{where}: {what} has {len(array)} entries for {count} joints")
    out[: min(count, len(array))] = array[:count]
    return out


def _channel(attribute: Usd.Attribute, codes: list[Usd.TimeCode | float], count: int, width: int,
             fill: np.ndarray) -> tuple[np.ndarray, list[int | None]]:
    """One animation array at each time as (T, count, width), identity-filled where
    absent or short, with the authored lengths (None: no value at that time)."""
    query = Usd.AttributeQuery(attribute) if attribute else None
    out = np.empty((len(codes), count, width))
    out[...] = fill
    lengths: list[int | None] = []
    for k, code in enumerate(codes):
        value = query.Get(code) if query else None
        if value is None:
            lengths.append(None)
            continue
        array = np.asarray(value, dtype=np.float64).reshape(-1, width)
        n = min(count, len(array))
        out[k, :n] = array[:n, [3, 0, 1, 2]] if width == 4 else array[:n]  # Gf quats are (x, y, z, w)
        lengths.append(len(array))
    return out, lengths


_CHANNELS = (  # attribute getter, width, identity value, name
    ("GetTranslationsAttr", 3, np.zeros(3), "translations"),
    ("GetRotationsAttr", 4, _IDENTITY_QUATERNION, "rotations"),
    ("GetScalesAttr", 3, np.ones(3), "scales"),
)


def _read_animation(prim: Usd.Prim, skeleton_joints: list[str]) -> AnimationData:
    anim = UsdSkel.Animation(prim)
    where = prim.GetPath().pathString
    issues: list[str] = []
    joints = [str(j) for j in (anim.GetJointsAttr().Get() or [])]
    if not joints:
        issues.append(f"{where}: SkelAnimation has no joints")
    rows = {joint: i for i, joint in enumerate(skeleton_joints)}
    joint_index = np.array([rows.get(j, -1) for j in joints], dtype=np.int64)
    if (joint_index < 0).any():
        missing = [j for j, i in zip(joints, joint_index) if i < 0]
        issues.append(f"{where}: {len(missing)} animation joints are not in the skeleton (e.g. {missing[0]!r})")
    attributes = [getattr(anim, getter)() for getter, *_ in _CHANNELS]
    times = sorted({t for a in attributes if a for t in a.GetTimeSamples()})
    count = len(joints)

    defaults = []
    stacked = []
    valid = np.ones(len(times), dtype=bool)
    for attribute, (_, width, fill, name) in zip(attributes, _CHANNELS):
        default, (length,) = _channel(attribute, [Usd.TimeCode.Default()], count, width, fill)
        defaults.append(None if length is None else default[0])
        if length is not None and length != count:
            issues.append(f"{where}: {name} has {length} entries for {count} joints at the default time")
        if length is None and not (attribute and attribute.GetNumTimeSamples()):
            issues.append(f"{where}: {name} not authored")
        values, lengths = _channel(attribute, times, count, width, fill)
        short = [(t, n) for t, n in zip(times, lengths) if n is not None and n != count]
        if short:
            issues.append(f"{where}: {name} has {short[0][1]} entries for {count} joints at time {short[0][0]:g}"
                          + (f" (and {len(short) - 1} more times)" if len(short) > 1 else ""))
        valid &= np.array([n == count for n in lengths], dtype=bool).reshape(len(times))
        stacked.append(values)
    return AnimationData(
        path=where,
        joints=joints,
        joint_index=joint_index,
        times=np.array(times, dtype=np.float64),
        translations=stacked[0],
        rotations=stacked[1],
        scales=stacked[2],
        valid=valid,
        default_translations=defaults[0],
        default_rotations=defaults[1],
        default_scales=defaults[2],
        issues=issues,
    )


def _nearest_xformable(prim: Usd.Prim) -> Usd.Prim | None:
    parent = prim.GetParent()
    while parent and not parent.IsPseudoRoot():
        if parent.IsA(UsdGeom.Xformable):
            return parent
        parent = parent.GetParent()
    return None


def read_skeletons(stage: Usd.Stage) -> list[SkeletonData]:
    """Every UsdSkel.Skeleton of ``stage`` (instance proxies included), in stage order.

    Parameters
    ----------
    stage : Usd.Stage

    Returns
    -------
    list of SkeletonData
        Agrees with ``UsdSkel.Cache().GetSkelQuery(skel)``: ``rest`` with
        ``ComputeJointLocalTransforms(atRest=True)``, ``bind`` with
        ``GetJointWorldBindTransforms``, and the animation's components with
        ``ComputeJointLocalTransforms`` at every sample.
    """
    skeletons = []
    skel_cache = UsdSkel.Cache()
    xform_cache = UsdGeom.XformCache()
    with captured_diagnostics():
        for prim in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()):
            if prim.IsA(UsdSkel.Skeleton):
                skeletons.append(_read_skeleton(prim, skel_cache, xform_cache))
    return skeletons


def _read_skeleton(prim: Usd.Prim, skel_cache: UsdSkel.Cache, xform_cache: UsdGeom.XformCache) -> SkeletonData:
    skeleton = UsdSkel.Skeleton(prim)
    where = prim.GetPath().pathString
    issues: list[str] = []
    joints = [str(j) for j in (skeleton.GetJointsAttr().Get() or [])]
    if not joints:
        issues.append(f"{where}: Skeleton has no joints")
    topology = UsdSkel.Topology(joints)
    ok, reason = topology.Validate()
    if not ok:
        issues.append(f"{where}: invalid joint topology: {' '.join(reason.split())}")
    parent_index = np.asarray(topology.GetParentIndices(), dtype=np.int64).reshape(len(joints))

    bind = _matrices(skeleton.GetBindTransformsAttr(), len(joints), "bindTransforms", where, issues)
    rest = _matrices(skeleton.GetRestTransformsAttr(), len(joints), "restTransforms", where, issues)

    query = skel_cache.GetSkelQuery(skeleton)
    anim_query = query.GetAnimQuery() if query else None
    animation = _read_animation(anim_query.GetPrim(), joints) if anim_query else None
    parent = _nearest_xformable(prim)
    return SkeletonData(
        path=where,
        prim=prim,
        joints=joints,
        parent_index=parent_index,
        bind=bind,
        rest=rest,
        animation=animation,
        parent=parent.GetPath().pathString if parent else None,
        world=np.array(xform_cache.GetLocalToWorldTransform(prim), dtype=np.float64),
        issues=issues,
    )
