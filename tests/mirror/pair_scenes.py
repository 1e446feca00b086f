"""Generated scenes for asymmetric-pair by cause: a physics-style robot (bodies with
capsule, sphere, cube, cone and mesh geoms), a set of model assets placed by hand, and
rigs with defects planted on one side.

A :class:`Scene` is prims by path with their *world* matrices, built left side first and
mirrored onto the right with the independent reference of :mod:`tests.mirror.rigs`
(``symmetric`` convention, plane yz at 0), then edited; :meth:`Scene.write` authors the
locals (``world @ inv(parent world)``) as one ``xformOp:transform`` each and checks
usd-core's world matrices against what was meant.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pxr import Gf, Kind, Sdf, Usd, UsdGeom

from .rigs import random_rotations, reference_mirror, world_matrices

PLANE, MODE = "yz", "symmetric"


def turn(axis: int, degrees: float) -> np.ndarray:
    """A 4x4 row-vector turn about a local axis (0, 1, 2 = X, Y, Z); ``turn(a, d) @ M``
    turns frame ``M`` about its own axis ``a``."""
    r = np.eye(4)
    i, j = [k for k in range(3) if k != axis]
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    r[i, i], r[i, j], r[j, i], r[j, j] = c, s, -s, c
    return r


@dataclass
class Prim:
    type_name: str
    world: np.ndarray
    axis: str | None = None
    kind: str | None = None


@dataclass
class Scene:
    prims: dict = field(default_factory=dict)  # path -> Prim, parents first

    def add(self, path: str, type_name: str, world: np.ndarray, axis: str | None = None, kind: str | None = None):
        self.prims[path] = Prim(type_name, np.array(world, dtype=np.float64), axis, kind)

    def add_pair(self, left_path: str, type_name: str, world: np.ndarray, axis: str | None = None,
                 kind: str | None = None) -> tuple[str, str]:
        """``left_path`` (with ``left``/``Left``/``L`` tokens) and its mirror image."""
        right_path = left_path.replace("left", "right").replace("Left", "Right").replace("L/", "R/")
        right_path = right_path[:-1] + "R" if right_path.endswith("L") else right_path
        self.add(left_path, type_name, world, axis, kind)
        self.add(right_path, type_name, reference_mirror(world, PLANE, MODE), axis, kind)
        return left_path, right_path

    def move(self, path: str, by: np.ndarray, subtree: bool = True) -> None:
        """Pre-multiply ``path``'s world by ``by`` (a local turn / offset); with
        ``subtree``, its descendants move with it (their locals kept)."""
        old = self.prims[path].world
        new = by @ old
        change = np.linalg.inv(old) @ new  # world-space change: descendants' worlds @ change
        self.prims[path].world = new
        if subtree:
            for other, prim in self.prims.items():
                if other.startswith(path + "/"):
                    prim.world = prim.world @ change

    def shift(self, path: str, offset, subtree: bool = True) -> None:
        """Translate ``path`` by ``offset`` in the scene's space (descendants with it)."""
        by = np.eye(4)
        by[3, :3] = offset
        old = self.prims[path].world
        self.move(path, old @ by @ np.linalg.inv(old), subtree)

    def parents_first(self) -> "Scene":
        """Order the prims by depth (``add_pair`` adds each right prim beside its left one)."""
        self.prims = dict(sorted(self.prims.items(), key=lambda item: item[0].count("/")))
        return self

    def write(self, path: Path) -> Path:
        stage = Usd.Stage.CreateNew(str(path))
        UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
        for prim_path, prim in self.prims.items():
            usd_prim = stage.DefinePrim(prim_path, prim.type_name)
            if prim.axis:
                usd_prim.CreateAttribute("axis", Sdf.ValueTypeNames.Token).Set(prim.axis)
            if prim.kind:
                Usd.ModelAPI(usd_prim).SetKind(prim.kind)
            parent = self._parent(prim_path)
            local = prim.world @ np.linalg.inv(self.prims[parent].world) if parent else prim.world
            UsdGeom.Xformable(usd_prim).AddTransformOp().Set(Gf.Matrix4d(*local.ravel().tolist()))
        stage.GetRootLayer().Save()
        paths = list(self.prims)
        np.testing.assert_allclose(world_matrices(path, paths), [self.prims[p].world for p in paths], atol=1e-9)
        return path

    def _parent(self, path: str) -> str | None:
        up = path.rsplit("/", 1)[0]
        while up and up not in self.prims:
            up = up.rsplit("/", 1)[0]
        return up or None


def frame(rng, position) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = random_rotations(rng, 1)[0]
    m[3, :3] = position
    return m


