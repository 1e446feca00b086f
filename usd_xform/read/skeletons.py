"""UsdSkel skeletons and their bound animations as numpy arrays.

Conventions (UsdSkel's): ``joints`` are path tokens (``"Hips/Spine"``); a joint's
parent is its nearest ancestor path that is a joint (``Hips/xform3/Toe`` hangs under
``Hips`` when ``Hips/xform3`` is not a joint, as ``UsdSkel.Topology`` has it), and a
joint with no joint among its ancestors is a root (``parent_index`` -1).  ``bindTransforms`` are skeleton-space
(``bind[j]`` maps joint ``j``'s frame to the skeleton prim's space), ``restTransforms``
are joint-local (``skel_space[j] = rest[j] @ skel_space[parent[j]]``).  A
SkelAnimation's joint-local transform is ``scale @ rotate @ translate`` (row vectors),
its quaternions ``(w, x, y, z)`` exactly as authored (quatf, not normalized).

Malformed data (missing attributes, arrays of the wrong length or of the wrong value
type, an invalid joint topology) is reported in ``issues`` with one line each, never
raised: the arrays are then filled with identity values (zero translation, unit
quaternion, unit scale, identity matrix) so that their shapes always hold.  The
wrong-length and wrong-type arrays are also in ``array_issues`` as
:class:`ArrayIssue` (prim, attribute, time, measured values), for the checks.
A value is of the right type only when it is the schema's (``matrix4d[]``,
``float3[]``, ``quatf[]``, ``half3[]``, ``token[]``): usd-core reads nothing else
(a ``double3[] translations`` is no animation for it, whatever its values).
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from pxr import Sdf, Usd, UsdGeom, UsdSkel, Vt

from usd_xform.read.opening import captured_diagnostics, token_strings
from usd_xform.xmath import worlds_from_locals

__all__ = ["AnimationData", "ArrayIssue", "SkeletonData", "channel_float64", "read_skeletons"]


@dataclass(frozen=True)
class ArrayIssue:
    """A skeleton or animation array that does not fit its joints.

    Attributes
    ----------
    prim : str
        The Skeleton or SkelAnimation path.
    attr : str
        The attribute (``bindTransforms``, ``rotations``, ...).
    kind : str
        ``"length"`` (an entry count other than the joint count) or ``"type"`` (a
        value of another type than the schema's).
    message : str
        One line, starting with ``prim`` (the same line is in ``issues``).
    time : float or None
        The (first) time sample concerned; None for the default value.
    data : dict
        Measured values: ``entries`` and ``joints`` for a length, ``type`` and
        ``expected`` for a type; ``times`` when more sample times share the problem.
    """

    prim: str
    attr: str
    kind: str
    message: str
    time: float | None = None
    data: dict = field(default_factory=dict)


def _report(issues: list[str], array_issues: list[ArrayIssue], issue: ArrayIssue) -> None:
    issues.append(issue.message)
    array_issues.append(issue)


def _type_name(attribute: Usd.Attribute, value) -> str:
    """The value type the strongest spec of ``attribute`` declares (``token[]``); else
    that of ``value`` as read, or its Python type."""
    for spec in attribute.GetPropertyStack(Usd.TimeCode.Default()):
        if isinstance(spec, Sdf.AttributeSpec) and spec.typeName:
            return str(spec.typeName)
    name = Sdf.GetValueTypeNameForValue(value)
    return str(name) if name else type(value).__name__


def _at(time: float | None, more: int) -> str:
    return "" if time is None else f" at time {time:g}" + (f" (and {more} more times)" if more else "")


def _type_issue(where: str, attribute: Usd.Attribute, value, expected: str, time: float | None = None,
                more: int = 0) -> ArrayIssue:
    attr = attribute.GetName()
    found = _type_name(attribute, value)
    data = {"type": found, "expected": expected} | ({"times": more + 1} if more else {})
    return ArrayIssue(where, attr, "type", f"{where}: {attr} holds a {found} value{_at(time, more)}, not {expected}; "
                      f"usd-core reads it as not authored", time, data)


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
    samples : tuple of 3 ndarrays
        The translations, rotations and scales at ``times`` as read: (T, K, 3) float32,
        (T, K, 4) float32 ``(x, y, z, w)`` (Vt's order) and (T, K, 3) float16, filled
        with identity values where absent or short.
    translations, scales : ndarray, shape (T, K, 3) float64
    rotations : ndarray, shape (T, K, 4) float64
        ``(w, x, y, z)`` as authored: ``samples`` in float64, made on first use.
    valid : ndarray, shape (T,) bool
        False at a time where some array is missing or of the wrong length (and was
        filled with identity values).
    default_translations, default_scales : ndarray, shape (K, 3), or None
    default_rotations : ndarray, shape (K, 4), or None
        The values at the default time (None where not authored or of the wrong type).
    issues : list of str
    array_issues : list of ArrayIssue
        The wrong-length and wrong-type arrays among ``issues``.
    """

    path: str
    joints: list[str]
    joint_index: np.ndarray
    times: np.ndarray
    samples: tuple = field(repr=False)
    valid: np.ndarray
    default_translations: np.ndarray | None
    default_rotations: np.ndarray | None
    default_scales: np.ndarray | None
    issues: list[str] = field(default_factory=list)
    array_issues: list[ArrayIssue] = field(default_factory=list)

    @cached_property
    def translations(self) -> np.ndarray:
        return channel_float64(self.samples[0])

    @cached_property
    def rotations(self) -> np.ndarray:
        return channel_float64(self.samples[1])

    @cached_property
    def scales(self) -> np.ndarray:
        return channel_float64(self.samples[2])


def channel_float64(values: np.ndarray) -> np.ndarray:
    """SkelAnimation values as read (any float dtype): translations or scales (..., 3),
    or Vt's ``(x, y, z, w)`` quaternions (..., 4), in float64 (exact), quaternions
    ``(w, x, y, z)``."""
    if values.shape[-1] != 4:
        return values.astype(np.float64)
    out = np.empty(values.shape, dtype=np.float64)
    out[..., 0], out[..., 1:] = values[..., 3], values[..., :3]
    return out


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
    array_issues : list of ArrayIssue
        The wrong-length and wrong-type arrays among ``issues`` (the animation's are in
        ``animation.array_issues``).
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
    array_issues: list[ArrayIssue] = field(default_factory=list)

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


def _length_issue(where: str, attr: str, entries: int, count: int, time: float | None = None,
                  more: int = 0) -> ArrayIssue:
    data = {"entries": entries, "joints": count} | ({"times": more + 1} if more else {})
    return ArrayIssue(where, attr, "length", f"{where}: {attr} has {entries} entries for {count} joints{_at(time, more)}",
                      time, data)


def _matrices(attribute: Usd.Attribute, count: int, what: str, where: str, issues: list[str],
              array_issues: list[ArrayIssue]) -> np.ndarray:
    """A matrix4d[] attribute as (count, 4, 4), identity-filled and reported if missing,
    of another type or of another length than ``count``."""
    value = attribute.Get() if attribute else None
    out = np.broadcast_to(np.eye(4), (count, 4, 4)).copy()
    if value is None:
        if count:
            issues.append(f"{where}: {what} not authored ({count} joints)")
        return out
    if not isinstance(value, Vt.Matrix4dArray):
        _report(issues, array_issues, _type_issue(where, attribute, value, "matrix4d[]"))
        return out
    if len(value) != count:
        _report(issues, array_issues, _length_issue(where, what, len(value), count))
    n = min(count, len(value))
    if n:
        out[:n] = np.asarray(value[:n] if n < len(value) else value, dtype=np.float64).reshape(n, 4, 4)
    return out


@dataclass(frozen=True)
class _Channel:
    """One SkelAnimation array: schema getter, value class and type name, width, dtype,
    identity (in Vt's component order)."""

    getter: str
    array_type: type
    type_name: str
    width: int
    dtype: type
    fill: np.ndarray
    name: str


_CHANNELS = (
    _Channel("GetTranslationsAttr", Vt.Vec3fArray, "float3[]", 3, np.float32, np.zeros(3), "translations"),
    _Channel("GetRotationsAttr", Vt.QuatfArray, "quatf[]", 4, np.float32, np.array([0.0, 0.0, 0.0, 1.0]), "rotations"),
    _Channel("GetScalesAttr", Vt.Vec3hArray, "half3[]", 3, np.float16, np.ones(3), "scales"),
)


def _channel(attribute: Usd.Attribute, codes: list[Usd.TimeCode | float], count: int,
             channel: _Channel) -> tuple[np.ndarray, list[int | None], list[tuple[int, object]]]:
    """One animation array at each time as read, (T, count, width) of the channel's
    dtype in Vt's component order, identity-filled where absent, short or of the wrong
    type; with the authored lengths (None: no usable value at that time) and the
    ``(time index, value)`` of the wrong-typed values."""
    query = Usd.AttributeQuery(attribute) if attribute else None
    out = np.empty((len(codes), count, channel.width), dtype=channel.dtype)
    lengths: list[int | None] = []
    wrong: list[tuple[int, object]] = []
    for k, code in enumerate(codes):
        value = query.Get(code) if query else None
        if value is not None and not isinstance(value, channel.array_type):
            wrong.append((k, value))
            value = None
        n = 0 if value is None else min(count, len(value))
        if n:
            out[k, :n] = np.asarray(value[:n] if n < len(value) else value).reshape(n, channel.width)
        out[k, n:] = channel.fill
        lengths.append(None if value is None else len(value))
    return out, lengths, wrong


def _read_animation(prim: Usd.Prim, skeleton_joints: list[str], skeleton_tokens: Vt.TokenArray) -> AnimationData:
    """The animation ``prim`` bound to a skeleton of joints ``skeleton_joints`` (as read:
    ``skeleton_tokens``)."""
    anim = UsdSkel.Animation(prim)
    where = prim.GetPath().pathString
    issues: list[str] = []
    array_issues: list[ArrayIssue] = []
    tokens = _joint_tokens(anim.GetJointsAttr(), where, issues, array_issues)
    same = tokens == skeleton_tokens  # the common case: the skeleton's own joints, in its order
    joints = list(skeleton_joints) if same else token_strings(tokens) or []
    if not joints:
        issues.append(f"{where}: SkelAnimation has no joints")
    if same:
        joint_index = np.arange(len(joints), dtype=np.int64)
    else:
        rows = {joint: i for i, joint in enumerate(skeleton_joints)}
        joint_index = np.array([rows.get(j, -1) for j in joints], dtype=np.int64)
    if (joint_index < 0).any():
        missing = [j for j, i in zip(joints, joint_index) if i < 0]
        issues.append(f"{where}: {len(missing)} animation joints are not in the skeleton (e.g. {missing[0]!r})")
    attributes = [getattr(anim, c.getter)() for c in _CHANNELS]
    times = sorted({t for a in attributes if a for t in a.GetTimeSamples()})
    count = len(joints)

    defaults = []
    stacked = []
    valid = np.ones(len(times), dtype=bool)
    for attribute, channel in zip(attributes, _CHANNELS):
        name = channel.name
        default, (length,), wrong_default = _channel(attribute, [Usd.TimeCode.Default()], count, channel)
        defaults.append(None if length is None else channel_float64(default[0]))
        if wrong_default:
            _report(issues, array_issues, _type_issue(where, attribute, wrong_default[0][1], channel.type_name))
        if length is not None and length != count:
            _report(issues, array_issues, ArrayIssue(
                where, name, "length", f"{where}: {name} has {length} entries for {count} joints at the default time",
                None, {"entries": length, "joints": count}))
        if length is None and not wrong_default and not (attribute and attribute.GetNumTimeSamples()):
            issues.append(f"{where}: {name} not authored")
        values, lengths, wrong = _channel(attribute, times, count, channel)
        sampled = bool(attribute and attribute.GetNumTimeSamples())  # else the times hold the default
        if wrong and sampled:
            _report(issues, array_issues, _type_issue(where, attribute, wrong[0][1], channel.type_name,
                                                      times[wrong[0][0]], len(wrong) - 1))
        short = [(t, n) for t, n in zip(times, lengths) if n is not None and n != count]
        if short and sampled:
            _report(issues, array_issues, _length_issue(where, name, short[0][1], count, short[0][0], len(short) - 1))
        valid &= np.array([n == count for n in lengths], dtype=bool).reshape(len(times))
        stacked.append(values)
    return AnimationData(
        path=where,
        joints=joints,
        joint_index=joint_index,
        times=np.array(times, dtype=np.float64),
        samples=tuple(stacked),
        valid=valid,
        default_translations=defaults[0],
        default_rotations=defaults[1],
        default_scales=defaults[2],
        issues=issues,
        array_issues=array_issues,
    )


def _joint_tokens(attribute: Usd.Attribute, where: str, issues: list[str],
                  array_issues: list[ArrayIssue]) -> Vt.TokenArray:
    """The ``joints`` value as read; empty (reported) when it is not a token[]."""
    value = attribute.Get() if attribute else None
    if value is None:
        return Vt.TokenArray()
    if not isinstance(value, Vt.TokenArray):
        _report(issues, array_issues, _type_issue(where, attribute, value, "token[]"))
        return Vt.TokenArray()
    return value


def _nearest_xformable(prim: Usd.Prim) -> Usd.Prim | None:
    parent = prim.GetParent()
    while parent and not parent.IsPseudoRoot():
        if parent.IsA(UsdGeom.Xformable):
            return parent
        parent = parent.GetParent()
    return None


def read_skeletons(stage: Usd.Stage, prims: Iterable[Usd.Prim] | None = None) -> list[SkeletonData]:
    """Every UsdSkel.Skeleton of ``stage`` (instance proxies included), in stage order.

    Parameters
    ----------
    stage : Usd.Stage
    prims : iterable of Usd.Prim, optional
        The Skeleton prims, when already known (``StageXforms.skeleton_prims``: saves
        a traversal of the stage).

    Returns
    -------
    list of SkeletonData
        Agrees with ``UsdSkel.Cache().GetSkelQuery(skel)``: ``rest`` with
        ``ComputeJointLocalTransforms(atRest=True)``, ``bind`` with
        ``GetJointWorldBindTransforms``, and the animation's components with
        ``ComputeJointLocalTransforms`` at every sample.
    """
    skeletons = []
    xform_cache = UsdGeom.XformCache()
    if prims is None:
        prims = (p for p in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies())
                 if p.IsA(UsdSkel.Skeleton))
    with captured_diagnostics():
        for prim in prims:
            skeletons.append(_read_skeleton(prim, xform_cache))
    return skeletons


