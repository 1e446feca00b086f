"""``usd-xform mirror``: copy one side of a rig onto the other (or swap them).

Examples::

    usd-xform mirror rig.usda -o rig.mirrored.usda
    usd-xform mirror rig.usda --overlay fix.usda --mode behavior --plane yz --from right
    usd-xform mirror robot.usda --in-place --root /robot --plane xz --mode symmetric
    usd-xform mirror rig.usda --dry-run --format json       # pairs, plane and mode fits only
    usd-xform mirror rig.usda -o rig.mirrored.usda --report mirror.html   # with an HTML report
"""

from __future__ import annotations

import argparse
from functools import partial

from usd_xform.cli._limits import add_limit_options, limits_from
from usd_xform.cli._output import add_output_options, add_report_options, emit_model_report, output_mode, written_file
from usd_xform.isolation import run_isolated
from usd_xform.mirror.api import MirrorOptions, MirrorReport, RigReport, measure_file, mirror_file
from usd_xform.mirror.naming import BUILTIN_PATTERNS


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "mirror",
        help="mirror left/right joints of a UsdSkel skeleton or an Xform hierarchy",
        description=(
            "Pair left/right joints (by name, then by mirrored position), find the mirror plane\n"
            "and convention, and copy one side onto the other.  Skeletons are mirrored in skeleton\n"
            "space (bindTransforms, restTransforms and SkelAnimation samples); Xform hierarchies\n"
            "in world space or in the space of --root."
        ),
        epilog="examples:" + __doc__.split("Examples::", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("file", metavar="FILE", help="USD file (.usda, .usdc, .usd, .usdz)")
    out = parser.add_mutually_exclusive_group(required=True)
    add_output_options(out, "the mirrored rig")
    out.add_argument("--dry-run", action="store_true", help="only measure: pairs, plane, every mode's fit")
    rig = parser.add_mutually_exclusive_group()
    rig.add_argument("--skeleton", metavar="PRIM", help="mirror only this Skeleton")
    rig.add_argument("--root", metavar="PRIM", help="mirror the Xform hierarchy below PRIM, in its space")
    parser.add_argument("--plane", choices=["yz", "xz", "xy", "auto"], default="auto",
                        help="mirror plane (yz: normal X); auto fits it to the pairs (default)")
    parser.add_argument("--offset", type=float, metavar="D", help="plane position along its normal (default 0)")
    parser.add_argument("--mode", choices=["behavior", "orientation", "symmetric", "reflection", "auto"],
                        default="auto", help="mirror convention; auto: the one the rig's pairs follow (default)")
    side = parser.add_mutually_exclusive_group()
    side.add_argument("--from", dest="source", choices=["left", "right"], default="left",
                      help="side copied onto the other (default left)")
    side.add_argument("--swap", action="store_true", help="exchange the two sides (flip a pose)")
    parser.add_argument("--pair-pattern", action="append", default=[], metavar="LEFT=RIGHT",
                        help="side tokens to swap (e.g. Lft=Rgt), or a built-in pattern name; repeatable; "
                        f"tried before the built-ins ({', '.join(p.name for p in BUILTIN_PATTERNS)})")
    parser.add_argument("--no-builtin-patterns", action="store_true", help="only use --pair-pattern")
    parser.add_argument("--no-geometric", action="store_true", help="do not pair by mirrored position")
    parser.add_argument("--position-tolerance", type=float, default=None, metavar="F",
                        help="geometric pairing tolerance, fraction of the rig size (default 0.01)")
    parser.add_argument("--angle-tolerance", type=float, default=None, metavar="DEG",
                        help="degrees within which a pair follows a mode (default 1)")
    parser.add_argument("--ops", choices=["preserve", "common", "matrix"], default="preserve",
                        help="how Xform prims' op stacks are authored (default: keep their shape)")
    parser.add_argument("--time", type=float, default=None, metavar="T",
                        help="time at which Xform rigs are measured (default: the default value)")
    add_report_options(parser, ("text", "json", "html"))
    add_limit_options(parser, timeout=None)
    parser.set_defaults(func=run)


def options_from(args) -> MirrorOptions:
    """The :class:`MirrorOptions` of parsed arguments (pydantic validates the values)."""
    values = dict(
        plane=args.plane,
        offset=args.offset,
        mode=args.mode,
        source=args.source,
        swap=args.swap,
        skeleton=args.skeleton,
        root=args.root,
        pair_patterns=args.pair_pattern,
        builtin_patterns=not args.no_builtin_patterns,
        geometric=not args.no_geometric,
        ops=args.ops,
        time=args.time,
    )
    if args.position_tolerance is not None:
        values["position_tolerance"] = args.position_tolerance
    if args.angle_tolerance is not None:
        values["angle_tolerance"] = args.angle_tolerance
    from pydantic import ValidationError

    from usd_xform.errors import UsageError

    try:
        return MirrorOptions(**values)
    except ValidationError as exc:
        first = exc.errors()[0]
        raise UsageError(f"--{'-'.join(map(str, first['loc'])).replace('_', '-')}: {first['msg']}") from None


def run(args) -> int:
    options = options_from(args)
    if args.dry_run:
        job = partial(measure_file, args.file, options)
    else:
        mode, output = output_mode(args)
        job = partial(mirror_file, args.file, options, output=output, mode=mode)
    report = run_isolated(job, (), limits_from(args), args.file, writes=written_file(args, args.file))
    from usd_xform.mirror.html import render_html

    emit_model_report(args, report, render_text, render_html)
    return 0


def _num(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g}"


def _rig_text(rig: RigReport) -> list[str]:
    plane = rig.plane
    how = f"fitted, residual {_num(plane.residual)}" if plane.fitted else f"given, residual {_num(plane.residual)}"
    fits = "; ".join(
        f"{f.mode} {f.within}/{f.pairs}" + (f" (max {_num(f.max_angle)} deg)" if f.pairs else "") for f in rig.mode.fits
    )
    mode = rig.mode.mode or "none fits"
    lines = [
        f"{rig.kind} {rig.path} ({rig.space} space)",
        f"  plane {plane.plane} at {plane.offset:.6g} ({how}; rig size {_num(plane.rig_size)})",
        f"  mode {mode}{' (auto)' if rig.mode.auto else ''}; fits within {rig.mode.tolerance:g} deg: {fits}",
    ]
    if rig.direction:
        lines.append(f"  direction {rig.direction}")
    lines.append(f"  {len(rig.pairs)} pairs:")
    width = max((len(p.left) for p in rig.pairs), default=0)
    for p in rig.pairs:
        change = "" if p.moved is None else f"  moved {_num(p.moved)} rotated {_num(p.rotated)} deg"
        lines.append(
            f"    {p.left.ljust(width)} <-> {p.right}  [{p.method}]  "
            f"pos err {_num(p.position_error)} angle {_num(p.angle_error)} deg{change}"
        )
    lines.append(f"  center ({len(rig.center)}): {', '.join(rig.center) or '-'}")
    lines.append(f"  unpaired ({len(rig.unpaired)}): {', '.join(u.path for u in rig.unpaired) or '-'}")
    if rig.animation is not None:
        a = rig.animation
        lines.append(f"  animation {a.path}: {a.joints} joints, {a.samples} samples written")
        if a.not_animated:
            lines.append(f"    not animated (rest pose kept): {', '.join(a.not_animated)}")
    for note in rig.notes:
        lines.append(f"  note: {note}")
    return lines


def render_text(report: MirrorReport) -> str:
    """The report for people: per rig, plane, mode fits, then one line per pair."""
    head = report.file if report.output is None else f"{report.file} -> {report.output} ({report.edit_mode})"
    lines = [head if report.output is not None else f"{head} (measured, nothing written)"]
    for rig in report.rigs:
        lines += _rig_text(rig)
    for skipped in report.skipped:
        lines.append(f"skipped {skipped.path}: {skipped.reason}")
    return "\n".join(lines)
