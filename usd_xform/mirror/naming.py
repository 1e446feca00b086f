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

import operator
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cache
from itertools import repeat

import numpy as np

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
    plain : bool
        Whether ``regex`` (without capture groups) reads a name only through its
        tokens (non-empty, without digits or newlines) and single characters of context next to them, tested
        against ``^``, ``$`` and classes of ASCII letters, digits and ``_`` (as every
        built-in pattern and every ``LEFT=RIGHT`` pattern does).  Such a pattern
        matches a name as it matches the name with every ASCII digit read as ``0``
        (``Left17_3`` as ``Left00_0``), and names joined by newlines under
        ``re.MULTILINE`` as each name alone, which lets many names be read at once
        (:class:`PathSides`).  ``False`` (the default) reads every name alone.
    """

    name: str
    regex: re.Pattern
    swap: dict
    left: frozenset
    plain: bool = False

    @classmethod
    def of(
        cls,
        name: str,
        pairs: Sequence[tuple[str, str]],
        before: str = "",
        after: str = "",
        plain: bool | None = None,
    ) -> "SidePattern":
        """A pattern from ``(left, right)`` token pairs with lookbehind ``before`` and
        lookahead ``after`` regex context (without the ``(?<=``/``(?=`` wrappers).
        ``plain`` (see the class) defaults to whether the pattern is literal tokens
        alone (no context) without digits or newlines."""
        tokens = sorted({t for pair in pairs for t in pair}, key=len, reverse=True)
        body = "|".join(re.escape(t) for t in tokens)
        regex = re.compile(f"{before}(?:{body}){after}")
        swap = {left: right for left, right in pairs} | {right: left for left, right in pairs}
        if plain is None:
            plain = not before and not after and all(t and not re.search(r"[0-9\n]", t) for t in tokens)
        return cls(name, regex, swap, frozenset(left for left, _ in pairs), plain)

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


#: The built-in conventions, in the order they are tried.
BUILTIN_PATTERNS: tuple[SidePattern, ...] = (
    # LeftArm, mixamorig_LeftArm, mixamorigLeftArm, left_arm, arm_left, LEFT_ARM
    SidePattern.of("Left/Right", [("Left", "Right")], r"(?<![A-Z])", r"(?![a-z])", plain=True),
    SidePattern.of("left/right", [("left", "right")], r"(?<![A-Za-z])", r"(?![a-z])", plain=True),
    SidePattern.of("LEFT/RIGHT", [("LEFT", "RIGHT")], r"(?<![A-Z])", r"(?![A-Z])", plain=True),
    SidePattern.of("_L_/_R_", [("L", "R"), ("l", "r")], r"(?<=_)", r"(?=_)", plain=True),
    SidePattern.of("L_/R_", [("L", "R")], r"^", r"(?=_)", plain=True),
    SidePattern.of("l_/r_", [("l", "r")], r"^", r"(?=_)", plain=True),
    SidePattern.of("_L/_R", [("L", "R")], r"(?<=_)", r"$", plain=True),
    SidePattern.of("_l/_r", [("l", "r")], r"(?<=_)", r"$", plain=True),
    SidePattern.of("Lf/Rt", [("Lf", "Rt")], r"(?<![A-Za-z])", r"(?![a-z])", plain=True),
    # LEye/REye, LShldr (a lone letter before a capital), lShldr/rShldr
    SidePattern.of("L/R", [("L", "R"), ("l", "r")], r"(?<![A-Za-z0-9])", r"(?=[A-Z])", plain=True),
    # thighL, armL_01, footR2: a lone capital after a lower-case word (not URL, ball, meshLOD)
    SidePattern.of("armL/armR", [("L", "R")], r"(?<=[a-z])", r"(?![A-Za-z])", plain=True),
    # rightback_leg_geom, leftfoot: a side word run into a lower-case word (not leftover)
    SidePattern.of(
        "leftback/rightback",
        [("left", "right")],
        r"(?<![A-Za-z])",
        r"(?=[a-z])(?!(?:over|y|ist|eous|ful|ly|ness)s?(?![a-z]))",
        plain=True,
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


@dataclass(frozen=True)
class NamePair:
    """Indices of a left and a right path and the pattern that paired them."""

    left: int
    right: int
    pattern: str


_ZEROS = bytes.maketrans(b"123456789", b"000000000")  # every ASCII digit to 0 (UTF-8 keeps them single bytes)
_CODE = {None: 0, LEFT: 1, RIGHT: 2}  # a side as PathSides stores it


@cache
def _lines(regex: re.Pattern) -> re.Pattern:
    """``regex`` captured whole, with ``^``/``$`` at every line."""
    return re.compile(f"({regex.pattern})", regex.flags | re.MULTILINE)


def _swapped_names(pattern: SidePattern, names: Sequence[str]) -> list[str]:
    """:meth:`SidePattern.swapped_component` of each of ``names``.  For a plain
    pattern (without capture groups) one split over the names as lines: the tokens
    are every other piece, each swapped by one dict lookup."""
    text = "\n".join(names) if pattern.plain and not pattern.regex.groups else None
    if not names or text is None or text.count("\n") != len(names) - 1:
        return [pattern.swapped_component(name) for name in names]  # not plain, or a name holds a newline
    pieces = _lines(pattern.regex).split(text)
    pieces[1::2] = map(pattern.swap.__getitem__, pieces[1::2])
    return "".join(pieces).split("\n")


def _digits_as_zeros(text: str) -> str:
    return text.encode("utf-8", "surrogatepass").translate(_ZEROS).decode("utf-8", "surrogatepass")


def _name_sides(names: list[str], patterns: Sequence[SidePattern]) -> np.ndarray:
    """The side of each of ``names`` (single components, repeats allowed) under each
    pattern, shape (len(names), len(patterns)) int8: 0 no token, 1 left, 2 right (the
    first token's).  With plain patterns only, each name is read as its key (every
    digit read as 0, :class:`SidePattern`), so ``Left10_1`` ... ``Left99_9`` are
    searched once; only the keys some pattern finds a token in are searched pattern by
    pattern."""
    keys = names
    if names and all(p.plain for p in patterns):
        text = "\n".join(names)
        if text.count("\n") == len(names) - 1:  # no name holds a newline
            keys = _digits_as_zeros(text).split("\n")
    distinct = list(dict.fromkeys(keys))
    sides = np.zeros((len(distinct), len(patterns)), dtype=np.int8)
    sided = sided_names(distinct, patterns)
    if not sided:
        return np.zeros((len(names), len(patterns)), dtype=np.int8)
    row = {key: k for k, key in enumerate(distinct)}
    for key in sided:
        sides[row[key]] = [_CODE[p.component_side(key)] for p in patterns]
    return sides if len(distinct) == len(keys) else sides[[row[key] for key in keys]]


#: Strings per pass of :class:`PathSides` (bounds the temporary strings it makes).
_CHUNK = 1 << 14


def _hashes(strings: Iterable[str], count: int) -> np.ndarray:
    return np.fromiter(map(hash, strings), dtype=np.int64, count=count)


def _by_depth(nodes: np.ndarray, depth: np.ndarray) -> list[np.ndarray]:
    """``nodes`` split into levels of one ``depth[node]`` each, the shallowest first,
    in node order within a level."""
    nodes = nodes[np.argsort(depth[nodes], kind="stable")]
    return np.split(nodes, np.flatnonzero(np.diff(depth[nodes])) + 1)


class _StringIndex:
    """The node of a string, without a dict of a million strings: the nodes' string
    hashes sorted, each hit checked against the node's string (the few nodes whose
    different strings share a hash are told apart by a dict of those alone).

    ``strings(nodes)`` gives the strings of a list of nodes; ``hashes`` are the nodes'
    ``hash()``, shape (N,) int64.  Equal strings are found as the first node of them;
    ``last`` gives that node the last one (``None`` when all strings differ)."""

    def __init__(self, strings, hashes: np.ndarray) -> None:
        self.strings = strings
        order = np.argsort(hashes, kind="stable")
        keys = hashes[order]
        self.last = None
        self._clash: dict[int, dict[str, int]] = {}
        repeated = np.flatnonzero(keys[1:] == keys[:-1])
        if len(repeated):  # equal strings, or different strings of one hash: told apart by string
            shared = np.unique(np.concatenate([order[repeated], order[repeated + 1]]))
            groups: dict[int, dict[str, list[int]]] = {}
            for n, h, text in zip(shared.tolist(), hashes[shared].tolist(), strings(shared.tolist())):
                groups.setdefault(h, {}).setdefault(text, []).append(n)
            first, self.last = np.arange(len(hashes)), np.arange(len(hashes))
            for h, by_string in groups.items():
                for nodes in by_string.values():
                    first[nodes], self.last[nodes[0]] = nodes[0], nodes[-1]
                if len(by_string) > 1:
                    self._clash[h] = {s: nodes[0] for s, nodes in by_string.items()}
            order = order[first[order] == order]
            keys = hashes[order]
        self._keys, self._nodes = keys, order.astype(np.int32) if len(order) < 2**31 else order

    def find(self, strings: Sequence[str]) -> np.ndarray:
        """The node of each of ``strings``, -1 for none, shape (len(strings),) int64."""
        hashes = _hashes(strings, len(strings))
        if not len(self._keys):
            return np.full(len(strings), -1, dtype=np.int64)
        at = np.minimum(np.searchsorted(self._keys, hashes), len(self._keys) - 1)
        nodes = np.where(self._keys[at] == hashes, self._nodes[at], -1)
        hits = np.flatnonzero(nodes >= 0)
        found, at = np.unique(nodes[hits], return_inverse=True)  # each node's string made once:
        texts = self.strings(found.tolist())  # many children ask for one parent
        same = np.fromiter(map(str.__eq__, [strings[k] for k in hits.tolist()], map(texts.__getitem__, at.tolist())),
                           dtype=bool, count=len(hits))
        for k in hits[~same].tolist():  # an equal hash of another string
            nodes[k] = self._clash.get(int(hashes[k]), {}).get(strings[k], -1)
        return nodes


class PathSides:
    """The side of each of many paths under each pattern, and the name pairs.

    The paths and the prefixes above them that are not paths themselves (a Scope
    above Xforms, a rig root) are *nodes*: node ``i`` is path ``i`` (equal paths are
    equal nodes), the prefixes follow.  Nodes are arrays, not a dict of strings: each
    has its parent node (-1 at the top), found by the hash of its parent prefix
    (:class:`_StringIndex`), and its leaf's sides (:func:`_name_sides`, the leaves
    cut and read a chunk of nodes at a time).  A node's side under a pattern is its
    parent's when the parent has one, else its leaf's; it is carried down level by
    level over arrays of shape (nodes, patterns), only below sided parents.  The swapped
    path of a left node is its parent's swapped path (or the parent itself, which then
    has no token) and its swapped leaf (:func:`_swapped_names`); it is made level by
    level, a chunk at a time, and only its node is kept (the string too for the few
    left nodes with children whose swapped path is no node).  Each pattern pairs its
    left paths in index order with the last path of the swapped string.  A token is
    never empty, except in a user regex: a pattern that finds a token in ``""`` (the
    empty prefix of ``/World``) sets that bit in every path's mask, never a side.

    ``paths`` is read by index and in order (a lazy sequence of strings, such as
    :attr:`usd_xform.mirror.xform.XformRig.names`, is read a few times, never copied).

    Attributes
    ----------
    paths : sequence of str
    patterns : sequence of SidePattern
    sides : numpy.ndarray
        Shape (len(paths), len(patterns)) int8: 0 no token, 1 left, 2 right.
    """

    def __init__(self, paths: Sequence[str], patterns: Sequence[SidePattern] = BUILTIN_PATTERNS) -> None:
        self.paths, self.patterns = paths, patterns
        self._rows = rows = len(paths)
        self._extra: list[str] = []  # the prefixes that are no path
        hashes = _hashes(paths, rows)
        self._index = _StringIndex(self._strings, hashes)
        parts = []  # per pass over new nodes: their parents, depths and leaves' sides
        start, stop = 0, rows
        while start < stop:
            part, missing = self._read_nodes(start, stop)
            parts.append(part)
            prefixes = list(dict.fromkeys(prefix for _, prefix in missing))
            if prefixes:
                self._extra += prefixes
                hashes = np.concatenate([hashes, _hashes(prefixes, len(prefixes))])
                self._index = _StringIndex(self._strings, hashes)
                part[0][[at for at, _ in missing]] = self._index.find([prefix for _, prefix in missing])
            start, stop = stop, rows + len(self._extra)
        del hashes
        self._parent, self._depth, leaf_sides = (
            column[0] if len(column) == 1 else np.concatenate(column) for column in zip(*parts)
        ) if parts else (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int32), np.zeros((0, len(patterns)), np.int8))
        self._node_sides = self._carried(leaf_sides)
        self.sides = self._node_sides[:rows]
        self._empty = [bool(p.regex.search("")) for p in patterns]

    def _string(self, node: int) -> str:
        return self.paths[node] if node < self._rows else self._extra[node - self._rows]

    def _strings(self, nodes: list[int]) -> list[str]:
        if not nodes or max(nodes) < self._rows:
            return list(map(self.paths.__getitem__, nodes))
        return list(map(self._string, nodes))

    def _read_nodes(self, start: int, stop: int) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], list]:
        """Nodes ``start`` to ``stop``, a chunk of strings at a time: their parent nodes
        (-1 at the top), depths (the parents' plus one; ``/`` separators, a leading one
        not counted) and leaves' sides (:func:`_name_sides`), and the ``(position,
        prefix)`` of those whose parent prefix is no node yet (parent -2 until found)."""
        count = stop - start
        parent = np.empty(count, dtype=np.int64)
        depth = np.empty(count, dtype=np.int32)
        sides = np.empty((count, len(self.patterns)), dtype=np.int8)
        missing = []
        for at in range(0, count, _CHUNK):
            first, last = start + at, min(start + at + _CHUNK, stop)  # all paths, or all prefixes
            strings = list(self.paths[first:last] if last <= self._rows else self._extra[first - self._rows:last - self._rows])
            cut = [string.rpartition("/") for string in strings]
            prefixes = [head for head, _, _ in cut]
            found = self._index.find(prefixes)
            top = np.fromiter(map(operator.not_, prefixes), dtype=bool, count=len(prefixes))
            found[top] = -1
            for k in np.flatnonzero((found < 0) & ~top).tolist():
                missing.append((at + k, prefixes[k]))
                found[k] = -2
            end = at + len(strings)
            parent[at:end] = found
            depth[at:end] = np.fromiter(map(str.count, strings, repeat("/")), dtype=np.int32, count=len(strings))
            depth[at:end] -= np.fromiter(map(str.startswith, strings, repeat("/")), dtype=bool, count=len(strings))
            sides[at:end] = _name_sides([leaf for _, _, leaf in cut], self.patterns)
        return (parent, depth, sides), missing

    def _carried(self, sides: np.ndarray) -> np.ndarray:
        """Each node's side: its outermost component's with a side (``sides`` as the
        leaves give them, shape (nodes, patterns), carried down level by level, in place)."""
        carried = sides.any(axis=1)  # whether a node has a side under some pattern (so far)
        if not carried.any():
            return sides
        for level in _by_depth(np.arange(len(self._depth)), self._depth)[1:]:  # below the top
            parents = self._parent[level]
            below = np.flatnonzero(carried[parents])  # only below a sided parent does anything change
            if len(below):
                nodes, above = level[below], sides[parents[below]]
                sides[nodes] = np.where(above != 0, above, sides[nodes])
                carried[nodes] = True
        return sides

    def sided(self) -> np.ndarray:
        """Whether each path has a side token of some pattern, shape (len(paths),) bool."""
        return (self.sides != 0).any(axis=1) | any(self._empty)

    def masks(self) -> list[int]:
        """:func:`side_token_masks` of the paths."""
        bits = (self.sides != 0) | np.array(self._empty, dtype=bool)
        if bits.shape[1] < 63:
            return (bits.astype(np.int64) << np.arange(bits.shape[1], dtype=np.int64)).sum(axis=1).tolist()
        masks = [0] * len(bits)
        for k in range(bits.shape[1]):
            for i in np.flatnonzero(bits[:, k]).tolist():
                masks[i] |= 1 << k
        return masks

    def _swapped(self, k: int, depth: np.ndarray, has_child: np.ndarray) -> np.ndarray:
        """Per node, the node of its swapped path under pattern ``k`` (-1: no node; left
        nodes only, the others -1), found level by level from the top (``depth`` and
        ``has_child`` per node)."""
        pattern, sides = self.patterns[k], self._node_sides[:, k]
        swapped = np.full(len(sides), -1, dtype=np.int64 if len(sides) >= 2**31 else np.int32)
        kept: dict[int, str] = {}  # the swapped path of a left node with children that is no node

        def prefix(parent: int) -> str:
            if parent < 0:
                return ""
            if sides[parent] != 1:  # no token: the parent itself
                return self._string(parent)
            return self._string(int(swapped[parent])) if swapped[parent] >= 0 else kept[parent]

        for level in _by_depth(np.flatnonzero(sides == 1), depth):
            for chunk in (level[k:k + _CHUNK] for k in range(0, len(level), _CHUNK)):
                parents, first = np.unique(self._parent[chunk], return_inverse=True)
                above = [prefix(p) for p in parents.tolist()]
                cut = [string.rpartition("/") for string in self._strings(chunk.tolist())]
                leaves = _swapped_names(pattern, [leaf for _, _, leaf in cut])
                strings = [above[a] + sep + leaf for a, (_, sep, _), leaf in zip(first.tolist(), cut, leaves)]
                swapped[chunk] = nodes = self._index.find(strings)
                for at in np.flatnonzero((nodes < 0) & has_child[chunk]).tolist():
                    kept[int(chunk[at])] = strings[at]
        return swapped

    def pair_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The name pairs as columns: left and right path indices and the index of the
        pattern that paired them, each shape (P,) int64, ordered by the left index
        (:func:`pair_by_name`).  A pattern's left paths take their partners in index
        order, each path in one pair at most: all at once when no two of them want the
        same path, else one by one."""
        rows = self._rows
        empty = np.zeros(0, dtype=np.int64)
        if not self.sides.any():
            return empty, empty, empty
        depth = self._depth
        has_child = np.zeros(len(depth), dtype=bool)
        has_child[self._parent[self._parent >= 0]] = True
        used = np.zeros(rows, dtype=bool)
        found = [(empty, empty, empty)]
        for k in range(len(self.patterns)):
            lefts = np.flatnonzero(self.sides[:, k] == 1)
            if not len(lefts):
                continue
            rights = self._swapped(k, depth, has_child)[lefts]
            rights = np.where(rights < rows, rights, -1)  # a prefix that is no path
            if self._index.last is not None:
                rights = np.where(rights >= 0, self._index.last[rights], -1)  # the last of equal paths
            keep = (rights >= 0) & (rights != lefts)
            lefts, rights = lefts[keep], rights[keep]
            keep = ~used[lefts] & ~used[rights]
            lefts, rights = lefts[keep], rights[keep]
            wanted = np.zeros(rows, dtype=bool)
            wanted[rights] = True
            if wanted.sum() < len(rights) or wanted[lefts].any():  # some want the same path: in index order
                keep = np.zeros(len(lefts), dtype=bool)
                for at, (i, j) in enumerate(zip(lefts.tolist(), rights.tolist())):
                    if not (used[i] or used[j]):
                        used[i] = used[j] = keep[at] = True
                lefts, rights = lefts[keep], rights[keep]
            used[lefts] = used[rights] = True
            found.append((lefts, rights, np.full(len(lefts), k, dtype=np.int64)))
        lefts, rights, by = (np.concatenate(column) for column in zip(*found))
        order = np.argsort(lefts, kind="stable")
        return lefts[order], rights[order], by[order]

    def pairs(self) -> list[NamePair]:
        """:func:`pair_by_name` of the paths."""
        names = [p.name for p in self.patterns]
        return [NamePair(i, j, names[k]) for i, j, k in zip(*(c.tolist() for c in self.pair_rows()))]


def side_token_masks(paths: Sequence[str], patterns: Sequence[SidePattern] = BUILTIN_PATTERNS) -> list[int]:
    """For each of the ``paths``, the patterns that find a side token in some component
    of it, as bits (bit ``k`` = ``patterns[k]``; 0 = no side under any pattern); see
    :class:`PathSides`."""
    return PathSides(paths, patterns).masks()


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


def pair_by_name(paths: Sequence[str], patterns: Sequence[SidePattern] = BUILTIN_PATTERNS) -> list[NamePair]:
    """Pair ``paths`` by swapping side tokens on the whole path.

    Parameters
    ----------
    paths : sequence of str
        Joint paths (``Hips/LeftUpLeg``) or prim paths; ``/``-separated.
    patterns : sequence of SidePattern
        Tried in order; a path is paired by the first that finds an existing partner.

    Returns
    -------
    list of NamePair
        Each path in at most one pair, ordered by the left path's index (as
        :meth:`PathSides.pairs`, which also gives the paths' masks).
    """
    return PathSides(paths, patterns).pairs()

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
