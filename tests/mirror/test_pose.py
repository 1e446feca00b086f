"""repose: targets moved to wanted space matrices, everything else keeps its local."""

from __future__ import annotations

import numpy as np

from usd_xform.mirror.pose import mirror_targets, repose
from usd_xform.xmath import worlds_from_locals

from .rigs import frames


def test_repose_on_random_forests_with_a_batch_of_samples():
    rng = np.random.default_rng(13)
    for _ in range(20):
        n = int(rng.integers(1, 12))
        parents = np.array([int(rng.integers(-1, i)) if i else -1 for i in range(n)])
        local = np.stack([frames(rng, rng.normal(size=(n, 3)), scale=float(rng.uniform(0.5, 2))) for _ in range(3)])
        wanted = np.stack([frames(rng, rng.normal(size=(n, 3))) for _ in range(3)])
        is_target = rng.random(n) < 0.5
        spaces, new_local = repose(local, parents, wanted, is_target)
        for t in range(3):
            np.testing.assert_allclose(spaces[t], worlds_from_locals(new_local[t], parents), atol=1e-10)
        np.testing.assert_allclose(spaces[:, is_target], wanted[:, is_target], atol=1e-10)
        np.testing.assert_array_equal(new_local[:, ~is_target], local[:, ~is_target])
        assert (new_local[..., :, 3] == (0, 0, 0, 1)).all()


def test_repose_roots_hang_under_root_parent_and_swaps_read_originals():
    rng = np.random.default_rng(14)
    local = frames(rng, rng.normal(size=(2, 3)))
    outer = frames(rng, rng.normal(size=(2, 3)))
    wanted = frames(rng, rng.normal(size=(2, 3)))
    spaces, new_local = repose(local, np.array([-1, 0]), wanted, np.array([True, False]), outer)
    np.testing.assert_allclose(new_local[0] @ outer[0], wanted[0], atol=1e-12)
    np.testing.assert_allclose(spaces[1], local[1] @ wanted[0], atol=1e-12)
    m = frames(rng, rng.normal(size=(2, 3)))
    swapped = mirror_targets(m, np.array([0, 1]), np.array([1, 0]), lambda x: x * 2)
    np.testing.assert_allclose(swapped, m[::-1] * 2)
