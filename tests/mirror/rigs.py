"""Synthetic symmetric rigs written with usd-core, and an independent reference of the
four mirror conventions (straight from docs: P reflects the plane's normal axis, F
negates the two other axes), so tests do not check the library against itself."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

from usd_xform.read.skeletons import prefix_parents as parents_of  # each path's nearest ancestor among them
from usd_xform.xmath import decompose_matrix

AXIS = {"yz": 0, "xz": 1, "xy": 2}

#: (left, right) name templates, one per naming style.
STYLES = {
    "Left/Right": ("Left{}", "Right{}"),
    "mixamorig": ("mixamorig_Left{}", "mixamorig_Right{}"),
    "left_": ("left_{}", "right_{}"),
    "_left": ("{}_left", "{}_right"),
    "L_": ("L_{}", "R_{}"),
    "l_": ("l_{}", "r_{}"),
    "_L": ("{}_L", "{}_R"),
    "_l": ("{}_l", "{}_r"),
    "_L_": ("{}_L_1", "{}_R_1"),
    "Lf/Rt": ("Lf{}", "Rt{}"),
    "L/R": ("L{}", "R{}"),
    "armL": ("{}L", "{}R"),
}


def reference_mirror(M: np.ndarray, plane: str, mode: str, offset: float = 0.0) -> np.ndarray:
    """The four conventions of DESIGN.md on (..., 4, 4) row-vector matrices."""
    M = np.asarray(M, dtype=np.float64)
    a = AXIS[plane]
    P = np.eye(3)
    P[a, a] = -1
    F = -P
    A = M[..., :3, :3]
    upper = {
        "behavior": F @ P @ A @ P,
        "orientation": A,
        "symmetric": P @ A @ P,
        "reflection": A @ P,
    }[mode]
    out = np.array(M, copy=True)
    out[..., :3, :3] = upper
    out[..., 3, a] = 2 * offset - M[..., 3, a]
    return out


def random_rotations(rng, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    # Row-vector rotation matrix of the unit quaternion (w, x, y, z) (= Gf.Matrix3d(Gf.Quatd)).
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)], -1),
            np.stack([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)], -1),
            np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


def frames(rng, positions: np.ndarray, scale: float = 1.0) -> np.ndarray:
    out = np.tile(np.eye(4), (len(positions), 1, 1))
    out[:, :3, :3] = random_rotations(rng, len(positions)) * scale
    out[:, 3, :3] = positions
    return out


class Layout:
    """Joint/prim names of a small biped: a spine, a head, two arms of three and two
    legs of two; ``left``/``right`` are the paired indices."""

    CHAIN = {"Shoulder": None, "Arm": "Shoulder", "Hand": "Arm", "UpLeg": None, "Leg": "UpLeg"}

    def __init__(self, style: str = "Left/Right"):
        lt, rt = STYLES[style]
        self.names = ["Hips", "Hips/Spine", "Hips/Spine/Head"]
        self.parents = [-1, 0, 1]
        self.left, self.right = [], []
        for template, bucket in ((lt, self.left), (rt, self.right)):
            index = {}
            for part, parent in self.CHAIN.items():
                base = (self.names[index[parent]] if parent else ("Hips/Spine" if part == "Shoulder" else "Hips"))
                index[part] = len(self.names)
                self.names.append(f"{base}/{template.format(part)}")
                self.parents.append(self.names.index(base))
                bucket.append(index[part])
        self.parents = np.array(self.parents)
        self.center = [0, 1, 2]

    def positions(self, rng, plane: str, offset: float) -> np.ndarray:
        """Center joints on the plane, left joints on its positive side, right mirrored."""
        a = AXIS[plane]
        pos = rng.normal(size=(len(self.names), 3)) * 4
        pos[self.center, a] = offset
        pos[self.left, a] = offset + 2 + np.abs(pos[self.left, a])
        pos[self.right] = pos[self.left]
        pos[self.right, a] = 2 * offset - pos[self.left, a]
        return pos

    def symmetric(self, rng, plane: str, mode: str, offset: float, scale: float = 1.0) -> np.ndarray:
        """Space matrices (N, 4, 4): random frames, right = mirrored left."""
        m = frames(rng, self.positions(rng, plane, offset), scale)
        m[self.right] = reference_mirror(m[self.left], plane, mode, offset)
        return m


def locals_from_spaces(spaces: np.ndarray, parents: np.ndarray) -> np.ndarray:
    out = np.array(spaces, copy=True)
    for i, p in enumerate(parents):
        if p >= 0:
            out[..., i, :, :] = spaces[..., i, :, :] @ np.linalg.inv(spaces[..., p, :, :])
    return out


def _trs(local: np.ndarray):
    """UsdSkel's decomposition (scale @ rotate @ translate, positive scale)."""
    t, q, s = [], [], []
    for m in local:
        translate, rotate, scale = UsdSkel.DecomposeTransform(Gf.Matrix4d(*m.ravel().tolist()))
        t.append(translate), q.append(rotate), s.append(scale)
    return Vt.Vec3fArray(t), Vt.QuatfArray(q), Vt.Vec3hArray(s)


