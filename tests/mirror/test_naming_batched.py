"""Name pairing reads many names at once (distinct leaves, every digit read as 0 under
plain patterns, names swapped as lines of one text, sides carried down the hierarchy):
it must give exactly what each pattern gives each path alone, on every naming style."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from tests.mirror.test_naming_prefilter import _reference_pairs
from usd_xform.mirror.naming import (
    BUILTIN_PATTERNS,
    LEFT,
    RIGHT,
    PathSides,
    SidePattern,
    _name_sides,
    _swapped_names,
    pair_by_name,
    patterns_for,
    side_token_masks,
)

SIDES = [("Left", "Right"), ("left", "right"), ("LEFT", "RIGHT"), ("L", "R"), ("l", "r"), ("Lf", "Rt"), ("Lft", "Rgt"),
         ("izq", "der"), ("Gauche", "Droite")]
BODIES = ["arm", "Arm", "ARM", "thigh", "foot", "Eye", "Shldr", "UpLeg", "leg_geom", "back", "back_leg_geom", "joint",
          "mixamorig:", "URL", "HDR", "BL", "ball", "bar", "leftover", "leftovers", "righteous", "rightly", "lefty",
          "rightful", "meshLOD", "setRGB", "isLeaf", "Brighton", "cleft", "upright", "Rig", "RGBL", "ctrl", "pelvis",
          "ßein", "頭", "Ärm", "éLbow", "x"]
NUMBERS = ["", "0", "1", "01", "7", "12", "007", "123", "٣"]  # the last is an Arabic-Indic digit, not an ASCII one
TEMPLATES = ["{s}{b}{n}", "{s}_{b}{n}", "{b}{s}{n}", "{b}_{s}{n}", "{b}_{s}_{n}", "{b}{s}_{n}", "{n}{s}{b}",
             "{s}{b}_{b}", "{b}_{s}_{b}_{n}", "{s}", "{b}{n}"]
CASES = [str, str.lower, str.upper, str.title, str.swapcase]


@st.composite
def names(draw) -> str:
    left, right = draw(st.sampled_from(SIDES))
    side = draw(st.sampled_from([left, right]))
    name = draw(st.sampled_from(TEMPLATES)).format(s=side, b=draw(st.sampled_from(BODIES)), n=draw(st.sampled_from(NUMBERS)))
    return draw(st.sampled_from(CASES))(name) if draw(st.integers(0, 4)) == 0 else name


def _paths(draw, name_st) -> list[str]:
    paths = draw(st.lists(st.tuples(st.sampled_from(["", "/"]), st.lists(name_st, min_size=1, max_size=4)), min_size=1,
                          max_size=30))
    paths = [lead + "/".join(parts) for lead, parts in paths]
    paths += [p.rsplit("/", 1)[0] for p in paths if draw(st.booleans())]  # parents among the paths, or not
    return paths


PATTERN_SETS = [
    list(BUILTIN_PATTERNS),
    patterns_for(["Lft=Rgt", "_izq=_der", "Gauche=Droite"]),
    patterns_for(["Lft=Rgt"], builtins=False),
    # a pattern that reads digit values: not plain, so every set it is in reads names one by one
    [SidePattern.of("L1/R1", [("L1", "R1")]), *BUILTIN_PATTERNS],
]


@st.composite
def rigs(draw):
    """Paths in many styles and, for some, the partner one pattern's swap names
    (repeats allowed: the last of equal paths is the one found)."""
    patterns = draw(st.sampled_from(PATTERN_SETS))
    paths = _paths(draw, names())
    for path in list(paths):
        sided = [p for p in patterns if p.side(path) is not None]
        if sided and draw(st.integers(0, 2)):
            paths.append(draw(st.sampled_from(sided)).swapped(path))
    if draw(st.integers(0, 9)) == 0:
        paths.append(draw(st.sampled_from(paths)) + "/Left\nArm")  # a newline: read name by name
    return draw(st.permutations(paths)), patterns


def _reference(paths, patterns):
    """Every pattern on every whole path, one at a time: the pairs and the masks."""
    masks = [sum(1 << k for k, p in enumerate(patterns) if p.side(path) is not None) for path in paths]
    return _reference_pairs(paths, patterns), masks


@settings(max_examples=300, deadline=None)
@given(rigs())
def test_batched_pairing_gives_what_each_pattern_gives_each_path(rig):
    paths, patterns = rig
    pairs, masks = _reference(paths, patterns)
    assert pair_by_name(paths, patterns) == pairs
    assert side_token_masks(paths, patterns) == masks
    sides = PathSides(paths, patterns)
    code = {None: 0, LEFT: 1, RIGHT: 2}
    assert sides.sides.tolist() == [[code[p.side(path)] for p in patterns] for path in paths]
    assert sides.sided().tolist() == [bool(m) for m in masks]


@settings(max_examples=300, deadline=None)
@given(st.lists(names(), min_size=1, max_size=40, unique=True))
def test_plain_patterns_read_many_names_as_each_alone(leaves):
    """Every digit read as 0 and names swapped as lines of one text change nothing."""
    sides = _name_sides(leaves, BUILTIN_PATTERNS)
    code = {None: 0, LEFT: 1, RIGHT: 2}
    assert sides.tolist() == [[code[p.component_side(n)] for p in BUILTIN_PATTERNS] for n in leaves]
    for pattern in BUILTIN_PATTERNS:
        assert pattern.plain
        assert _swapped_names(pattern, leaves) == [pattern.swapped_component(n) for n in leaves]


def test_which_patterns_are_plain():
    assert all(p.plain for p in patterns_for(["Lft=Rgt", "_izq=_der"]))
    assert not SidePattern.of("L1/R1", [("L1", "R1")]).plain  # a digit in a token
    assert not SidePattern.of("ctx", [("A", "B")], r"(?<=\d\d)").plain  # context given: plain only when said


def test_words_that_hold_side_words_stay_sides_free():
    paths = ["URL", "HDR", "BL", "ball", "bar", "leftover", "leftovers", "lefty", "righteous", "rightly", "rightful",
             "Brighton", "cleft", "upright", "meshLOD", "setRGB", "isLeaf", "arm01L", "Rig/URL_01", "World/ball/bar"]
    assert side_token_masks(paths) == [0] * len(paths)
    assert pair_by_name(paths) == []


def test_repeated_words_in_many_names_pair_like_a_rig():
    """A generated rig's names differ only by their numbers: read once, pair all."""
    paths = ["root"]
    for b in range(50):
        for side in ("Left", "Right"):
            parent = "root"
            for k in range(10):
                parent = f"{parent}/{side}{b}_{k}"
                paths.append(parent)
    pairs = pair_by_name(paths)
    assert len(pairs) == 500
    assert all(paths[p.right] == paths[p.left].replace("Left", "Right") for p in pairs)
    assert pairs == _reference(paths, BUILTIN_PATTERNS)[0]