def robot(seed: int = 0) -> Scene:
    """A symmetric robot (size about 2): a center torso; per side an arm chain
    (upper_arm, lower_arm, hand) and a leg chain (thigh, shin, foot) of body Xforms at
    random frames, each body holding a geom: capsules with ``axis = "X"`` on the arm,
    a sphere on the hand (with a mesh finger below it), a ``Cylinder_1`` (axis Y) on the
    thigh, a cone (axis X) on the shin, a cube on the foot: 13 pairs."""
    rng = np.random.default_rng(seed)
    scene = Scene()
    scene.add("/Robot", "Xform", np.eye(4))
    scene.add("/Robot/torso", "Xform", np.eye(4) @ _at([0, 0, 1.0]))
    chains = {
        "arm": (["upper_arm", "lower_arm", "hand"], [[0.3, 0.0, 1.4], [0.6, 0.05, 1.2], [0.85, 0.1, 1.0]]),
        "leg": (["thigh", "shin", "foot"], [[0.15, 0.0, 0.8], [0.2, 0.05, 0.45], [0.22, 0.1, 0.05]]),
    }
    geoms = {"upper_arm": ("Capsule", "X"), "lower_arm": ("Capsule", "X"), "hand": ("Sphere", None),
             "thigh": ("Cylinder_1", "Y"), "shin": ("Cone", "X"), "foot": ("Cube", None)}
    for names, positions in chains.values():
        parent = "/Robot/torso"
        for name, position in zip(names, positions):
            body = f"{parent}/left_{name}"
            scene.add_pair(body, "Xform", frame(rng, position))
            type_name, axis = geoms[name]
            scene.add_pair(f"{body}/left_{name}_geom", type_name, frame(rng, np.add(position, [0.02, 0.01, -0.03])), axis)
            parent = body
    scene.add_pair("/Robot/torso/left_upper_arm/left_lower_arm/left_hand/left_hand_geom/left_finger", "Mesh",
                   frame(rng, [0.9, 0.12, 0.95]))
    return scene.parents_first()


def _at(position) -> np.ndarray:
    m = np.eye(4)
    m[3, :3] = position
    return m


def chain_rig(shift: float) -> Scene:
    """Three single pairs (eyes, ears, shoulder pads) beside a chain of four (upper arm,
    lower arm, hand, finger), whose right top is moved ``shift`` along X with the three
    below it: the chain's pairs outnumber the good ones."""
    rng = np.random.default_rng(5)
    scene = Scene()
    scene.add("/Rig", "Xform", np.eye(4))
    scene.add("/Rig/torso", "Xform", _at([0, 0, 1.0]))
    for name, position in (("eye", [0.05, 0.1, 1.7]), ("ear", [0.09, 0.0, 1.65]), ("pad", [0.25, 0.0, 1.45])):
        scene.add_pair(f"/Rig/torso/left_{name}", "Xform", frame(rng, position))
    body = "/Rig/torso"
    for name, position in (("upper_arm", [0.3, 0, 1.4]), ("lower_arm", [0.6, 0, 1.2]), ("hand", [0.85, 0, 1]),
                           ("finger", [0.95, 0, 0.95])):
        body = f"{body}/left_{name}"
        scene.add_pair(body, "Xform", frame(rng, position))
    scene.parents_first()
    scene.shift("/Rig/torso/right_upper_arm", [shift, 0.0, 0.0])
    return scene


def chess_set(kinds: bool = True, off: float = 0.003) -> Scene:
    """A set (assembly) with a board, rooks, knights and bishops (components) placed left
    and right by hand, ``RookR`` ``off`` along X away from the mirror image of ``RookL``
    (the set's size, the diagonal of its prims' positions, is 0.78); each piece holds a
    ``geo`` mesh.  Without ``kinds``, the same prims as
    plain Xforms (a rig)."""
    scene = Scene()
    kind = (lambda k: k) if kinds else (lambda k: None)
    scene.add("/Set", "Xform", np.eye(4), kind=kind(Kind.Tokens.assembly))
    scene.add("/Set/Board", "Xform", np.eye(4), kind=kind(Kind.Tokens.component))
    for name, x in (("Rook", 0.35), ("Knight", 0.25), ("Bishop", 0.15)):
        piece = turn(2, 30.0) @ _at([x, 0.35, 0.0])
        scene.add_pair(f"/Set/{name}L", "Xform", piece, kind=kind(Kind.Tokens.component))
        scene.add_pair(f"/Set/{name}L/geo", "Mesh", turn(0, 90.0) @ piece)
    right = "/Set/RookR"
    scene.parents_first()
    scene.shift(right, [off, 0.0, 0.0])
    return scene
