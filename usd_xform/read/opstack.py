"""One prim's xformOp stack, read from the raw ``xformOpOrder`` tokens.

usd-core (``UsdGeom.Xformable.GetOrderedXformOps``) silently drops what it cannot
use: an entry whose attribute does not exist, a token it cannot parse, the ops before
a misplaced ``!resetXformStack!``.  :func:`read_op_stack` parses the tokens itself so
that every such entry becomes a :class:`StackIssue`, while :attr:`OpStack.ops` keeps
exactly the ops usd-core evaluates (so a stack evaluated from its ops agrees with
``GetLocalTransformation``).

Token grammar (``xformOpOrder`` entries)::

    !resetXformStack!                      the parent transform is ignored (first entry only)
    [!invert!]xformOp:<type>[:<suffix>]    <type> one of OP_TYPES; suffix may contain ':'

Values are returned as float64 numpy arrays, whatever the authored precision:
a scalar for single-axis ops (``rotateX``, ``translateX``, ...), shape (3,) for
``translate``/``scale``/``rotateABC`` (angles in degrees, packed (x, y, z)), (4,) for
``orient`` as ``(w, x, y, z)`` exactly as authored (not normalized), and (4, 4) for
``transform`` (rows; USD's row-vector convention).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from operator import methodcaller

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

from usd_xform.errors import InputError
from usd_xform.read.opening import token_strings
from usd_xform.xmath import OP_VALUE_SHAPES, compose_ops, op_matrix

__all__ = [
    "ISSUE_KINDS",
    "OP_TYPES",
    "OpInfo",
    "OpStack",
    "StackIssue",
    "evaluate_stack",
    "iter_op_matrices",
    "op_value",
    "read_op_stack",
    "read_op_stacks",
    "sample_info",
    "order_key",
    "stack_parts",
    "stack_signature",
]

RESET_TOKEN = "!resetXformStack!"
INVERT_PREFIX = "!invert!"
OP_PREFIX = "xformOp:"

#: Every op type name usd-core knows (``translate``, ``rotateXYZ``, ``orient``, ...),
#: taken from ``UsdGeom.XformOp.Type`` so it follows the installed usd-core.
OP_TYPES: frozenset[str] = frozenset(
    UsdGeom.XformOp.GetOpTypeToken(getattr(UsdGeom.XformOp, name))
    for name in dir(UsdGeom.XformOp)
    if name.startswith("Type") and name not in ("Type", "TypeInvalid")
)

#: C++ value type -> (value kind, precision) of the types an op attribute may hold.
_VALUE_TYPES = {
    "pxr_half::half": ("scalar", "half"), "float": ("scalar", "float"), "double": ("scalar", "double"),
    "GfVec3h": ("vec3", "half"), "GfVec3f": ("vec3", "float"), "GfVec3d": ("vec3", "double"),
    "GfQuath": ("quat", "half"), "GfQuatf": ("quat", "float"), "GfQuatd": ("quat", "double"),
    "GfMatrix4d": ("matrix", "double"),
}
#: Sdf value type name (roles included: ``vector3d``, ``point3f``...) -> C++ value type.
_CPP_TYPES = {
    str(t): t.type.typeName
    for t in (getattr(Sdf.ValueTypeNames, n) for n in dir(Sdf.ValueTypeNames) if not n.startswith("_"))
    if isinstance(t, Sdf.ValueTypeName)
}


def _value_kind(op_type: str) -> str:
    """The value kind an op type takes: ``scalar`` (rotateX, translateX, scaleX ...),
    ``vec3``, ``quat`` (orient) or ``matrix`` (transform)."""
    if op_type == "transform":
        return "matrix"
    if op_type == "orient":
        return "quat"
    return "scalar" if op_type[-1] in "XYZ" and op_type[-2] not in "XYZ" else "vec3"


ISSUE_KINDS = ("missing-op", "misplaced-reset", "unknown-op-token", "invert-missing-op", "wrong-value-type")


@dataclass(frozen=True)
class StackIssue:
    """A malformed ``xformOpOrder`` entry that usd-core skips without a word.

    Attributes
    ----------
    prim : str
        Path of the prim.
    kind : str
        ``missing-op`` (no attribute of that name), ``misplaced-reset``
        (``!resetXformStack!`` not first: usd-core drops every op before it),
        ``unknown-op-token`` (not ``[!invert!]xformOp:<known type>[:suffix]``, e.g.
        ``xformOp:foo`` or ``!resetXformStack!xformOp:transform``), or
        ``invert-missing-op`` (``!invert!`` of an op whose attribute does not exist),
        or ``wrong-value-type`` (the attribute's type does not fit the op, e.g. a
        ``float xformOp:translate``: usd-core evaluates the op as identity and fails).
    token : str
        The entry as written in xformOpOrder.
    message : str
        One line for a report.
    """

    prim: str
    kind: str
    token: str
    message: str


@dataclass(frozen=True)
class OpInfo:
    """One op of a stack.

    Attributes
    ----------
    token : str
        The entry as written in xformOpOrder (``!invert!xformOp:translate:pivot``).
    attr_name : str
        The attribute's name (``xformOp:translate:pivot``).
    op_type : str
        USD op type name (``translate``, ``rotateXYZ``, ``orient``, ``transform``, ...).
    suffix : str
        What follows the type (``pivot``), ``""`` if none.
    inverse : bool
        ``!invert!``: the op contributes its inverse.
    precision : str
        ``half``, ``float`` or ``double`` (from the attribute's value type).
    attribute : Usd.Attribute
        The op's attribute.
    type_name : Sdf.ValueTypeName or None
        The attribute's value type name as declared (roles included: ``vector3d``),
        when the reader has it.
    """

    token: str
    attr_name: str
    op_type: str
    suffix: str
    inverse: bool
    precision: str
    attribute: Usd.Attribute = field(compare=False, repr=False)
    type_name: Sdf.ValueTypeName | None = field(default=None, compare=False, repr=False)

    def value(self, time: float | None = None) -> np.ndarray | None:
        """The op's value at ``time`` (None = the default time) as float64, or None if
        it has no value there (see the module docstring for the shapes)."""
        return op_value(self.attribute.Get(_time_code(time)), self.op_type, self.attribute.GetPath().pathString)

    def time_samples(self) -> list[float]:
        """The op's authored time samples (sorted), or its spline's knot times."""
        return attribute_times(self.attribute)

    def has_default(self) -> bool:
        """Whether the op has a value at the default time (an authored default)."""
        return self.attribute.Get(Usd.TimeCode.Default()) is not None


@dataclass
class OpStack:
    """A prim's op stack as usd-core evaluates it, plus what usd-core ignores.

    Attributes
    ----------
    prim : str
        Path of the prim.
    order : list of str
        The raw xformOpOrder tokens.
    ops : list of OpInfo
        The ops usd-core evaluates, outermost first (``[translate, rotateXYZ, scale]``
        evaluates to ``S @ R @ T``).
    reset : bool
        ``!resetXformStack!`` present (anywhere, as for usd-core): the parent is ignored.
    issues : list of StackIssue
        Malformed entries, in token order.
    unused : list of str
        Names of authored ``xformOp:*`` attributes not named in xformOpOrder.
    """

    prim: str
    order: list[str]
    ops: list[OpInfo]
    reset: bool
    issues: list[StackIssue]
    unused: list[str]

    def sample_times(self) -> np.ndarray:
        """Sorted union of the ops' authored time samples, shape (T,) float64."""
        return sample_info(op.attribute for op in self.ops)[0]

    def has_default(self) -> bool:
        """False when some op has time samples but no default: usd-core then evaluates
        that op as identity at the default time, a matrix nobody authored."""
        return sample_info(op.attribute for op in self.ops)[1]


def attribute_times(attribute: Usd.Attribute) -> list[float]:
    """An attribute's authored time samples (sorted), or its spline's knot times."""
    times = list(attribute.GetTimeSamples())
    if not times and attribute.HasSpline():
        times = sorted(attribute.GetSpline().GetKnots().keys())
    return times


def sample_info(attributes: Iterable[Usd.Attribute]) -> tuple[np.ndarray, bool]:
    """Of the op attributes of one stack: the sorted union of their time samples (or
    spline knots), shape (T,) float64, and whether every animated one also has a
    default value (False: usd-core evaluates that op as identity at the default time,
    a matrix nobody authored)."""
    times: set[float] = set()
    has_default = True
    default = Usd.TimeCode.Default()
    for attribute in attributes:
        own = attribute_times(attribute)
        if own:
            times.update(own)
            has_default = has_default and attribute.Get(default) is not None
    return np.array(sorted(times), dtype=np.float64), has_default


@lru_cache(maxsize=4096)
def _parse_op_name(name: str) -> tuple[str, str] | None:
    """``xformOp:<type>[:<suffix>]`` -> (type, suffix), or None if not an op name."""
    if not name.startswith(OP_PREFIX):
        return None
    op_type, _, suffix = name[len(OP_PREFIX):].partition(":")
    if op_type not in OP_TYPES:
        return None
    return op_type, suffix


def read_op_stack(prim: Usd.Prim) -> OpStack:
    """Read a prim's op stack from its raw ``xformOpOrder`` tokens.

    Parameters
    ----------
    prim : Usd.Prim
        Any prim; a non-Xformable or one without xformOpOrder gives an empty stack
        (``unused`` still lists its ``xformOp:*`` attributes).

    Returns
    -------
    OpStack
        ``ops`` as usd-core evaluates them (ops before the last ``!resetXformStack!``
        are dropped, as usd-core does; malformed entries are skipped), with every
        skipped or misplaced entry in ``issues``.
    """
    path = prim.GetPath().pathString
    order_attr = prim.GetAttribute("xformOpOrder")
    order = order_attr.Get() if order_attr else None
    # a value of a type usd-core does not know (``tokeo[] xformOpOrder``) is no order, as for usd-core
    tokens = token_strings(order) or []
    attributes = {a.GetName(): a for a in prim.GetAuthoredPropertiesInNamespace("xformOp")
                  if isinstance(a, Usd.Attribute)}

    ops: list[OpInfo] = []
    issues: list[StackIssue] = []
    named: set[str] = set()
    reset = False
    for position, token in enumerate(tokens):
        if token == RESET_TOKEN:
            reset = True
            if position > 0:
                dropped = ", ".join(op.token for op in ops) or "nothing"
                issues.append(StackIssue(path, "misplaced-reset", token,
                                         f"{path}: {RESET_TOKEN} at position {position} of xformOpOrder "
                                         f"(must be first); usd-core drops the ops before it ({dropped})"))
            ops = []
            continue
        inverse = token.startswith(INVERT_PREFIX)
        name = token[len(INVERT_PREFIX):] if inverse else token
        named.add(name)
        parsed = _parse_op_name(name)
        if parsed is None:
            issues.append(StackIssue(path, "unknown-op-token", token,
                                     f"{path}: xformOpOrder entry {token!r} is not an xformOp "
                                     "([!invert!]xformOp:<type>[:suffix]); usd-core ignores it, or fails "
                                     "to evaluate the stack if an attribute of that name exists"))
            continue
        attribute = attributes.get(name)
        if attribute is None:
            kind, what = ("invert-missing-op", "inverts an op with") if inverse else ("missing-op", "has")
            issues.append(StackIssue(path, kind, token,
                                     f"{path}: xformOpOrder entry {token!r} {what} no attribute {name!r}; "
                                     "usd-core skips it"))
            continue
        op_type, suffix = parsed
        type_name = attribute.GetTypeName()
        kind, precision = _VALUE_TYPES.get(_CPP_TYPES.get(str(type_name), ""), ("", ""))
        if kind != _value_kind(op_type):
            issues.append(StackIssue(path, "wrong-value-type", token,
                                     f"{path}: xformOpOrder entry {token!r}: attribute {name!r} holds "
                                     f"{attribute.GetTypeName()}, unusable by op type {op_type!r}; usd-core "
                                     "evaluates it as identity"))
            continue
        ops.append(OpInfo(token, name, op_type, suffix, inverse, precision, attribute, type_name))
    unused = sorted(name for name in attributes if name not in named)
    return OpStack(path, tokens, ops, reset, issues, unused)


_is_op_name = methodcaller("startswith", OP_PREFIX)


def stack_parts(prim: Usd.Prim) -> tuple:
    """What a prim's op stack shape depends on: its ``xformOpOrder`` value (None where
    not authored: the schema gives it no fallback, so it is read only where the prim
    authors it) and the names of its authored ``xformOp:`` properties, a tuple (two
    usd-core calls).  :func:`stack_signature` makes them one hashable key."""
    names = prim.GetAuthoredPropertyNames()
    order = prim.GetAttribute("xformOpOrder").Get() if "xformOpOrder" in names else None
    return order, tuple(filter(_is_op_name, names))


def stack_signature(prim: Usd.Prim) -> tuple:
    """:func:`stack_parts` as one hashable key.  Prims of one signature have the same
    ops, issues and unused names, up to their attributes' value types."""
    order, names = stack_parts(prim)
    return order_key(order), names


def order_key(tokens) -> tuple | str:
    """An exact, hashable key of an xformOpOrder value (a VtTokenArray hashes by
    identity).  ``str()`` joins the tokens with ", ", far cheaper than a tuple of them;
    it is exact when no token holds ", " itself, which the count shows."""
    if not isinstance(tokens, Vt.TokenArray):
        return repr(tokens)
    try:
        text = str(tokens)
    except UnicodeDecodeError:  # a corrupt file's token that is not UTF-8
        return tuple(token_strings(tokens))
    return (len(tokens), text) if text.count(", ") == max(len(tokens) - 1, 0) else repr(tokens)


def read_op_stacks(prims: Sequence[Usd.Prim]) -> list[OpStack]:
    """``[read_op_stack(prim) for prim in prims]``, read once per distinct stack shape.

    The prims are grouped by :func:`stack_signature`; the first of each group is read
    by :func:`read_op_stack`, and every other member gets that stack with its own
    attributes (one ``GetAttribute`` and one type check per op).  A member whose
    attributes hold other value types than the first's (or whose unused names are not
    all attributes), and every member of a group whose stack has issues (their
    messages name the prim), is read on its own.

    Returns
    -------
    list of OpStack
        One per prim, equal to ``read_op_stack(prim)`` (``order`` and ``unused`` lists
        are shared within a group: read them, do not change them).
    """
    stacks: list[OpStack | None] = [None] * len(prims)
    groups: dict[tuple, list[int]] = {}
    for k, prim in enumerate(prims):
        groups.setdefault(stack_signature(prim), []).append(k)
    for (_, authored), members in groups.items():
        first = stacks[members[0]] = read_op_stack(prims[members[0]])
        named = {token.removeprefix(INVERT_PREFIX) for token in first.order}
        if first.issues or first.unused != sorted(n for n in authored if n not in named):
            for k in members[1:]:  # messages name the prim; or an xformOp: relationship
                stacks[k] = read_op_stack(prims[k])
            continue
        names = [op.attr_name for op in first.ops]
        types = [op.type_name for op in first.ops]
        for k in members[1:]:
            prim = prims[k]
            attributes = [prim.GetAttribute(name) for name in names]
            if any(a.GetTypeName() != t for a, t in zip(attributes, types)) or (
                    first.unused and not all(prim.GetAttribute(n) for n in first.unused)):
                stacks[k] = read_op_stack(prim)
                continue
            ops = [_with_attribute(op, a) for op, a in zip(first.ops, attributes)]
            stacks[k] = OpStack(prim.GetPath().pathString, first.order, ops, first.reset, [], first.unused)
    return stacks


def _with_attribute(op: OpInfo, attribute: Usd.Attribute) -> OpInfo:
    """``op`` on another prim's attribute of the same name and type (the frozen
    dataclass's fields copied as they are, without its per-field ``__init__``)."""
    copy = object.__new__(OpInfo)
    copy.__dict__.update(op.__dict__)
    copy.__dict__["attribute"] = attribute
    return copy


def op_value(value, op_type: str | None = None, where: str = "") -> np.ndarray | None:
    """Convert a Gf/Python op value to float64 numpy (None stays None).

    Quaternions become ``(w, x, y, z)``; vectors, scalars and matrices keep their shape.

    Parameters
    ----------
    value
        The attribute's value as usd-core returns it.
    op_type : str, optional
        When given, the value must have that op type's shape
        (:data:`usd_xform.xmath.OP_VALUE_SHAPES`).
    where : str
        The attribute path, for the error message.

    Raises
    ------
    InputError
        ``value`` is not numbers (a corrupt crate file can hold a value of another type
        than its attribute declares, even a ``Payload``), or not of ``op_type``'s shape.
    """
    if value is None:
        return None
    if isinstance(value, (Gf.Quatd, Gf.Quatf, Gf.Quath)):
        imaginary = value.GetImaginary()
        return np.array([value.GetReal(), imaginary[0], imaginary[1], imaginary[2]], dtype=np.float64)
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"corrupt data met while reading it: {where or 'an xformOp'} holds a {type(value).__name__} value, "
                         "not numbers") from None
    if op_type is not None and array.shape != OP_VALUE_SHAPES[op_type]:
        raise InputError(f"corrupt data met while reading it: {where or 'an xformOp'} holds a value of shape {array.shape}, "
                         f"not {OP_VALUE_SHAPES[op_type]} as {op_type} needs")
    return array


def _time_code(time: float | None) -> Usd.TimeCode:
    return Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)


def iter_op_matrices(stack: OpStack, time: float | None = None) -> Iterator[np.ndarray]:
    """Each op's (4, 4) matrix at ``time``, outermost first (identity for an op without
    a value there, as usd-core does); ``!invert!`` applied."""
    for op in stack.ops:
        value = op.value(time)
        if value is None:
            yield np.eye(4)
        else:
            yield op_matrix(op.op_type, value, inverse=op.inverse)


def evaluate_stack(stack: OpStack, time: float | None = None) -> np.ndarray:
    """The local matrix of an op stack at ``time``, in numpy, from the raw op values.

    Parameters
    ----------
    stack : OpStack
    time : float, optional
        Time code; None is the default time.

    Returns
    -------
    ndarray, shape (4, 4)
        ``M = op[-1] @ ... @ op[0]`` (outermost op last in the product: row vectors),
        leaving out the adjacent ``X``/``!invert!X`` pairs usd-core skips; equal to
        ``UsdGeom.Xformable.GetLocalTransformation`` to ~1e-12.
    """
    return compose_ops(list(iter_op_matrices(stack, time)), tokens=[op.token for op in stack.ops])
