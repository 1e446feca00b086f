"""Batched xmath against per-matrix usd-core (Gf) loops, measured in the same run.

    .venv/bin/python bench/bench_math.py [N]

Prints microseconds per matrix for each operation, batched numpy vs a Python loop of
the equivalent Gf calls (timed on a subset of at most 20,000 matrices), and the ratio.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from pxr import Gf

from usd_xform.xmath import (
    affine_inverse,
    compose_matrix,
    decompose_matrix,
    euler_from_matrix,
    matrix_metrics,
    worlds_from_locals,
)

ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]
AXES = [Gf.Vec3d.XAxis(), Gf.Vec3d.YAxis(), Gf.Vec3d.ZAxis()]


def per_matrix_us(fn, count: int, repeat: int = 3) -> float:
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best / count * 1e6


def gf_metrics(matrices) -> None:
    for m in matrices:
        m.GetDeterminant3()
        m.IsRightHanded()
        rows = [m.GetRow3(i) for i in range(3)]
        max(
            abs(Gf.Dot(a, b)) / (a.GetLength() * b.GetLength())
            for a, b in ((rows[0], rows[1]), (rows[0], rows[2]), (rows[1], rows[2]))
        )


def gf_decompose(matrices) -> None:
    # The same outputs as decompose_matrix: translate, scale/shear factors, rotation
    # as quaternion and as euler angles in one order.
    for m in matrices:
        m.Factor()
        m.ExtractTranslation()
        rotation = m.ExtractRotation()
        rotation.GetQuat()
        rotation.Decompose(*AXES[::-1])


def gf_euler(matrices) -> None:
    for m in matrices:
        rotation = m.ExtractRotation()
        for order in ORDERS:
            rotation.Decompose(*(AXES["XYZ".index(c)] for c in reversed(order)))


def gf_inverse(matrices) -> None:
    for m in matrices:
        m.GetInverse()


def gf_worlds(matrices, parents) -> None:
    worlds = []
    for m, p in zip(matrices, parents):
        worlds.append(m * worlds[p] if p >= 0 else m)


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100_000
    rng = np.random.default_rng(0)
    M = compose_matrix(
        rng.normal(scale=10, size=(n, 3)),
        rng.uniform(-180, 180, (n, 3)),
        scale=rng.uniform(0.5, 2.0, (n, 3)),
        shear=rng.normal(scale=0.05, size=(n, 3)),
    )
    # A random recursive tree (each prim under any earlier one): depth ~ln(N), like stages.
    parents = np.array([-1] + [int(rng.integers(0, i)) for i in range(1, n)])
    rotations = decompose_matrix(M).rotation
    k = min(n, 20_000)
    gf = [Gf.Matrix4d(m.tolist()) for m in M[:k]]
    cases = [
        ("matrix_metrics", lambda: matrix_metrics(M), lambda: gf_metrics(gf)),
        ("decompose_matrix", lambda: decompose_matrix(M), lambda: gf_decompose(gf)),
        (
            "euler, six orders",
            lambda: [euler_from_matrix(rotations, o) for o in ORDERS],
            lambda: gf_euler(gf),
        ),
        ("affine_inverse", lambda: affine_inverse(M), lambda: gf_inverse(gf)),
        ("worlds_from_locals", lambda: worlds_from_locals(M, parents), lambda: gf_worlds(gf, parents[:k])),
    ]
    print(f"N = {n:,} matrices (Gf loop timed on {k:,}); microseconds per matrix")
    print(f"{'operation':<22}{'batched':>10}{'Gf loop':>10}{'ratio':>9}")
    for name, batched, loop in cases:
        ours, theirs = per_matrix_us(batched, n), per_matrix_us(loop, k, repeat=1)
        print(f"{name:<22}{ours:>10.3f}{theirs:>10.3f}{theirs / ours:>8.1f}x")


if __name__ == "__main__":
    main()
