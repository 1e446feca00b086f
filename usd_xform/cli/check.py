"""``usd-xform check PATH... [--format text|json|sarif|html] [--report FILE] [--fail-on LEVEL] [--select RULE,...]
[--extend-select RULE,...] [--ignore RULE,...] [--shear-tolerance DEG] [--time T] [--jobs N | --scheduler ADDRESS]
[--timeout SECONDS] [--max-memory MB] [--show-suppressed] [--config FILE | --isolated] [--baseline FILE]
[--write-baseline FILE] [--no-cache] [--fix [--unsafe-fixes] (-o OUT | --overlay OUT | --in-place)]``.

Checks the transforms of every prim, joint and time sample of USD files; directories
are walked for .usd/.usda/.usdc/.usdz files.  Exit status: 0 when no finding is at
or above --fail-on (default error), 1 when one is, 2 on a usage error or when an
input cannot be read (each such file is named on stderr; the others are still
checked).  Rules are named by slug or code (see `usd-xform rules`); without --select
the default selection runs (every rule but those marked off by default), --select
ALL runs every rule, --extend-select adds rules to the selection.

A prim's customData usdXform:ignore (a string[] of rule codes or slugs, or ALL)
suppresses those rules' findings on the prim and everything below it, through
references too; the summary counts them, --show-suppressed lists them, and
unused-suppression (XF025) reports entries that suppress nothing (--fix removes them).

The report goes to standard output, or with --report FILE to FILE (written
atomically; a FILE ending in .html gets the HTML report unless --format says
otherwise).  --format html is one self-contained page: the findings grouped by
rule and cause, each matrix finding drawn as its basis axes beside what the fix
makes of them.  -o/--overlay/--in-place name where --fix writes the fixed layer.

Files are checked --jobs at a time (default: one per CPU this process may use); a
single large file has its prims read by --jobs processes instead, and its op-stack
rules and asymmetric-pair run in a second process beside the others (--jobs 1: one).
Each file is read in a worker process: a file on which usd-core hangs (stopped
after --timeout, default 600 s), runs out of memory (--max-memory) or crashes is
reported as that file's one-line error, and the other files are still checked.

With --scheduler ADDRESS (or $USD_XFORM_SCHEDULER) the files are checked on a Dask
cluster instead (pip install 'usd-xform[dask]'): tcp://HOST:PORT of a running
`dask scheduler`, or local:N to start N worker processes here.  The workers need
the same usd-xform version and the same paths to the files; each file is read in a
worker process there too, under the same limits, and the report is the same as
here.  The cluster's worker threads decide how many files run at once: --jobs and
--scheduler do not go together, and an explicit --jobs runs here even when
$USD_XFORM_SCHEDULER is set.  Fixes work on a cluster too (the workers write them).

Settings not given on the command line come from the project config: the nearest
usd-xform.toml, .usd-xform.toml or pyproject.toml [tool.usd-xform] upward from each
file (its keys are these options in kebab case, plus per-path-ignores; see
`usd-xform config PATH`), --config FILE for every file, none with --isolated.
--write-baseline FILE records the findings; with --baseline FILE the findings it
records are known and do not count toward --fail-on (text lists the new ones and
"N new, M known (baseline), K gone").  Unchanged files (bytes, composed layers,
options) are taken from the result cache: $USD_XFORM_CACHE_DIR, else .usd-xform-cache/
beside the config, else $XDG_CACHE_HOME/usd-xform; --no-cache turns it off.
"""

from __future__ import annotations

import argparse
import os
import sys
from contextlib import nullcontext

from usd_xform.check import FixOptions, check_paths, collect_files, selected_rules
from usd_xform.report.baseline import Comparison, compare, load_baseline, write_baseline
from usd_xform.check.cache import ResultCache
from usd_xform.check.options import MAX_INSTANCE_FINDINGS
from usd_xform.cli._limits import CHECK_TIMEOUT, add_limit_options, limits_from
from usd_xform.cli._output import add_output_options, add_report_options, emit_report, output_mode, report_format
from usd_xform.cluster import SCHEDULER_ENV, connect, scheduler_address
from usd_xform.config import Settings, setting_defaults
from usd_xform.conventions import SHEAR_TOLERANCE_DEG
from usd_xform.errors import UsageError
from usd_xform.report import Severity, render_json, render_sarif, render_text
from usd_xform.report.text import format_file

FAIL_ON = ("error", "warning", "info", "never")


