"""The rows of the speed targets: a measured run against its floor timed in the same
run, each a whole fresh process, alternated, the median of ``repeat`` runs of each.

    from rows import alternate_median, print_row, process_figures

``process_figures(command)`` times one process end to end (interpreter start, imports,
output included): wall seconds and CPU seconds (user + system of it and its children,
every thread: on a loaded machine the steadier figure).  ``alternate_median`` runs
each command of a row in turn (a, b, a, b, ...), so that a change of load hits every
one alike, and keeps the median of each figure.  ``print_row`` prints the row with its
ratio to the floor, wall and CPU, next to its target.
"""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import time
from collections.abc import Callable


def process_figures(command: list[str], env: dict | None = None, ok: tuple[int, ...] = (0, 1)) -> dict:
    """Wall and CPU seconds of ``command`` run to its end (its output discarded; exit
    status in ``ok``, else the run stops with its stderr)."""
    before, start = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    done = subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, check=False)
    seconds, after = time.perf_counter() - start, resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in ok:
        raise SystemExit(f"{' '.join(command)} failed ({done.returncode}):\n{done.stderr.decode()[-3000:]}")
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    return {"seconds": seconds, "cpu_seconds": cpu}


def alternate_median(runs: dict[str, Callable[[], dict]], repeat: int) -> dict[str, dict]:
    """Each of ``runs`` (name -> callable returning figures) ``repeat`` times in turn;
    per name, the median of each numeric figure and the runs' wall seconds."""
    results: dict[str, list[dict]] = {name: [] for name in runs}
    for _ in range(repeat):
        for name, run in runs.items():
            results[name].append(run())
    return {name: {**{key: statistics.median(r[key] for r in rs) for key in rs[0] if isinstance(rs[0][key], float)},
                   "walls": [round(r["seconds"], 3) for r in rs]}
            for name, rs in results.items()}


def print_row(label: str, run: dict, floor: dict, target: float, floor_label: str) -> None:
    """One target row: the run and its floor (median wall and CPU seconds) and their
    ratios, next to the target ratio."""
    wall, cpu = run["seconds"] / floor["seconds"], run["cpu_seconds"] / floor["cpu_seconds"]
    print(f"{label}\n  {run['seconds']:.3f} s wall, {run['cpu_seconds']:.3f} s CPU  vs  {floor_label}: "
          f"{floor['seconds']:.3f} s wall, {floor['cpu_seconds']:.3f} s CPU\n"
          f"  ratio: wall {wall:.2f}x, CPU {cpu:.2f}x  (target <= {target:g}x; runs {run['walls']} vs "
          f"{floor['walls']}; load {os.getloadavg()[0]:.1f})")
