"""The ``--timeout SECONDS`` and ``--max-memory MB`` options of the subcommands that read USD files.

Every file is read in a worker process (:mod:`usd_xform.isolation`): a file on which
usd-core hangs, allocates without bound or crashes becomes a one-line error naming
it (exit 2) instead of a stuck or dead command.  ``check`` stops a file after 600 s
by default, so that a pre-commit hook or a ``check DIR`` over a library always ends;
the single-file commands have no default time limit (they run while someone
watches).  Memory defaults to 80 % of the machine's physical memory shared among the
``--jobs`` workers (on a Dask cluster: each Dask worker's memory limit shared among
its threads); 0 turns either limit off.
"""

from __future__ import annotations

import argparse

from usd_xform.errors import UsageError
from usd_xform.isolation import Limits, default_memory_mb, own_memory_mb

#: ``check``'s default per-file time limit, in seconds.
CHECK_TIMEOUT = 600.0

#: Data memory a worker needs beyond what the command had at start (one small file).
_HEADROOM_MB = 64


def add_limit_options(parser: argparse.ArgumentParser, timeout: float | None) -> None:
    """Add ``--timeout`` (default ``timeout``; None = no limit) and ``--max-memory``."""
    group = parser.add_argument_group("limits (each file is read in a worker process)")
    default = "none" if timeout is None else f"{timeout:g}"
    group.add_argument("--timeout", type=float, default=timeout, metavar="SECONDS",
                       help=f"stop reading a file after SECONDS and report it as an error (default {default}; 0 = none)")
    group.add_argument("--max-memory", type=int, default=None, metavar="MB",
                       help="memory one file's worker may use (heap, RLIMIT_DATA), in MiB; past it the file is an error "
                       "(default: 80%% of physical memory shared among the workers; 0 = none)")


def limits_from(args: argparse.Namespace, workers: int | None = 1) -> Limits:
    """The :class:`Limits` of parsed ``--timeout`` / ``--max-memory`` (0 = none); without
    ``--max-memory``, this machine's default for ``workers`` processes, or none when
    ``workers`` is None (on a cluster, each Dask worker sets its own)."""
    if args.timeout is not None and args.timeout < 0:
        raise UsageError(f"--timeout must be >= 0 seconds, got {args.timeout:g}")
    if args.max_memory is not None:
        memory = args.max_memory
    else:
        memory = 0 if workers is None else default_memory_mb(workers)
    if memory < 0:
        raise UsageError(f"--max-memory must be >= 0 MB, got {memory}")
    floor = own_memory_mb() + _HEADROOM_MB
    if 0 < memory < floor:
        raise UsageError(f"--max-memory {memory} MB is too little: the tool itself takes about "
                         f"{floor - _HEADROOM_MB} MB before reading a file; give at least {floor}")
    return Limits(timeout=args.timeout or None, memory_mb=memory or None)
