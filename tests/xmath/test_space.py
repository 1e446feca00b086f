"""Inverses and local <-> world, against Gf and UsdGeom.XformCache."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom

from usd_xform.xmath import (
    affine_inverse,
    depths_from_parents,
    local_from_world,
    matrix_from_euler,
    world_from_local,
    worlds_from_locals,
)

from .usd_oracle import author_stack


def random_affine(rng, shape=()):
    M = np.zeros(shape + (4, 4))
    M[..., :3, :3] = matrix_from_euler(rng.uniform(-180, 180, shape + (3,))) * rng.uniform(
        0.3, 3.0, shape + (3, 1)
    )
    M[..., :3, :3] += rng.normal(scale=0.2, size=shape + (3, 3))
    M[..., 3, :3] = rng.uniform(-100, 100, shape + (3,))
    M[..., 3, 3] = 1.0
    return M


def test_affine_inverse_matches_gf():
    rng = np.random.default_rng(6)
    M = random_affine(rng, (50,))
    projective = random_affine(rng, (10,))
    projective[:, :3, 3] = rng.normal(scale=0.1, size=(10, 3))
    for batch in (M, projective):
        inv = affine_inverse(batch)
        for m, ours in zip(batch, inv):
            expected = np.array(Gf.Matrix4d(m.tolist()).GetInverse())
            np.testing.assert_allclose(ours, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
        np.testing.assert_allclose(inv @ batch, np.broadcast_to(np.eye(4), batch.shape), atol=1e-12)


def test_singular_matrices_give_non_finite_results_without_raising():
    M = np.stack([np.eye(4), np.diag([1.0, 0.0, 1.0, 1.0]), np.diag([1.0, 1.0, 1.0, 1.0])])
    M[2, :, 3] = [0.0, 0.0, 0.0, 0.0]  # projective and singular
    inv = affine_inverse(M)
    np.testing.assert_array_equal(inv[0], np.eye(4))
    assert not np.all(np.isfinite(inv[1]))
    assert not np.all(np.isfinite(inv[2]))


def test_local_world_round_trip_and_convention():
    rng = np.random.default_rng(12)
    local, parent = random_affine(rng, (3, 4)), random_affine(rng, (3, 4))
    world = world_from_local(local, parent)
    np.testing.assert_allclose(world, local @ parent)
    np.testing.assert_allclose(local_from_world(world, parent), local, atol=1e-11)
    # Broadcasting one parent over many children.
    assert local_from_world(world, parent[0, 0]).shape == (3, 4, 4, 4)


def build_hierarchy(rng, count=120):
    """A random stage hierarchy of Xforms (some with !resetXformStack!), parents first."""
    stage = Usd.Stage.CreateInMemory()
    paths, parents, resets = [], [], []
    for n in range(count):
        parent = int(rng.integers(-1, n)) if n else -1
        path = (paths[parent] if parent >= 0 else "") + f"/N{n}"
        reset = bool(n and rng.random() < 0.1)
        ops = [
            ("translate", rng.uniform(-5, 5, 3), "double", "", False),
            ("rotateZXY", rng.uniform(-180, 180, 3), "float", "", False),
            ("scale", rng.uniform(0.5, 2.0, 3), "double", "", False),
        ]
        author_stack(stage, path, ops, reset=reset)
        paths.append(path)
        parents.append(parent)
        resets.append(reset)
    return stage, paths, np.array(parents), np.array(resets)


def test_worlds_from_locals_matches_xform_cache():
    rng = np.random.default_rng(13)
    stage, paths, parents, resets = build_hierarchy(rng)
    prims = [stage.GetPrimAtPath(p) for p in paths]
    locals_ = np.array([np.array(UsdGeom.Xformable(p).GetLocalTransformation()) for p in prims])
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    expected = np.array([np.array(cache.GetLocalToWorldTransform(p)) for p in prims])
    worlds = worlds_from_locals(locals_, parents, resets)
    scale = np.abs(expected).max(axis=(1, 2), keepdims=True)
    np.testing.assert_allclose(worlds / scale, expected / scale, rtol=0, atol=1e-12)
    assert np.any(resets) and np.max(depths_from_parents(parents)) >= 3
    # Without resets every prim composes with its parent.
    plain = worlds_from_locals(locals_, parents)
    child = int(np.flatnonzero(resets)[0])
    np.testing.assert_allclose(plain[child], locals_[child] @ plain[parents[child]])


def test_a_level_wider_than_one_matmul_is_exact():
    """A level of more nodes than :func:`worlds_from_locals` multiplies at once (it
    splits them) gives each node its own product, bit for bit; resets among them too."""
    from usd_xform.xmath._space import _LEVEL_CHUNK

    rng = np.random.default_rng(5)
    n = 2 * _LEVEL_CHUNK + 7
    locals_ = np.tile(np.eye(4), (n + 2, 1, 1))
    locals_[:, :3, :3] = rng.normal(size=(n + 2, 3, 3))
    locals_[:, 3, :3] = rng.normal(size=(n + 2, 3))
    parents = np.concatenate([[-1, 0], rng.integers(0, 2, size=n)])  # two levels: 0, then 1, then n nodes
    resets = np.zeros(n + 2, dtype=bool)
    resets[rng.choice(np.arange(2, n + 2), 100, replace=False)] = True
    worlds = worlds_from_locals(locals_, parents, resets)
    top = np.stack([locals_[0], locals_[1] @ locals_[0]])
    expected = np.where(resets[2:, None, None], locals_[2:], locals_[2:] @ top[parents[2:]])
    assert np.array_equal(worlds[2:], expected)


def test_depths_and_ordering_errors():
    np.testing.assert_array_equal(depths_from_parents([-1, 0, 1, 0, -1, 4, 2]), [0, 1, 2, 1, 0, 1, 3])
    with pytest.raises(ValueError, match=r"parent_index\[1\] = 2"):
        depths_from_parents([-1, 2, 0])
    with pytest.raises(ValueError, match="locals must have shape"):
        worlds_from_locals(np.zeros((3, 4, 4)), [-1, 0])
    assert worlds_from_locals(np.zeros((0, 4, 4)), []).shape == (0, 4, 4)


def test_depths_of_deep_and_wide_trees_match_a_sequential_walk():
    rng = np.random.default_rng(14)
    n = 3000
    trees = {
        "chain": np.arange(n) - 1,
        "random": np.array([-1] + [int(rng.integers(0, i)) for i in range(1, n)]),
        "near": np.array([-1] + [int(rng.integers(max(0, i - 5), i)) for i in range(1, n)]),
    }
    for parents in trees.values():
        expected = np.zeros(n, dtype=int)
        for i, p in enumerate(parents):
            expected[i] = 0 if p < 0 else expected[p] + 1
        np.testing.assert_array_equal(depths_from_parents(parents), expected)