def _animation_source(prim: Usd.Prim, topology_ok: bool) -> Usd.Prim | None:
    """The SkelAnimation bound to the Skeleton ``prim``, as ``UsdSkel.Cache().GetSkelQuery``
    resolves it: the inherited ``skel:animationSource`` when it targets a SkelAnimation,
    and none for a skeleton whose joint topology is invalid (usd-core has no query for
    it); in an instance, the animation's prim in the prototype.  Read without building
    the query, which composes the topology a second time."""
    if not topology_ok:
        return None
    source = UsdSkel.BindingAPI(prim).GetInheritedAnimationSource()
    if not source or not source.IsA(UsdSkel.Animation):
        return None
    return source.GetPrimInPrototype() if source.IsInstanceProxy() else source  # usd-core's query names the prototype


#: A joint path made of identifiers only (``Hips/Spine``): ``SdfPath`` reads it as a
#: relative prim path whose ancestors are its ``/``-prefixes.
_PLAIN_JOINT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(?:/[A-Za-z_][A-Za-z0-9_]*)*")


def prefix_parents(paths: list[str]) -> list[int]:
    """Each of ``paths``'s nearest ``/``-prefix among them (the last of equal paths),
    -1 for none: ``["A", "A/B/C"] -> [-1, 0]``."""
    row = {path: i for i, path in enumerate(paths)}
    parents = []
    for path in paths:
        prefix = path.rpartition("/")[0]
        while prefix and prefix not in row:
            prefix = prefix.rpartition("/")[0]
        parents.append(row[prefix] if prefix else -1)
    return parents


