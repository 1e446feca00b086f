"""Pairing benchmark: left/right pairing by name and by mirrored position, in process,
next to a baseline timed in the same run (building the path -> index dict and splitting
every path: the least any pairing by path does).

Names: ``--pairs`` left/right pairs (``2 * pairs`` paths, default 500,000 pairs) under
``G<g>/`` groups with a nested child per pair, in the usual styles (``LeftArm``,
``arm_l``, ``L_arm``, ``LEye``, ``leg_joint_L_1``) and a tenth of the paths without a
side, timed through ``pair_by_name`` (prefilter included) and through ``find_pairs``
without the geometric fallback (what ``asymmetric-pair`` runs on an Xform stage).

Rigs: ``--rig`` joints (default 20,000) named as ``bench_mirror.py --skeleton`` names
them (a root and chains of ten joints a side, ``root/Left<b>_0/Left<b>_1/...``) and as
the Xform rig of ``bench_scale.py`` (``World/G<g>/Left<i>``, ``World/G<g>/Right<i>``),
each through ``find_pairs`` without the geometric fallback (what ``mirror`` runs on them).

Positions: ``--geometric`` unnamed pairs (default 20,000) as chains of 4 under a center
root (a grid of chains on each side of x = 0), the second body of each chain with
coincident ``collisions``/``visuals`` children, paired by ``find_pairs`` on the plane
yz; "cross" counts ``collisions`` paired with ``visuals`` (must be 0).

    python bench/bench_pairing.py
    python bench/bench_pairing.py --pairs 100000 --geometric 5000
    python bench/bench_pairing.py --pairs 0 --geometric 0 --rig 20000   # the mirror rows' names
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

STYLES = (("Left{}", "Right{}"), ("{}_l", "{}_r"), ("L_{}", "R_{}"), ("L{}", "R{}"), ("{}_joint_L_1", "{}_joint_R_1"))


def name_paths(pairs: int) -> list[str]:
    """``2 * pairs`` sided paths (a parent and a child per pair) plus a tenth unsided."""
    paths = []
    for i in range(pairs // 2):
        left, right = STYLES[i % len(STYLES)]
        group = f"G{i // 1000}"
        for template in (left, right):
            body = f"{group}/{template.format(f'Arm{i}')}"
            paths += [body, f"{body}/{template.format('Hand')}"]
    paths += [f"G{i // 1000}/Spine{i}" for i in range(len(paths) // 10)]
    return paths


def skeleton_paths(joints: int, chain: int = 10) -> list[str]:
    """Joint paths of ``bench_mirror.py --skeleton``: a root and chains of ``chain`` a side."""
    paths = ["root"]
    for b in range(max(1, joints // (2 * chain))):
        for side in ("Left", "Right"):
            joint = "root"
            for k in range(chain):
                joint = f"{joint}/{side}{b}_{k}"
                paths.append(joint)
    return paths


def xform_rig_paths(count: int, group: int = 1000) -> list[str]:
    """Prim paths below the root of ``bench_scale.py``'s stage: ``count // 2`` pairs in groups."""
    paths = ["World"]
    for i in range(count // 2):
        if i % (group // 2) == 0:
            paths.append(f"World/G{i // (group // 2)}")
        paths += [f"World/G{i // (group // 2)}/{side}{i}" for side in ("Left", "Right")]
    return paths


def _parents(paths: list[str]) -> np.ndarray:
    index = {p: i for i, p in enumerate(paths)}
    return np.array([index.get(p.rpartition("/")[0], -1) for p in paths])


def geometric_rig(pairs: int) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Unnamed chains mirrored through x = 0: paths, parent_index (N,), positions (N, 3)."""
    rng = np.random.default_rng(0)
    paths, parents, positions = ["root"], [-1], [np.zeros(3)]
    chains = max(1, pairs // 6)  # 4 bodies per chain side and their two coincident copies
    for c in range(chains):
        base = [40.0 + 20.0 * (c % 30), 20.0 * (c // 30 % 30), 20.0 * (c // 900)]  # a grid of chains
        chain = np.cumsum(rng.uniform(0.5, 2.0, size=(4, 3)), axis=0) + base
        for sign, tag in ((1.0, "a"), (-1.0, "b")):
            parent, name = 0, "root"
            for k, point in enumerate(chain):
                name = f"{name}/{tag}{c}_{k}"
                paths.append(name)
                parents.append(parent)
                positions.append(point * [sign, 1.0, 1.0])
                parent = len(paths) - 1
                if k == 1:
                    for copy in ("collisions", "visuals"):
                        paths.append(f"{name}/{copy}")
                        parents.append(parent)
                        positions.append(point * [sign, 1.0, 1.0])
    return paths, np.array(parents), np.array(positions)


def _timed(fn, runs: int = 1):
    """CPU seconds of ``fn`` (steadier than wall time on a loaded machine; the best of
    ``runs``) and its result."""
    best = None
    for _ in range(runs):
        start = time.process_time()
        result = fn()
        seconds = time.process_time() - start
        best = seconds if best is None else min(best, seconds)
    return best, result


def _baseline(paths: list[str]) -> float:
    """The least any pairing by path does: the path -> index dict and every path split."""
    return _timed(lambda: ({p: i for i, p in enumerate(paths)}, [p.rpartition("/") for p in paths]), 3)[0]


def _names_only(label: str, paths: list[str]) -> tuple:
    """``find_pairs`` of ``paths`` on the plane yz without the geometric fallback (best of 3)."""
    from usd_xform.mirror.naming import BUILTIN_PATTERNS
    from usd_xform.mirror.pairing import find_pairs

    matrices, parent_index = np.tile(np.eye(4), (len(paths), 1, 1)), _parents(paths)
    seconds, pairing = _timed(
        lambda: find_pairs(paths, parent_index, matrices, BUILTIN_PATTERNS, plane="yz", geometric=False), 3
    )
    return label, len(paths), seconds, len(pairing.pairs), _baseline(paths)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pairs", type=int, default=500_000)
    parser.add_argument("--geometric", type=int, default=20_000)
    parser.add_argument("--rig", type=int, default=20_000, help="joints of the skeleton and Xform rig name sets")
    args = parser.parse_args()

    import usd_xform  # printed: which tree's code is timed
    from usd_xform.mirror.naming import BUILTIN_PATTERNS, pair_by_name
    from usd_xform.mirror.pairing import find_pairs

    print(f"usd_xform from {os.path.dirname(usd_xform.__file__)}; load average {os.getloadavg()[0]:.2f} (1 min)")

    paths = name_paths(args.pairs)
    baseline = _baseline(paths)
    rows = [("baseline: index + split", len(paths), baseline, None, baseline)]
    if args.pairs:
        seconds, named = _timed(lambda: pair_by_name(paths, BUILTIN_PATTERNS))
        rows.append(("pair_by_name", len(paths), seconds, len(named), baseline))
        rows.append(_names_only("find_pairs, names only", paths))
    for name, rig in (("skeleton chains", skeleton_paths(args.rig)), ("Xform rig", xform_rig_paths(args.rig))):
        if args.rig:
            rig_baseline = _baseline(rig)
            rows.append((f"{name}: index + split", len(rig), rig_baseline, None, rig_baseline))
            rows.append(_names_only(f"{name}: find_pairs", rig))
    if args.geometric:
        gpaths, gparents, gpositions = geometric_rig(args.geometric)
        gm = np.tile(np.eye(4), (len(gpaths), 1, 1))
        gm[:, 3, :3] = gpositions
        seconds, pairing = _timed(lambda: find_pairs(gpaths, gparents, gm, BUILTIN_PATTERNS, plane="yz"))
        leaf = [p.rsplit("/", 1)[-1] for p in gpaths]
        cross = sum(leaf[p.left] != leaf[p.right] and leaf[p.left] in ("collisions", "visuals") for p in pairing.pairs)
        rows.append(("find_pairs, geometric", len(gpaths), seconds, f"{len(pairing.pairs)} ({cross} cross)",
                     _baseline(gpaths)))
    print(f"{'phase (x its own index + split)':34} {'paths':>9} {'CPU s':>9} {'x baseline':>10} {'pairs':>16}")
    for name, count, seconds, found, base in rows:
        ratio = seconds / max(base, 1e-9)
        print(f"{name:34} {count:9d} {seconds:9.3f} {ratio:10.2f} {'' if found is None else found:>16}")
    print(f"load average {os.getloadavg()[0]:.2f} (1 min) after the phases")


if __name__ == "__main__":
    main()
