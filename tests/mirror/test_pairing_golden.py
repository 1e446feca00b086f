"""Pairing by arrays (hashed paths, node and name ids, parent indices) gives what the
string-keyed pairing of usd-xform 0.1 gave: the pairs, their methods and errors, the
center and unpaired joints, the plane, the sides and masks, on generated hierarchies
with tricky names (sides nested and in several components, center names, repeated
paths, prefixes that are no path, unicode, absolute and relative paths).

``pairing_golden.json`` holds the results of the string-keyed code (commit e9afbe5)
on the hierarchies :func:`_cases` generates, but for case 9's plane: its pairs are
mirrored across yz at 0 with a few far outliers, which moved the old fit (smallest
largest error) to xy at 0.55; the consensus plane finds yz at 0 and, from it, two more
pairs by position; ``python -m tests.mirror.test_pairing_golden``
writes it anew (only after a deliberate change of what pairs)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from usd_xform.mirror.naming import BUILTIN_PATTERNS, PathSides, patterns_for
from usd_xform.mirror.pairing import find_pairs
from usd_xform.read.skeletons import prefix_parents

GOLDEN = Path(__file__).with_name("pairing_golden.json")

SIDES = [("Left", "Right"), ("left", "right"), ("LEFT", "RIGHT"), ("L", "R"), ("l", "r"), ("Lf", "Rt"), ("Lft", "Rgt")]
BODIES = ["Arm", "arm", "ARM", "Leg", "leg_geom", "Eye", "Shldr", "Hand", "thigh", "foot", "back", "ball", "URL",
          "Brighton", "leftover", "upright", "Rig", "頭", "Ärm", "ßein", "éLbow", "x", "joint"]
TEMPLATES = ["{s}{b}", "{s}_{b}", "{b}_{s}", "{b}{s}", "{b}_{s}_{n}", "{s}{b}{n}", "{b}{n}_{s}", "{s}", "{s}{b}_{s}{b}"]
CENTERS = ["Hips", "Spine", "Neck", "Head", "root", "body", "Group", "geom", "Scope", "mixamorig:Hips", "中心", "x"]
PATTERN_SETS = [list(BUILTIN_PATTERNS), patterns_for(["Lft=Rgt"])]


def _name(rng, side: int | None) -> str:
    if side is None:
        return str(rng.choice(CENTERS)) + (str(rng.integers(0, 30)) if rng.random() < 0.3 else "")
    pair = SIDES[rng.integers(len(SIDES))]
    template = TEMPLATES[rng.integers(len(TEMPLATES))]
    return template.format(s=pair[side], b=rng.choice(BODIES), n=rng.integers(0, 12))


def _swap_all(path: str, patterns) -> str:
    for pattern in patterns:
        if pattern.side(path) is not None:
            return pattern.swapped(path)
    return path


def _cases():
    """``(paths, parent_index, matrices, patterns index)`` per generated hierarchy."""
    rng = np.random.default_rng(12)
    for case in range(36):
        patterns = PATTERN_SETS[case % len(PATTERN_SETS)]
        lead = "/" if case % 3 == 0 else ""
        paths = [lead + _name(rng, None)]
        twins = {}  # a path to the one it mirrors (placed there below)
        for _ in range(int(rng.integers(20, 120))):
            parent = paths[int(rng.integers(len(paths)))]
            side = None if rng.random() < 0.35 else int(rng.integers(2))
            paths.append(f"{parent}/{_name(rng, side)}")
            if side is not None and rng.random() < 0.75:  # its twin: every token of the whole path swapped
                twin = _swap_all(paths[-1], patterns)
                if twin.rsplit("/", 1)[0] in paths or rng.random() < 0.3:
                    twins[twin] = paths[-1]
                    paths.append(twin)
            elif rng.random() < 0.3:  # a twin by place only, under the mirrored parent
                twin = f"{_swap_all(parent, patterns)}/{rng.choice(BODIES)}{rng.integers(0, 5)}"
                twins[twin] = paths[-1]
                paths.append(twin)
        paths = list(dict.fromkeys(paths))
        paths = [p for p in paths if p == paths[0] or rng.random() > 0.1]  # some prefixes are no path
        order = sorted(range(len(paths)), key=lambda i: paths[i].count("/"))
        paths = [paths[i] for i in order]
        if case % 4 == 1:  # repeated paths
            paths += [paths[int(i)] for i in rng.integers(0, len(paths), size=4)]
        index = {p: i for i, p in enumerate(paths)}
        parents = prefix_parents(paths)
        positions = rng.normal(size=(len(paths), 3)) * 5
        for i, path in enumerate(paths):  # twins at mirrored places, with a little noise
            j = index.get(twins.get(path), i)
            if j < i:
                positions[i] = positions[j] * [-1, 1, 1] + rng.normal(size=3) * (0.001 if rng.random() < 0.8 else 1)
        matrices = np.tile(np.eye(4), (len(paths), 1, 1))
        matrices[:, 3, :3] = positions
        yield paths, np.array(parents), matrices, case % len(PATTERN_SETS)


def _digest(paths, parents, matrices) -> str:
    text = json.dumps([paths, parents.tolist(), matrices[:, 3, :3].tolist()], ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _results(paths, parents, matrices, patterns) -> dict:
    sides = PathSides(paths, patterns)
    lefts, rights, by = sides.pair_rows()
    found = {
        "name_pairs": [[int(i), int(j), int(k)] for i, j, k in zip(lefts, rights, by)],
        "masks": [int(m) for m in sides.masks()],
        "sides": sides.sides.tolist(),
        "sided": sides.sided().tolist(),
    }
    for geometric in (True, False):
        try:
            pairing = find_pairs(paths, parents, matrices, patterns, geometric=geometric)
        except Exception as exc:  # noqa: BLE001 - the error is part of the result
            found[f"geometric={geometric}"] = {"error": f"{type(exc).__name__}: {exc}"}
            continue
        found[f"geometric={geometric}"] = {
            "pairs": [[p.left, p.right, p.method, p.position_error] for p in pairing.pairs],
            "center": list(pairing.center),
            "unpaired": list(pairing.unpaired),
            "plane": [pairing.plane.plane.value, pairing.plane.offset, pairing.plane.errors.tolist()],
            "size": pairing.size,
        }
    return found


def _golden() -> list[dict]:
    return [{"digest": _digest(paths, parents, matrices), **_results(paths, parents, matrices, PATTERN_SETS[k])}
            for paths, parents, matrices, k in _cases()]


@pytest.mark.parametrize("case", range(36))
def test_pairing_gives_what_the_string_keyed_pairing_gave(case):
    expected = json.loads(GOLDEN.read_text(encoding="utf-8"))[case]
    paths, parents, matrices, k = list(_cases())[case]
    assert _digest(paths, parents, matrices) == expected.pop("digest")  # the same hierarchy
    assert json.loads(json.dumps(_results(paths, parents, matrices, PATTERN_SETS[k]))) == expected


def test_the_cases_are_tricky():
    """The generated hierarchies hold what the test is about."""
    cases = list(_cases())
    golden = json.loads(GOLDEN.read_text(encoding="utf-8"))
    assert any(len(set(paths)) < len(paths) for paths, *_ in cases)  # repeated paths
    assert any(p.rpartition("/")[0] not in paths and "/" in p.lstrip("/") for paths, *_ in cases for p in paths)
    assert any(any(ord(c) > 127 for c in p) for paths, *_ in cases for p in paths)
    assert sum(len(g["name_pairs"]) for g in golden) > 300
    methods = {p[2] for g in golden for key in ("geometric=True", "geometric=False") for p in g[key].get("pairs", [])}
    assert {"geometric", "name:Left/Right", "name:Lft=Rgt"} <= methods


if __name__ == "__main__":
    GOLDEN.write_text(json.dumps(_golden(), ensure_ascii=False) + "\n", encoding="utf-8")
