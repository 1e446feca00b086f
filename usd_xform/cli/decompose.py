"""``usd-xform decompose FILE [--prim PATH ...] [--time T] [--order XYZ] [--format text|json]
[--timeout SECONDS] [--max-memory MB]``.

Prints, per Xformable prim, its local and world matrices and the local matrix's
translate / rotate / scale / shear.  JSON is a list of the records of
:func:`usd_xform.decompose.decompose_stage`.  The file is read in a worker process
(see ``--timeout`` and ``--max-memory``).
"""

from __future__ import annotations

import argparse
import json

from usd_xform.cli._limits import add_limit_options, limits_from
from usd_xform.conventions import RotationOrder
from usd_xform.decompose import decompose_stage
from usd_xform.isolation import run_isolated
from usd_xform.read import open_stage


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "decompose",
        help="print translate/rotate/scale/shear of prims' local transforms",
        description=__doc__.split("\n\n", 1)[1],
    )
    parser.add_argument("file", metavar="FILE", help="a .usd/.usda/.usdc/.usdz file")
    parser.add_argument("--prim", action="append", metavar="PATH", help="only this prim (repeatable); default every Xformable")
    parser.add_argument("--time", type=float, metavar="T", help="time code (default: the default time)")
    parser.add_argument(
        "--order",
        type=str.upper,
        choices=[o.value for o in RotationOrder],
        help="euler order for rotate (default: the prim's own rotate op order, else XYZ)",
    )
    parser.add_argument("--format", choices=("text", "json"), default="text")
    add_limit_options(parser, timeout=None)
    parser.set_defaults(func=run)


def decompose_file(file: str, prims: list[str] | None, time: float | None, order: str | None) -> list[dict]:
    """The records of :func:`usd_xform.decompose.decompose_stage` for ``file`` (run in the worker)."""
    return decompose_stage(open_stage(file), prims=prims, time=time, order=order)


def run(args: argparse.Namespace) -> int:
    records = run_isolated(decompose_file, (args.file, args.prim, args.time, args.order), limits_from(args), args.file)
    if args.format == "json":
        print(json.dumps(records, indent=2))
    else:
        print(render_text(records))
    return 0


def _num(value: float, width: int = 11) -> str:
    """A number for the text view: 6 significant digits, rounding-noise below 1e-12 shown as 0."""
    return f"{(0.0 if abs(value) < 1e-12 else value):{width}.6g}"


def _vec(values) -> str:
    return " ".join(_num(v) for v in values)


def render_text(records: list[dict]) -> str:
    """Aligned text: a block per prim with components and both matrices."""
    blocks = []
    for rec in records:
        when = "default" if rec["time"] is None else f"{rec['time']:g}"
        flags = [name for name in ("singular", "projective") if rec[name]]
        lines = [f"{rec['prim']}  @{when}" + (f"  [{', '.join(flags)}]" if flags else "")]
        rows = [
            ("translate", _vec(rec["translate"])),
            (f"rotate{rec['rotation_order']}", _vec(rec["rotate"])),
            ("quaternion", _vec(rec["quaternion"])),
            ("scale", _vec(rec["scale"])),
            ("shear", _vec(rec["shear"])),
            ("determinant", _num(rec["determinant"])),
            ("shear angle", _num(rec["shear_angle"]) + " deg"),
        ]
        for label in ("local", "world"):
            for r, row in enumerate(rec[label]):
                rows.append((label if r == 0 else "", _vec(row)))
        lines += [f"  {label:<12} {value}" for label, value in rows]
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) if blocks else "(no Xformable prims)"