def write_skeleton_rig(
    path: Path,
    layout: Layout,
    bind: np.ndarray,
    rest_spaces: np.ndarray,
    anim_locals: np.ndarray | None = None,
    times=(0.0, 1.0, 2.0),
    anim_joints=None,
) -> str:
    """A SkelRoot ``/Rig`` with Skeleton ``/Rig/Skel`` (and SkelAnimation ``/Rig/Skel/Anim``
    driving ``anim_joints``, default all but the head, in reverse order); returns the
    skeleton path."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdSkel.Root.Define(stage, "/Rig")
    skel = UsdSkel.Skeleton.Define(stage, "/Rig/Skel")
    skel.CreateJointsAttr(layout.names)
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(bind)))
    rest = locals_from_spaces(rest_spaces, layout.parents)
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(rest)))
    if anim_locals is not None:
        joints = list(anim_joints if anim_joints is not None else [i for i in range(len(layout.names)) if i != 2][::-1])
        anim = UsdSkel.Animation.Define(stage, "/Rig/Skel/Anim")
        anim.CreateJointsAttr([layout.names[j] for j in joints])
        ta, ra, sa = anim.CreateTranslationsAttr(), anim.CreateRotationsAttr(), anim.CreateScalesAttr()
        for t, local in zip(times, anim_locals):
            tv, qv, sv = _trs(local[joints])
            ta.Set(tv, t), ra.Set(qv, t), sa.Set(sv, t)
        UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    stage.GetRootLayer().Save()
    return "/Rig/Skel"


def skel_query(path: Path, skel_path: str = "/Rig/Skel"):
    stage = Usd.Stage.Open(str(path))
    cache = UsdSkel.Cache()
    cache.Populate(UsdSkel.Root(stage.GetPrimAtPath(skel_path.rsplit("/", 1)[0])), Usd.TraverseInstanceProxies())
    return stage, cache.GetSkelQuery(UsdSkel.Skeleton(stage.GetPrimAtPath(skel_path)))


def skel_spaces(query, time=None, at_rest=False) -> np.ndarray:
    """usd-core's skeleton-space joint transforms (the oracle), shape (J, 4, 4)."""
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    return np.array(query.ComputeJointSkelTransforms(code, at_rest), dtype=np.float64)


# -- Xform hierarchies --------------------------------------------------------------

#: Op stacks used round-robin for the rig's prims (shape preserved by mirroring).
STACKS = ("trs", "orient", "matrix", "trs_zxy")


def _author_ops(prim, kind: str, local: np.ndarray, time=None):
    """Author ``local`` (4x4 without shear) with op stack ``kind``: ``matrix`` (one
    transform op), ``orient`` (translate, orient, scale), ``trs``/``trs_zxy``
    (translate, rotateXYZ/rotateZXY, scale)."""
    xf = UsdGeom.Xformable(prim)
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    ops = xf.GetOrderedXformOps()
    if kind == "matrix":
        op = ops[0] if ops else xf.AddTransformOp()
        op.Set(Gf.Matrix4d(*local.ravel().tolist()), code)
        return
    order = "ZXY" if kind == "trs_zxy" else "XYZ"
    parts = decompose_matrix(local, order=order)
    if not ops:
        double = UsdGeom.XformOp.PrecisionDouble
        rotate = {"orient": xf.AddOrientOp, "trs_zxy": xf.AddRotateZXYOp, "trs": xf.AddRotateXYZOp}[kind]
        ops = [xf.AddTranslateOp(double), rotate(double), xf.AddScaleOp(double)]
    ops[0].Set(Gf.Vec3d(*parts.translate), code)
    if kind == "orient":
        w, x, y, z = parts.quaternion
        ops[1].Set(Gf.Quatd(w, Gf.Vec3d(x, y, z)), code)
    else:
        ops[1].Set(Gf.Vec3d(*parts.euler), code)
    ops[2].Set(Gf.Vec3d(*parts.scale), code)


