"""Name pairing looks only at paths with a side token: it must find exactly what trying
every pattern on every path finds, in every naming style."""

from __future__ import annotations

import re

from hypothesis import given, settings
from hypothesis import strategies as st

from usd_xform.mirror.naming import (
    BUILTIN_PATTERNS,
    LEFT,
    NamePair,
    SidePattern,
    pair_by_leaf_name,
    pair_by_name,
    patterns_for,
    side_of,
    side_token_paths,
    sided_names,
)

# A pattern with capture groups and one with other regex flags: combined apart from the rest.
GROUPED = SidePattern("grouped", re.compile(r"(?<=_)(izq|der)$"), {"izq": "der", "der": "izq"}, frozenset({"izq"}))
NOCASE = SidePattern("nocase", re.compile(r"(?:Sin|Dex)(?=\d)", re.IGNORECASE), {"Sin": "Dex", "Dex": "Sin"}, frozenset({"Sin"}))
PATTERN_SETS = [
    list(BUILTIN_PATTERNS),
    patterns_for(["Lft=Rgt", "_izq=_der"]),
    [GROUPED, NOCASE, *BUILTIN_PATTERNS],
]

# Pieces of names: every built-in side token, separators, and words that contain tokens
# without being one (Cleft, upright, lowerLeg, Rig, URL, leftover, rightly).
PIECES = ["Left", "Right", "left", "right", "LEFT", "RIGHT", "L", "R", "l", "r", "Lf", "Rt", "_", "_", "arm", "Arm",
          "ARM", "Eye", "x", "1", "mixamorig", "Cleft", "upright", "lowerLeg", "Rig", "Lft", "Rgt", "izq", "der", "Sin", "Dex",
          "back", "over", "URL", "ly"]
names = st.lists(st.sampled_from(PIECES), min_size=1, max_size=4).map("".join)
path_st = st.tuples(st.sampled_from(["", "/"]), st.lists(names, min_size=1, max_size=3).map("/".join)).map("".join)
paths_st = st.lists(path_st, min_size=1, max_size=25)  # joint paths and absolute prim paths


def _reference_pairs(paths, patterns):
    """Every pattern on every path (what pairing must agree with)."""
    index = {p: i for i, p in enumerate(paths)}
    partner = {}
    for pattern in patterns:
        for i, path in enumerate(paths):
            if i in partner or pattern.side(path) != LEFT:
                continue
            j = index.get(pattern.swapped(path))
            if j is None or j == i or j in partner:
                continue
            partner[i] = partner[j] = NamePair(i, j, pattern.name)
    return sorted({id(p): p for p in partner.values()}.values(), key=lambda p: p.left)


def _reference_leaf_pairs(paths, candidates, compatible, patterns):
    leaf = {i: paths[i].rsplit("/", 1)[-1] for i in candidates}
    used, pairs = set(), []
    for pattern in patterns:
        by_leaf = {}
        for i in candidates:
            if i not in used:
                by_leaf.setdefault(leaf[i], []).append(i)
        for i in candidates:
            if i in used or pattern.side(leaf[i]) != LEFT:
                continue
            found = [j for j in by_leaf.get(pattern.swapped(leaf[i]), ()) if j not in used and j != i]
            if len(found) == 1 and len(by_leaf[leaf[i]]) == 1 and compatible(i, found[0]):
                used.update((i, found[0]))
                pairs.append(NamePair(i, found[0], f"leaf:{pattern.name}"))
    return sorted(pairs, key=lambda p: p.left)


@st.composite
def rigs(draw):
    """Paths with, for some of them, the partner one pattern's swap gives (so pairs exist)."""
    patterns = draw(st.sampled_from(PATTERN_SETS))
    paths = draw(paths_st)
    for path in list(paths):
        applicable = [p for p in patterns if p.side(path) is not None]
        if applicable and draw(st.booleans()):
            paths.append(draw(st.sampled_from(applicable)).swapped(path))
    paths = list(dict.fromkeys(draw(st.permutations(paths))))
    return paths, patterns


@settings(max_examples=100, deadline=None)
@given(rigs())
def test_prefiltered_pairing_finds_what_every_pattern_on_every_path_finds(rig):
    paths, patterns = rig
    assert pair_by_name(paths, patterns) == _reference_pairs(paths, patterns)
    sided = side_token_paths(paths, patterns)
    assert sided == [i for i, p in enumerate(paths) if side_of(p, patterns) is not None]
    leaves = [p.rsplit("/", 1)[-1] for p in paths]
    assert sided_names(leaves, patterns) == {n for n in leaves if side_of(n, patterns) is not None}


@settings(max_examples=100, deadline=None)
@given(rigs(), st.integers(0, 2**32 - 1))
def test_prefiltered_leaf_pairing_matches_the_reference(rig, seed):
    paths, patterns = rig
    candidates = [i for i in range(len(paths)) if (seed >> (i % 32)) & 1]

    def compatible(i, j):
        return (i + j + seed) % 3 != 0

    assert pair_by_leaf_name(paths, candidates, compatible, patterns) == _reference_leaf_pairs(
        paths, candidates, compatible, patterns
    )


def test_a_stage_without_side_tokens_has_no_candidates():
    paths = [f"World/x{i}" for i in range(1000)] + ["World/Cleft/upright/lowerLeg"]
    assert side_token_paths(paths) == []
    assert pair_by_name(paths) == []