def _topology(tokens: Vt.TokenArray, joints: list[str]) -> tuple[np.ndarray, bool, str]:
    """``UsdSkel.Topology(tokens)``: parent indices (J,) int64 and ``Validate()``'s
    ``(ok, reason)``.  For joint paths of identifiers only the same rule runs on the
    strings (a joint's parent is its nearest ``/``-prefix that is a joint, the last of
    equal joints; a parent must come before its child), about ten times faster than
    building the ``SdfPath`` of every joint; other paths go to usd-core."""
    if not all(map(_PLAIN_JOINT.fullmatch, joints)):
        topology = UsdSkel.Topology(tokens)  # from the tokens as read: no str -> token conversion
        ok, reason = topology.Validate()
        return np.asarray(topology.GetParentIndices(), dtype=np.int64).reshape(len(joints)), ok, reason
    parent_index = np.array(prefix_parents(joints), dtype=np.int64)
    late = np.flatnonzero(parent_index >= np.arange(len(joints)))
    if not len(late):
        return parent_index, True, ""
    i = int(late[0])  # a joint is never its own parent here: its prefixes are shorter
    return parent_index, False, (f"Joint {i} has mis-ordered parent {parent_index[i]}. Joints are expected to be "
                                 f"ordered with parent joints always coming before children.")


def _read_skeleton(prim: Usd.Prim, xform_cache: UsdGeom.XformCache) -> SkeletonData:
    skeleton = UsdSkel.Skeleton(prim)
    where = prim.GetPath().pathString
    issues: list[str] = []
    array_issues: list[ArrayIssue] = []
    tokens = _joint_tokens(skeleton.GetJointsAttr(), where, issues, array_issues)
    joints = token_strings(tokens) or []
    if not joints:
        issues.append(f"{where}: Skeleton has no joints")
    parent_index, ok, reason = _topology(tokens, joints)
    if not ok:
        issues.append(f"{where}: invalid joint topology: {' '.join(reason.split())}")

    bind = _matrices(skeleton.GetBindTransformsAttr(), len(joints), "bindTransforms", where, issues, array_issues)
    rest = _matrices(skeleton.GetRestTransformsAttr(), len(joints), "restTransforms", where, issues, array_issues)

    source = _animation_source(prim, ok)
    animation = _read_animation(source, joints, tokens) if source else None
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
        array_issues=array_issues,
    )