def write_xform_rig(path: Path, layout: Layout, spaces_by_time: dict, root_world: np.ndarray | None = None) -> dict:
    """Xforms ``/World/Root/<joint path>`` with world matrices ``spaces @ root_world``
    per time (key None = default only); returns {joint index: prim path}."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.Xform.Define(stage, "/World")
    root = UsdGeom.Xform.Define(stage, "/World/Root")
    root_world = np.eye(4) if root_world is None else root_world
    _author_ops(root.GetPrim(), "matrix", root_world)
    prims = {}
    for i, name in enumerate(layout.names):
        prims[i] = f"/World/Root/{name}"
        UsdGeom.Xform.Define(stage, prims[i])
    for time, spaces in spaces_by_time.items():
        local = locals_from_spaces(spaces, layout.parents)
        for i in range(len(layout.names)):
            _author_ops(stage.GetPrimAtPath(prims[i]), STACKS[i % len(STACKS)], local[i], time)
    stage.GetRootLayer().Save()
    for time, spaces in spaces_by_time.items():  # the stage says what we meant
        np.testing.assert_allclose(world_matrices(path, list(prims.values()), time), spaces @ root_world, atol=1e-9)
    return prims


def world_matrices(path: Path, prims: list[str], time=None) -> np.ndarray:
    """usd-core's world matrices (the oracle), shape (len(prims), 4, 4)."""
    stage = Usd.Stage.Open(str(path))
    cache = UsdGeom.XformCache(Usd.TimeCode.Default() if time is None else Usd.TimeCode(time))
    return np.array([np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath(p))) for p in prims])


def op_orders(path: Path, prims: list[str]) -> list[list[str]]:
    stage = Usd.Stage.Open(str(path))
    return [list(UsdGeom.Xformable(stage.GetPrimAtPath(p)).GetXformOpOrderAttr().Get() or []) for p in prims]


def sdf_value(path: Path, prim: str, attr: str):
    return Sdf.Layer.FindOrOpen(str(path)).GetAttributeAtPath(f"{prim}.{attr}")


# -- robots as simulators publish them ----------------------------------------------

#: A body's coincident copies: (left name, right name) of each part.
COPIES = (("collisions", "collisions"), ("visuals", "visuals"))


class Robot:
    """A simulated robot's bodies and, below each body, coincident parts (a URDF or
    MJCF import's ``collisions`` and ``visuals`` copies, or named geoms), each part
    with a ``mesh`` below it at an offset of the part's own.

    ``base`` (on the plane) holds the limbs; a limb is ``(left names, right names,
    left positions (K, 3))`` and optionally its own parts, a chain of K bodies per
    side, the right side at the positions mirrored through the plane xz.  With ``scoped`` the parts are untyped
    prims (not Xformable): only their meshes are, right below the body.  On the right
    side the parts are defined in reverse order, so that pairing by index order would
    cross them.

    Attributes
    ----------
    names : list of str
        The Xformables' paths below the rig root, parents first.
    parents : ndarray of int
    left, right : list of int
        The indices that must pair, ``left[k]`` with ``right[k]``.
    center : list of int
    """

    def __init__(self, limbs, parts=COPIES, scoped: bool = False):
        self.names = ["base"]
        self.left, self.right, self.center = [], [], [0]
        self._positions = {0: np.zeros(3)}  # body index -> position
        self._offset = {}  # mesh index -> part number (its offset from the body)
        for lefts, rights, positions, *own in limbs:
            limb_parts = own[0] if own else parts
            added = []
            for side, chain in ((0, lefts), (1, rights)):
                parent, indices = 0, {}
                for k, name in enumerate(chain):
                    body = self._add(f"{self.names[parent]}/{name}")
                    indices[("body", k)] = body
                    self._positions[body] = np.asarray(positions[k], dtype=np.float64)
                    numbered = list(enumerate(limb_parts))
                    for number, names in numbered if side == 0 else numbered[::-1]:
                        part = f"{self.names[body]}/{names[side]}"
                        if not scoped:
                            indices[("part", k, number)] = self._add(part)
                        indices[("mesh", k, number)] = self._add(f"{part}/mesh")
                        self._offset[indices[("mesh", k, number)]] = number
                    parent = body
                added.append(indices)
            for key, i in added[0].items():
                self.left.append(i)
                self.right.append(added[1][key])
        self.parents = np.array(parents_of(self.names))

    def _add(self, name: str) -> int:
        self.names.append(name)
        return len(self.names) - 1

    def spaces(self, rng, mode: str = "symmetric") -> np.ndarray:
        """Space matrices (N, 4, 4), the right side mirrored through the plane xz:
        random body frames, each part coincident with its body, each mesh at its
        part's own offset."""
        m = np.tile(np.eye(4), (len(self.names), 1, 1))
        offsets = frames(rng, rng.normal(size=(max(self._offset.values(), default=0) + 1, 3)) * 0.05)
        for i in sorted(self.left + self.center):  # parents first
            if i in self._positions:
                m[i] = frames(rng, self._positions[i][None])[0]
            else:
                offset = offsets[self._offset[i]] if i in self._offset else np.eye(4)
                m[i] = offset @ m[int(self.parents[i])]
        m[self.right] = reference_mirror(m[self.left], "xz", mode)
        return m

