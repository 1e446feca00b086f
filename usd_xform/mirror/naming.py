"""Left/right pairing by name: swap the side tokens of a whole path.

A :class:`SidePattern` finds side tokens inside one path component (``LeftArm``,
``arm_l``, ``LEye`` ...).  A path is paired with the path obtained by swapping
*every* side token of that pattern in *every* component at once (left becomes right
and right becomes left), and the pair only counts when both paths exist.  Swapping
both ways at once is what keeps MuJoCo's ``left_foot/right_left_foot`` capsule
paired with ``right_foot/left_right_foot`` (and not with ``right_foot/right_right_foot``).

The side of a path is the side of its first (outermost) token: in
``left_foot/right_left_foot`` that is the left foot's capsule on its right.

Patterns are tried in order (user patterns first); a path is paired by the first
pattern that finds its partner.

What a side token is (the built-in patterns, in the order they are tried; each is
defined by the characters it may not or must have next to it, nothing else):

=====================  ==============================================================
``Left/Right``         ``Left``/``Right`` not after a capital, not before a lower-case
                       letter: ``LeftArm``, ``mixamorig_LeftArm``, ``UpLeft``;
                       not ``Leftover``, ``Brighton``
``left/right``         ``left``/``right`` not after a letter, not before a lower-case
                       letter: ``left_arm``, ``arm_left``, ``leftArm``; not ``cleft``,
                       ``upright``
``LEFT/RIGHT``         ``LEFT``/``RIGHT`` between non-capitals: ``LEFT_ARM``
``_L_/_R_``            ``L R l r`` between underscores: ``leg_joint_L_1``
``L_/R_``, ``l_/r_``   a leading letter before ``_``: ``L_arm``, ``r_arm``
``_L/_R``, ``_l/_r``   a trailing letter after ``_``: ``arm_L``, ``upperarm_r``
``Lf/Rt``              ``Lf``/``Rt`` not after a letter, not before a lower-case letter
``L/R``                ``L R l r`` not after a letter or digit, before a capital:
                       ``LEye``, ``lShldr``; not ``Rig``
``armL/armR``          a lone capital ``L``/``R`` right after a lower-case letter and
                       not before a letter: ``thighL``, ``armL_01``, ``footR2``,
                       ``pelvisL``, ``ctrlR``.  Not ``URL``, ``HDR``, ``BL`` (a capital
                       before: an acronym), not ``ball``, ``bar`` (a lower-case
                       ``l``/``r`` after a lower-case letter is never a side), not
                       ``meshLOD``, ``setRGB``, ``isLeaf`` (a letter after), not
                       ``arm01L`` (a digit before)
``leftback/rightback`` ``left``/``right`` opening a lower-case token and running into
                       more lower-case letters: ``rightback_leg_geom``, ``leftfoot``;
                       not the English words ``leftover(s)``, ``lefty``, ``leftist``,
                       ``righteous``, ``rightful``, ``rightly``, ``rightness``
=====================  ==============================================================

Such a side is a side like any other: the name pairs when its swapped twin exists
(``thighL`` with ``thighR``), and a prim whose name has a side is never a center prim.
A name like ``rightback_leg_geom`` whose twin (``leftback_leg_geom``) does not exist is
paired through the hierarchy instead (:mod:`usd_xform.mirror.geometric`), where
:func:`placement_key` (every side token removed) lets it prefer the twin
``back_leg_geom`` over a neighbour at the same place.  Names the rules read as sided
although they are not (``ctrlR`` by ``armL/armR``; ``RL_hip``, Unitree's rear left,
and ``RGBL`` by ``L/R``) have no twin by name either: they are only kept off the
center, and pair by position.

Only paths with a side token are looked at: :func:`side_token_masks` finds them with
one combined regex over the distinct path components (a stage of 100k prims has
about as many distinct names, and few or none of them carry a side token), then says
for each such path which patterns find a token in it, so that each pattern visits only
its own paths.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from usd_xform.errors import UsageError

LEFT, RIGHT = "left", "right"


@dataclass(frozen=True)
class SidePattern:
    """Side tokens of one naming convention.

    Attributes
    ----------
    name : str
        Reported as how a pair was found (``name:<name>``).
    regex : re.Pattern
        Matches one side token inside a path component; the match text is a key
        of ``swap``.
    swap : dict
        Each token to its partner token (both directions).
    left : frozenset
        The tokens that mean "left".
    """

    name: str
    regex: re.Pattern
    swap: dict
    left: frozenset

    @classmethod
    def of(cls, name: str, pairs: Sequence[tuple[str, str]], before: str = "", after: str = "") -> "SidePattern":
        """A pattern from ``(left, right)`` token pairs with lookbehind ``before`` and
        lookahead ``after`` regex context (without the ``(?<=``/``(?=`` wrappers)."""
        tokens = sorted({t for pair in pairs for t in pair}, key=len, reverse=True)
        body = "|".join(re.escape(t) for t in tokens)
        regex = re.compile(f"{before}(?:{body}){after}")
        swap = {left: right for left, right in pairs} | {right: left for left, right in pairs}
        return cls(name, regex, swap, frozenset(left for left, _ in pairs))

    def side(self, path: str) -> str | None:
        """``"left"``/``"right"`` from the first token in ``path``, or ``None``."""
        for component in path.split("/"):
            side = self.component_side(component)
            if side is not None:
                return side
        return None

    def component_side(self, component: str) -> str | None:
        """The side of one path component's first token, or ``None``."""
        match = self.regex.search(component)
        if match:
            return LEFT if match.group(0) in self.left else RIGHT
        return None

    def swapped(self, path: str) -> str:
        """``path`` with every side token of this pattern swapped."""
        return "/".join(self.swapped_component(c) for c in path.split("/"))

    def swapped_component(self, component: str) -> str:
        """One path component with every side token of this pattern swapped."""
        return self.regex.sub(lambda m: self.swap[m.group(0)], component)


class _PathSides:
    """:meth:`SidePattern.side` and :meth:`SidePattern.swapped` of many paths, from the
    (memoised) answer for the path's parent and its leaf: the components above a leaf
    (a rig's groups, a limb's chain) are searched once, not once per path.  A token is
    never empty, so an empty component has no side and swaps to itself."""

    def __init__(self, pattern: SidePattern) -> None:
        self.pattern = pattern
        self.sides: dict[str, str | None] = {"": None}
        self.swaps: dict[str, str] = {"": ""}

    def side(self, parent: str, leaf: str) -> str | None:
        """The side of ``parent + "/" + leaf`` (``parent`` may be empty)."""
        side = self.sides.get(parent, _UNKNOWN)
        if side is _UNKNOWN:
            side = self.sides[parent] = self.side(*_split(parent))
        return side if side is not None else self.pattern.component_side(leaf)

    def swapped(self, parent: str, sep: str, leaf: str) -> str:
        """The swapped path of ``parent + sep + leaf``."""
        swapped = self.swaps.get(parent)
        if swapped is None:
            swapped = self.swaps[parent] = self.swapped(*parent.rpartition("/"))
        return swapped + sep + self.pattern.swapped_component(leaf)


def _split(path: str) -> tuple[str, str]:
    parent, _, leaf = path.rpartition("/")
    return parent, leaf


_UNKNOWN = object()


#: The built-in conventions, in the order they are tried.
BUILTIN_PATTERNS: tuple[SidePattern, ...] = (
    # LeftArm, mixamorig_LeftArm, mixamorigLeftArm, left_arm, arm_left, LEFT_ARM
    SidePattern.of("Left/Right", [("Left", "Right")], r"(?<![A-Z])", r"(?![a-z])"),
    SidePattern.of("left/right", [("left", "right")], r"(?<![A-Za-z])", r"(?![a-z])"),
    SidePattern.of("LEFT/RIGHT", [("LEFT", "RIGHT")], r"(?<![A-Z])", r"(?![A-Z])"),
    SidePattern.of("_L_/_R_", [("L", "R"), ("l", "r")], r"(?<=_)", r"(?=_)"),
    SidePattern.of("L_/R_", [("L", "R")], r"^", r"(?=_)"),
    SidePattern.of("l_/r_", [("l", "r")], r"^", r"(?=_)"),
    SidePattern.of("_L/_R", [("L", "R")], r"(?<=_)", r"$"),
    SidePattern.of("_l/_r", [("l", "r")], r"(?<=_)", r"$"),
    SidePattern.of("Lf/Rt", [("Lf", "Rt")], r"(?<![A-Za-z])", r"(?![a-z])"),
    # LEye/REye, LShldr (a lone letter before a capital), lShldr/rShldr
    SidePattern.of("L/R", [("L", "R"), ("l", "r")], r"(?<![A-Za-z0-9])", r"(?=[A-Z])"),
    # thighL, armL_01, footR2: a lone capital after a lower-case word (not URL, ball, meshLOD)
    SidePattern.of("armL/armR", [("L", "R")], r"(?<=[a-z])", r"(?![A-Za-z])"),
    # rightback_leg_geom, leftfoot: a side word run into a lower-case word (not leftover)
    SidePattern.of(
        "leftback/rightback",
        [("left", "right")],
        r"(?<![A-Za-z])",
        r"(?=[a-z])(?!(?:over|y|ist|eous|ful|ly|ness)s?(?![a-z]))",
    ),
)


def _combined(patterns: Sequence[SidePattern]) -> list[re.Pattern]:
    """Regexes that together match a component iff some pattern matches it: one
    alternation of every pattern without capture groups (so without backreferences)
    per set of regex flags, and each pattern with groups on its own.

    An alternation starts with a lookahead for the first letters of the tokens: a
    match's text is a token (a key of ``swap``), so it can only start there, and the
    alternatives are not tried at every other position of every name.
    """
    groups: dict[int, list[SidePattern]] = {}
    alone = []
    for pattern in patterns:
        if pattern.regex.groups:
            alone.append(pattern.regex)
        else:
            groups.setdefault(pattern.regex.flags, []).append(pattern)
    combined = []
    for flags, members in groups.items():
        body = "|".join(f"(?:{p.regex.pattern})" for p in members)
        tokens = [token for p in members for token in p.swap]
        if tokens and all(tokens):
            starts = "".join(sorted({token[0] for token in tokens}))
            body = f"(?=[{re.escape(starts)}])(?:{body})"
        combined.append(re.compile(body, flags))
    return combined + alone


def sided_names(names: Iterable[str], patterns: Sequence[SidePattern] = BUILTIN_PATTERNS) -> set[str]:
    """The distinct ``names`` (single path components) in which some pattern finds a
    side token."""
    unique = set(names)
    found: set[str] = set()
    for regex in _combined(patterns):
        found.update(filter(regex.search, unique))
    return found


def side_token_paths(paths: Sequence[str], patterns: Sequence[SidePattern] = BUILTIN_PATTERNS) -> list[int]:
    """Indices (ascending) of the ``paths`` with a side token of some pattern in any
    component: every other path has no side under any of ``patterns``."""
    return [i for i, mask in enumerate(side_token_masks(paths, patterns)) if mask]


def side_token_masks(paths: Sequence[str], patterns: Sequence[SidePattern] = BUILTIN_PATTERNS) -> list[int]:
    """For each of the ``paths``, the patterns that find a side token in some component
    of it, as bits (bit ``k`` = ``patterns[k]``; 0 = no side under any pattern).

    A path's components are its leaf and its parent path's components, so each
    distinct name is searched once (one combined regex over all names, then each
    pattern over the names that matched it) and each path's mask is its leaf's or'ed
    with its parent's; prefixes are visited only where a parent path is not itself one
    of ``paths`` (a Scope above Xforms, a rig root).
    """
    split: dict[str, tuple] = {}  # every path and prefix (but "") -> (parent prefix, "/", leaf)
    pending = set(paths) - {""}
    while pending:
        found = {path: path.rpartition("/") for path in pending}
        split.update(found)
        pending = {parent for parent, _, _ in found.values() if parent and parent not in split}
    sided = sided_names({leaf for _, _, leaf in split.values()} | {""}, patterns)
    if not sided:
        return [0] * len(paths)
    name_mask = dict.fromkeys(sided, 0)
    for bit, pattern in enumerate(patterns):
        for name in filter(pattern.regex.search, sided):
            name_mask[name] |= 1 << bit
    empty = name_mask.get("", 0)  # a pattern that matches an empty component
    mask_of: dict[str, int] = {"": empty}

    def lookup(path: str) -> int:
        chain = []
        while path not in mask_of:
            chain.append(path)
            path = split[path][0]
        mask = mask_of[path]
        for prefix in reversed(chain):
            mask |= name_mask.get(split[prefix][2], 0)
            mask_of[prefix] = mask
        return mask

    return [lookup(path) for path in paths]


def placement_key(path: str, patterns: Sequence[SidePattern] = BUILTIN_PATTERNS, mask: int = -1) -> str:
    """``path`` with every side token of every pattern removed (``LeftArm/Hand`` ->
    ``Arm/Hand``, ``rightback_leg_geom`` -> ``back_leg_geom``, ``thighL`` -> ``thigh``):
    where a prim sits in its hierarchy, whichever side it is on.  Tokens are removed
    pattern by pattern, in order; ``mask`` (bits as :func:`side_token_masks` gives
    them) limits that to the patterns known to match."""
    for bit, pattern in enumerate(patterns):
        if mask >> bit & 1:
            path = pattern.regex.sub("", path)
    return path


def builtin_pattern(name: str) -> SidePattern:
    """The built-in pattern called ``name`` (as listed in :data:`BUILTIN_PATTERNS`)."""
    for pattern in BUILTIN_PATTERNS:
        if pattern.name == name:
            return pattern
    raise KeyError(name)


def parse_pattern(spec: str) -> SidePattern:
    """A user pattern: ``LEFT=RIGHT`` literal tokens (``Lft=Rgt``, ``_izq=_der``),
    swapped wherever they occur in a component, or the name of a built-in pattern.

    Raises
    ------
    UsageError
        For a spec that is neither.
    """
    names = [p.name for p in BUILTIN_PATTERNS]
    if spec in names:
        return builtin_pattern(spec)
    left, sep, right = spec.partition("=")
    if not sep or not left or not right or left == right or "/" in spec or "=" in right:
        raise UsageError(
            f"pair pattern {spec!r}: expected LEFT=RIGHT (two different tokens, e.g. Lft=Rgt) "
            f"or a built-in pattern ({', '.join(names)})"
        )
    return SidePattern.of(spec, [(left, right)])


def patterns_for(specs: Sequence[str] | None = None, builtins: bool = True) -> list[SidePattern]:
    """User patterns (parsed from ``specs``), then the built-ins (unless ``builtins=False``)."""
    patterns = [parse_pattern(s) for s in specs or ()]
    if builtins:
        patterns += [p for p in BUILTIN_PATTERNS if p not in patterns]
    if not patterns:
        raise UsageError("no pair patterns: give --pair-pattern or keep the built-in patterns")
    return patterns


@dataclass(frozen=True)
class NamePair:
    """Indices of a left and a right path and the pattern that paired them."""

    left: int
    right: int
    pattern: str


def pair_by_name(
    paths: Sequence[str],
    patterns: Sequence[SidePattern] = BUILTIN_PATTERNS,
    masks: Sequence[int] | None = None,
) -> list[NamePair]:
    """Pair ``paths`` by swapping side tokens on the whole path.

    Parameters
    ----------
    paths : sequence of str
        Joint paths (``Hips/LeftUpLeg``) or prim paths; ``/``-separated.
    patterns : sequence of SidePattern
        Tried in order; a path is paired by the first that finds an existing partner.
    masks : sequence of int, optional
        ``side_token_masks(paths, patterns)`` when the caller has it already.

    Returns
    -------
    list of NamePair
        Each path in at most one pair, ordered by the left path's index.
    """
    if masks is None:
        masks = side_token_masks(paths, patterns)
    by_pattern: list[list[int]] = [[] for _ in patterns]  # the paths each pattern finds a token in
    for i, mask in enumerate(masks):
        while mask:
            low = mask & -mask
            by_pattern[low.bit_length() - 1].append(i)
            mask ^= low
    if not any(by_pattern):
        return []
    index = {p: i for i, p in enumerate(paths)}
    partner: dict[int, NamePair] = {}
    for pattern, candidates in zip(patterns, by_pattern):
        sides = _PathSides(pattern)
        for i in candidates:
            if i in partner:
                continue
            parent, sep, leaf = paths[i].rpartition("/")
            if sides.side(parent, leaf) != LEFT:
                continue
            j = index.get(sides.swapped(parent, sep, leaf))
            if j is None or j == i or j in partner:
                continue
            partner[i] = partner[j] = NamePair(i, j, pattern.name)
    return sorted({id(p): p for p in partner.values()}.values(), key=lambda p: p.left)


def pair_by_leaf_name(
    paths: Sequence[str],
    candidates: Sequence[int],
    compatible,
    patterns: Sequence[SidePattern] = BUILTIN_PATTERNS,
) -> list[NamePair]:
    """Pair the ``candidates`` left over by path and position by their last component.

    For joints whose paths differ above the leaf (HumanIK's end joints under
    differently numbered ``Fight_transformN`` groups), a left leaf name pairs with the
    only candidate whose leaf is its swapped name, provided ``compatible(i, j)``
    (their parents are mirror images).

    Returns
    -------
    list of NamePair
        With pattern ``leaf:<pattern name>``.
    """
    leaf = {i: paths[i].rsplit("/", 1)[-1] for i in candidates}
    sided = sided_names(leaf.values(), patterns)
    lefts = [i for i in candidates if leaf[i] in sided]  # the others have no side
    if not lefts:
        return []
    by_leaf: dict[str, list[int]] = {}
    for i in candidates:
        by_leaf.setdefault(leaf[i], []).append(i)
    used: set[int] = set()
    pairs = []
    for pattern in patterns:
        taken = frozenset(used)  # the candidates by leaf name are those free as the pattern starts

        def named(name: str) -> list[int]:
            return [j for j in by_leaf.get(name, ()) if j not in taken]

        for i in lefts:
            if i in used or pattern.side(leaf[i]) != LEFT:
                continue
            found = [j for j in named(pattern.swapped(leaf[i])) if j not in used and j != i]
            if len(found) == 1 and len(named(leaf[i])) == 1 and compatible(i, found[0]):
                used.update((i, found[0]))
                pairs.append(NamePair(i, found[0], f"leaf:{pattern.name}"))
    return sorted(pairs, key=lambda p: p.left)


def side_of(path: str, patterns: Sequence[SidePattern] = BUILTIN_PATTERNS) -> str | None:
    """The side the first matching pattern gives ``path``, or ``None`` (no side token)."""
    for pattern in patterns:
        side = pattern.side(path)
        if side is not None:
            return side
    return None