def default_jobs() -> int:
    """``--jobs`` when not given, as ruff and pytest-xdist's ``-n auto``: the CPUs this
    process may run on (``os.sched_getaffinity``; ``os.cpu_count`` where that is missing)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _names(value: str) -> list[str]:
    return [v.strip() for v in value.split(",") if v.strip()]


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "check",
        help="check transforms (shear, reflections, singular scales, broken op stacks, ...)",
        description=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_arguments(parser)
    for action in parser._actions:  # what is not given is taken from the config, then the default
        if action.option_strings and action.dest != "help":
            action.default = argparse.SUPPRESS
    parser.set_defaults(func=run)


def settings_parser() -> argparse.ArgumentParser:
    """The check's options with their defaults, alone: what :mod:`usd_xform.config`
    derives the config keys, their types and defaults from."""
    parser = argparse.ArgumentParser(prog="usd-xform check", add_help=False)
    _add_arguments(parser)
    return parser


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("paths", nargs="+", metavar="PATH", help="USD files or directories")
    add_report_options(parser, ("text", "json", "sarif", "html"))
    parser.add_argument("--fail-on", choices=FAIL_ON, default="error",
                        help="exit 1 when a finding is at or above this severity (default error)")
    parser.add_argument("--select", type=_names, action="extend", metavar="RULE[,RULE]",
                        help="only these rules (slugs or codes, ALL for every rule; repeatable; "
                             "default: the rules on by default, see `usd-xform rules`)")
    parser.add_argument("--extend-select", type=_names, action="extend", default=[], metavar="RULE[,RULE]",
                        help="add these rules to the selection (slugs or codes; repeatable)")
    parser.add_argument("--ignore", type=_names, action="extend", default=[], metavar="RULE[,RULE]",
                        help="skip these rules (slugs or codes; repeatable)")
    parser.add_argument("--shear-tolerance", type=float, default=SHEAR_TOLERANCE_DEG, metavar="DEG",
                        help=f"largest deviation from 90 degrees between basis rows that is not shear (default {SHEAR_TOLERANCE_DEG:g})")
    parser.add_argument("--max-instance-findings", type=int, default=MAX_INSTANCE_FINDINGS, metavar="N",
                        help="list at most N findings of a rule per PointInstancer array, and count the others in one "
                             f"more finding (0: no limit; default {MAX_INSTANCE_FINDINGS})")
    parser.add_argument("--show-suppressed", action="store_true",
                        help="also list the findings suppressed by usdXform:ignore entries in the assets "
                             "(text, json, sarif: with suppressions of kind inSource)")
    parser.add_argument("--time", type=float, metavar="T",
                        help="check only time code T (default: the default value and every authored sample)")
    parser.add_argument("--jobs", "-j", type=int, metavar="N",
                        help="check N files in parallel; a single large file has its prims read by N processes "
                             f"(default: the cores this process may use, {default_jobs()} here; 1 = one process)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help=f"check the files on the Dask scheduler at ADDRESS: tcp://HOST:PORT, or local:N to start "
                             f"N local worker processes (default ${SCHEDULER_ENV}; needs usd-xform[dask])")
    add_limit_options(parser, CHECK_TIMEOUT)
    project = parser.add_argument_group("project (config, baseline, cache)")
    project.add_argument("--config", metavar="FILE",
                         help="take the settings from FILE for every file (default: the nearest usd-xform.toml, "
                              ".usd-xform.toml or pyproject.toml [tool.usd-xform] upward from each file)")
    project.add_argument("--isolated", action="store_true", help="read no config file")
    project.add_argument("--baseline", metavar="FILE",
                         help="findings recorded in FILE are known: they do not count toward --fail-on")
    project.add_argument("--write-baseline", metavar="FILE",
                         help="record this run's findings in FILE (atomically; entries of files not checked are kept)")
    project.add_argument("--no-cache", action="store_true",
                         help="neither read nor write the result cache ($USD_XFORM_CACHE_DIR, else .usd-xform-cache/ "
                              "beside the config, else $XDG_CACHE_HOME/usd-xform)")
    fixing = parser.add_argument_group("fixes")
    fixing.add_argument("--fix", action="store_true", help="apply the safe fixes")
    fixing.add_argument("--unsafe-fixes", action="store_true", help="with --fix, also apply fixes that change the look")
    where = fixing.add_mutually_exclusive_group()
    add_output_options(where, "the fixes (one input file)")


def _fix_options(args: argparse.Namespace, files: list[str]) -> FixOptions | None:
    mode, destination = output_mode(args)
    if not args.fix:
        if mode or args.unsafe_fixes:
            hint = "; the report goes to standard output or to --report FILE" if mode == "output" else ""
            raise UsageError(f"-o/--overlay/--in-place/--unsafe-fixes need --fix (they say where the fixed layer goes){hint}")
        return None
    if mode is None:
        raise UsageError("--fix needs where to write: -o OUT, --overlay OUT or --in-place")
    if destination and len(files) != 1:
        raise UsageError(f"-o/--overlay take one input file, got {len(files)}; use --in-place for several")
    return FixOptions(mode=mode, output=destination, unsafe=args.unsafe_fixes)


def _progress(done: int, total: int, file: str) -> None:
    sys.stderr.write(f"\r\x1b[K[{done}/{total}] {file}" + ("\n" if done == total else ""))
    sys.stderr.flush()


def _render(report, rules, fmt: str, show_suppressed: bool, baseline: Comparison | None) -> str:
    if fmt == "json":
        return render_json(report, show_suppressed=show_suppressed, baseline=baseline)
    if fmt == "sarif":
        return render_sarif(report, rules, show_suppressed=show_suppressed, baseline=baseline)
    if fmt == "html":
        from usd_xform.check.matrices import finding_matrices
        from usd_xform.report.html import render_html

        return render_html(report, rules, matrices=finding_matrices)
    return render_text(report, show_suppressed=show_suppressed, baseline=baseline)


def _settings(args: argparse.Namespace) -> tuple[argparse.Namespace, Settings]:
    """Every option's value (the command line's, else the run's config's, else its
    default) and the :class:`~usd_xform.config.Settings` behind them."""
    given = vars(args)
    keys = setting_defaults()
    settings = Settings.of({d: v for d, v in given.items() if d in keys}, given.get("config"), given.get("isolated", False))
    everything = {a.dest: a.default for a in settings_parser()._actions}
    return argparse.Namespace(**{**everything, **settings.values(), **given}), settings


def _validate(args: argparse.Namespace, settings: Settings) -> None:
    if args.shear_tolerance < 0:
        raise UsageError(f"{settings.name('shear_tolerance')} must be >= 0, got {args.shear_tolerance:g}")
    if args.jobs is not None and args.jobs < 1:
        raise UsageError(f"{settings.name('jobs')} must be >= 1, got {args.jobs}")
    if args.max_instance_findings < 0:
        raise UsageError(f"{settings.name('max_instance_findings')} must be >= 0, got {args.max_instance_findings}")
    if args.jobs is not None and args.scheduler:
        raise UsageError("--jobs and --scheduler do not go together: on a cluster the Dask workers' threads "
                         "decide how many files run at once")


def run(args: argparse.Namespace) -> int:
    args, settings = _settings(args)
    _validate(args, settings)
    address = None if args.jobs is not None else scheduler_address(args.scheduler)
    jobs = args.jobs or default_jobs()
    files = collect_files(args.paths)
    per_file = {f: settings.file_options(f) for f in files}  # every config read (and refused) before any work
    options = settings.file_options(".") if not files else per_file[files[0]]
    rules = sorted({r.code: r for o in {o.model_dump_json(): o for o in [options, *per_file.values()]}.values()
                    for r in selected_rules(o)}.values(), key=lambda r: r.code)
    fix = _fix_options(args, files)
    baseline = load_baseline(args.baseline) if args.baseline else None
    cache = None if args.no_cache or fix is not None else ResultCache(settings.discovery)
    limits = limits_from(args, workers=None if address else min(jobs, max(1, len(files))))
    progress = _progress if sys.stderr.isatty() else None
    with connect(address) if address else nullcontext() as client:
        report = check_paths(files, options, fix=fix, jobs=jobs, progress=progress, limits=limits, client=client,
                             default_memory=args.max_memory is None, options_of=per_file.get, cache=cache)

    for error in report.summary.errors:
        print(f"usd-xform check: {format_file(error.file)}: {error.message}", file=sys.stderr)
    if args.write_baseline:
        write_baseline(args.write_baseline, report, previous=baseline)
        baseline = load_baseline(args.write_baseline)
    compared = compare(report, baseline) if baseline is not None else None
    emit_report(args, _render(report, rules, report_format(args), args.show_suppressed, compared))
    for file_report in report.files:
        if file_report.output and file_report.fixed:
            print(f"usd-xform check: fixed {len(file_report.fixed)} finding(s) in {file_report.file} -> {file_report.output}",
                  file=sys.stderr)

    if report.summary.errors:
        return 2
    worst = report.worst() if compared is None else compared.worst_new()
    if args.fail_on == "never" or worst is None:
        return 0
    return 1 if worst.rank >= Severity(args.fail_on).rank else 0


__all__ = ["register", "run"]
