"""Benchmark: ``usd-xform check DIR`` over an unchanged library, warm cache against cold.

Writes N files (default 400) of P Xform prims each (default 2,000: a hierarchy of
translate/rotateXYZ/scale stacks, 20 prims per group; every file also has one
negative scale and one sheared matrix, so every report has findings), then runs, each
in a fresh process and with a result cache of its own (``USD_XFORM_CACHE_DIR``):

(a) ``--no-cache``: today's price of a check;
(b) cold: the cache empty (every file checked, its entry written);
(c) warm: the same command again, nothing changed.

and prints the seconds, the ratios (c)/(b) (the issue asks for at most 10%) and
(b)/(a) (what writing the cache costs), and checks that the three reports (JSON) are
byte for byte the same.

    python bench/bench_cache.py                       # 400 files of 2,000 prims
    python bench/bench_cache.py --files 100 --prims 500
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GROUP = 20


def usda(index: int, prims: int) -> str:
    """A file of ``prims`` Xforms: /World, groups of GROUP children, a reflection and a shear."""
    lines = ["#usda 1.0", '(\n    defaultPrim = "World"\n)', 'def Xform "World"', "{",
             f"    double3 xformOp:translate = ({index}, 0, 0)", '    uniform token[] xformOpOrder = ["xformOp:translate"]']
    made = 1
    group = 0
    while made < prims - 2:
        lines += [f'    def Xform "G{group}"', "    {", f"        float3 xformOp:rotateXYZ = (0, {group % 90}, 0)",
                  '        uniform token[] xformOpOrder = ["xformOp:rotateXYZ"]']
        made += 1
        for child in range(min(GROUP - 1, prims - 2 - made)):
            lines += [f'        def Xform "C{child}"', "        {",
                      f"            double3 xformOp:translate = ({child}, {group}, 0)",
                      f"            float3 xformOp:rotateXYZ = ({child % 45}, 0, {group % 30})",
                      "            float3 xformOp:scale = (1, 1, 1)",
                      '            uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ", "xformOp:scale"]',
                      "        }"]
            made += 1
        lines.append("    }")
        group += 1
    lines += ['    def Xform "Mirrored"', "    {", "        float3 xformOp:scale = (-1, 1, 1)",
              '        uniform token[] xformOpOrder = ["xformOp:scale"]', "    }",
              '    def Xform "Sheared"', "    {",
              "        matrix4d xformOp:transform = ( (1, 0, 0, 0), (0.5, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1) )",
              '        uniform token[] xformOpOrder = ["xformOp:transform"]', "    }", "}"]
    return "\n".join(lines) + "\n"


def timed(args: list[str], env: dict) -> tuple[float, subprocess.CompletedProcess]:
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "usd_xform", *args], capture_output=True, text=True, env=env)
    seconds = time.perf_counter() - start
    if proc.returncode not in (0, 1):
        raise SystemExit(f"usd-xform {' '.join(args)} failed ({proc.returncode}): {proc.stderr.strip()}")
    return seconds, proc


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--files", type=int, default=400)
    parser.add_argument("--prims", type=int, default=2000)
    args = parser.parse_args()

    with tempfile.TemporaryDirectory(prefix="bench-cache-") as tmp:
        library = Path(tmp) / "library"
        library.mkdir()
        for i in range(args.files):
            (library / f"asset-{i:04}.usda").write_text(usda(i, args.prims))
        env = {**os.environ, "USD_XFORM_CACHE_DIR": str(Path(tmp) / "cache")}
        command = ["check", str(library), "--format", "json", "--isolated"]
        none_s, none = timed([*command, "--no-cache"], env)
        cold_s, cold = timed(command, env)
        warm_s, warm = timed(command, env)
        entries = sum(1 for _ in (Path(tmp) / "cache").rglob("*.json"))
    if not (none.stdout == cold.stdout == warm.stdout):
        raise SystemExit("the reports differ")
    findings = none.stdout.count('"code": ')
    print(f"{args.files} files of {args.prims:,} prims ({findings} findings, {entries} cache entries); "
          f"{os.cpu_count()} CPUs; reports byte for byte equal")
    print(f"  (a) --no-cache  {none_s:8.2f} s")
    print(f"  (b) cold cache  {cold_s:8.2f} s   (b)/(a) = {cold_s / none_s:.2f}")
    print(f"  (c) warm cache  {warm_s:8.2f} s   (c)/(b) = {warm_s / cold_s:.3f}  ({100 * warm_s / cold_s:.1f}% of cold)")
    return 0 if warm_s <= 0.1 * cold_s else 1


if __name__ == "__main__":
    sys.exit(main())
