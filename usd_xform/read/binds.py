"""``primvars:skel:geomBindTransform`` of skinned prims as numpy.

UsdSkel skins only the prims below a ``SkelRoot``, so the skinned prims are looked for
there only: one ``HasAttribute`` per prim below a SkelRoot (a stage without SkelRoots
costs nothing), not per prim of the stage.  The attribute is a world-space matrix
(row vectors, as every USD matrix): the prim's world transform when it was bound.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from pxr import Gf, Usd, Vt

from usd_xform.read.opening import captured_diagnostics

__all__ = ["GEOM_BIND_TRANSFORM", "GeomBinds", "read_geom_binds"]

GEOM_BIND_TRANSFORM = "primvars:skel:geomBindTransform"


@dataclass(frozen=True)
class GeomBinds:
    """Every authored geomBindTransform value, one row per (prim, time).

    Attributes
    ----------
    prims : list of str
        The skinned prim's path per row; rows of one prim are contiguous.
    time : ndarray, shape (R,) float64
        NaN for the default value, then the time samples in order.
    matrices : ndarray, shape (R, 4, 4) float64
        As authored (values of another type than ``matrix4d`` are skipped).
    skinned : int
        Prims with the attribute authored.
    """

    prims: list[str]
    time: np.ndarray
    matrices: np.ndarray
    skinned: int

    def __len__(self) -> int:
        return len(self.prims)


def _below(roots: Iterable[Usd.Prim]) -> Iterable[Usd.Prim]:
    """Every prim below ``roots`` (instance proxies included), each once: a SkelRoot
    inside another is walked with the outer one."""
    walked: list[str] = []
    for root in roots:
        path = root.GetPath().pathString
        if any(path.startswith(outer + "/") for outer in walked):
            continue
        walked.append(path)
        yield from Usd.PrimRange(root, Usd.TraverseInstanceProxies())


def read_geom_binds(stage: Usd.Stage, skel_roots: Iterable[Usd.Prim]) -> GeomBinds:
    """The geomBindTransforms of the prims below ``skel_roots``
    (``StageXforms.skel_root_prims``): the default value where authored, and every
    time sample.  Agrees with ``Usd.Attribute.Get`` of the attribute."""
    prims: list[str] = []
    times: list[float] = []
    values: list[Gf.Matrix4d] = []
    skinned = 0
    default = Usd.TimeCode.Default()
    with captured_diagnostics():
        for prim in _below(skel_roots):
            if not prim.HasAttribute(GEOM_BIND_TRANSFORM):
                continue
            attr = prim.GetAttribute(GEOM_BIND_TRANSFORM)
            if not attr.HasAuthoredValue():
                continue
            skinned += 1
            path = prim.GetPath().pathString
            for t, code in [(np.nan, default), *((t, Usd.TimeCode(t)) for t in attr.GetTimeSamples())]:
                value = attr.Get(code)
                if isinstance(value, Gf.Matrix4d):
                    prims.append(path)
                    times.append(t)
                    values.append(value)
    matrices = np.asarray(Vt.Matrix4dArray(values)).reshape(-1, 4, 4).astype(np.float64)
    return GeomBinds(prims, np.array(times, dtype=np.float64), matrices, skinned)
