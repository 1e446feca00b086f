"""The math on real files: every Xformable of the corpus, against usd-core."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Usd, UsdGeom, UsdSkel

from tests.conftest import corpus_params
from usd_xform.xmath import (
    compose_matrix,
    compose_ops,
    decompose_matrix,
    matrix_metrics,
    op_matrix,
    worlds_from_locals,
)

from .usd_oracle import OpType, to_numpy

pytestmark = pytest.mark.corpus


def xformables(stage):
    prims = [p for p in stage.Traverse(Usd.TraverseInstanceProxies()) if p.IsA(UsdGeom.Xformable)]
    index = {p.GetPath(): n for n, p in enumerate(prims)}
    parents = []
    for prim in prims:
        parent = prim.GetParent()
        while parent and parent.GetPath() not in index and not parent.IsPseudoRoot():
            parent = parent.GetParent()
        parents.append(index.get(parent.GetPath(), -1) if parent else -1)
    return prims, np.array(parents, dtype=int)


def times_of(ops):
    times = sorted({t for op in ops for t in op.GetTimeSamples()})
    return [Usd.TimeCode.Default()] + [Usd.TimeCode(t) for t in times]


def relative(a, b):
    return np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b)))


@pytest.mark.parametrize("path", corpus_params())
def test_op_stacks_locals_worlds_and_decompositions_agree_with_usd(path):
    stage = Usd.Stage.Open(str(path))
    prims, parents = xformables(stage)
    locals_, resets = [], []
    for prim in prims:
        xformable = UsdGeom.Xformable(prim)
        ops = xformable.GetOrderedXformOps()
        tokens = [op.GetOpName() for op in ops]
        for time in times_of(ops):
            matrices = []
            for op in ops:
                value = op.Get(time)
                if value is None:  # no value: usd-core's GetOpTransform is the identity
                    matrices.append(np.eye(4))
                    continue
                op_type = OpType.GetOpTypeToken(op.GetOpType())
                matrices.append(op_matrix(op_type, to_numpy(value), inverse=op.IsInverseOp()))
            expected = np.array(xformable.GetLocalTransformation(time))
            assert relative(compose_ops(matrices, tokens), expected) < 1e-12, (prim.GetPath(), time)
        locals_.append(np.array(xformable.GetLocalTransformation()))
        resets.append(xformable.GetResetXformStack())
    if not prims:
        return
    locals_ = np.array(locals_)
    cache = UsdGeom.XformCache()
    expected = np.array([np.array(cache.GetLocalToWorldTransform(p)) for p in prims])
    worlds = worlds_from_locals(locals_, parents, np.array(resets))
    for n in range(len(prims)):
        assert relative(worlds[n], expected[n]) < 1e-12, prims[n].GetPath()

    # Decompositions of every real local and world recompose (non-singular affine ones).
    for M in (locals_, worlds):
        d = decompose_matrix(M)
        ok = ~d.singular & ~d.projective & ~d.non_finite
        recomposed = compose_matrix(d.translate, rotation=d.rotation, scale=d.scale, shear=d.shear)
        for n in np.flatnonzero(ok):
            assert relative(recomposed[n], M[n]) < 1e-12
        np.testing.assert_allclose(
            matrix_metrics(M).determinant, np.linalg.det(M[:, :3, :3]), rtol=1e-10, atol=1e-12
        )


@pytest.mark.parametrize("path", corpus_params())
def test_skeleton_bind_and_rest_transforms_recompose(path):
    stage = Usd.Stage.Open(str(path))
    for prim in stage.Traverse():
        if not prim.IsA(UsdSkel.Skeleton):
            continue
        skel = UsdSkel.Skeleton(prim)
        for attr in (skel.GetBindTransformsAttr(), skel.GetRestTransformsAttr()):
            value = attr.Get()
            if not value:
                continue
            M = np.array(value, dtype=np.float64)
            d = decompose_matrix(M)
            assert not d.projective.any()
            recomposed = compose_matrix(d.translate, d.euler, scale=d.scale, shear=d.shear)
            for n in np.flatnonzero(~d.singular):
                assert relative(recomposed[n], M[n]) < 1e-12
            # The reflection rule: negative determinants, and only those, get sx < 0.
            np.testing.assert_array_equal(d.scale[:, 0] < 0, matrix_metrics(M).determinant < 0)
