"""Long fuzz run of the file-reading path: byte mutations of valid usda/usdc/usdz files
read by ``open_stage`` + ``check_file`` in an isolated, memory-limited child process.

The same target and mutations as ``tests/hostile/test_fuzz.py`` (which runs a short,
derandomized hypothesis search in CI), here with fresh randomness for as long as asked.
Every case that misbehaves (the reader died or hung, something raised instead of being
reported, an error that is not one line or is an internal error, the input changed)
is saved to ``--out`` with its mutation list, for a regression test.

    python bench/fuzz_read.py                     # 10 minutes
    python bench/fuzz_read.py --seconds 60 --seed 3 --memory-mb 0   # no memory limit
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from hostile.fuzzing import MEMORY_MB, IsolatedReader, mutate, problems, random_ops, seeds  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=600, help="how long to run (default 600)")
    parser.add_argument("--seed", type=int, default=None, help="random seed (default: from the clock)")
    parser.add_argument("--memory-mb", type=int, default=MEMORY_MB, help=f"reader address-space limit (default {MEMORY_MB}; 0 = none)")
    parser.add_argument("--out", type=Path, default=Path("fuzz-findings"), help="where failing cases go")
    args = parser.parse_args()

    seed = args.seed if args.seed is not None else int(time.time())
    rng = random.Random(seed)
    work = Path(tempfile.mkdtemp(prefix="usd-xform-fuzz-"))
    originals = seeds(work / "seeds")
    reader = IsolatedReader(args.memory_mb)
    outcomes: Counter = Counter()
    slowest: list[tuple[float, str]] = []
    failures = 0
    cases = 0
    end = time.monotonic() + args.seconds
    print(f"fuzzing open_stage + check_file for {args.seconds:g} s, seed {seed}, reader limit {args.memory_mb} MiB")
    try:
        while time.monotonic() < end:
            name = rng.choice(sorted(originals))
            ops = random_ops(rng)
            data = mutate(originals[name], ops)
            path = work / f"case{cases}{Path(name).suffix}"
            path.write_bytes(data)
            started = time.perf_counter()
            outcome = reader.read(path)
            elapsed = time.perf_counter() - started
            slowest = sorted([*slowest, (elapsed, f"{name} {ops}")], reverse=True)[:5]
            found = problems(outcome, data, path.read_bytes())
            kind = ("crashed" if "crashed" in outcome else "hung" if "hung" in outcome else
                    "raised" if outcome.get("raised") else "unreadable" if outcome.get("error") else "read")
            outcomes[kind] += 1
            if found:
                failures += 1
                args.out.mkdir(parents=True, exist_ok=True)
                saved = args.out / f"{seed}-{cases}{Path(name).suffix}"
                saved.write_bytes(data)
                saved.with_suffix(saved.suffix + ".json").write_text(
                    json.dumps({"seed_file": name, "ops": ops, "problems": found, "outcome": outcome}, indent=2, default=str))
                print(f"FAIL {saved}: {found[0][:300]}")
            path.unlink()
            cases += 1
    finally:
        reader.close()
    rate = cases / args.seconds
    print(f"\n{cases} cases ({rate:.0f}/s): " + ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items())))
    print(f"{failures} failing case(s)" + (f", saved in {args.out}" if failures else ""))
    print("slowest reads: " + "; ".join(f"{s:.2f} s ({what[:80]})" for s, what in slowest))
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
