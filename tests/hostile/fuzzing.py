"""Byte-mutation fuzzing of the file-reading path (``open_stage`` + ``check_file``).

Shared by the CI test (:mod:`test_fuzz`, hypothesis-driven, a few seconds) and the
long run (``bench/fuzz_read.py``).  Each mutated file is read in a child process
(:class:`IsolatedReader`), so that a crash inside usd-core is recorded as a finding
(with the bytes that caused it) instead of taking the fuzzer down.

What counts as a failure (:func:`problems`): the child died or hung; ``open_stage``
raised something else than ``InputError``; ``check_file`` raised, or its error is not
one line, or is an "internal error" (a rule that broke on the input); the input file
changed.
"""

from __future__ import annotations

import hashlib
import multiprocessing
import random
import traceback
from dataclasses import dataclass
from pathlib import Path

from . import files as F

#: Seconds one read may take before the child counts as hung.
READ_TIMEOUT = 20.0


def seeds(folder: Path) -> dict[str, bytes]:
    """Valid files to mutate, by name: a usda and a usdc with a skeleton, an animated
    sheared Xform and an orient op; a usdz of the usdc."""
    folder.mkdir(parents=True, exist_ok=True)
    text = folder / "seed.usda"
    text.write_text("""#usda 1.0
(
    defaultPrim = "World"
    upAxis = "Y"
)

def Xform "World"
{
    double3 xformOp:translate.timeSamples = { 0: (0, 1, 2), 10: (3, 4, 5) }
    float3 xformOp:rotateXYZ = (10, 20, 30)
    float3 xformOp:scale = (1, 3, 1)
    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ", "xformOp:scale"]

    def Xform "Child"
    {
        quatf xformOp:orient = (2, 0, 0, 0)
        matrix4d xformOp:transform = ( (1, 0, 0, 0), (0.5, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1) )
        uniform token[] xformOpOrder = ["xformOp:orient", "xformOp:transform", "xformOp:missing"]
    }

    def Skeleton "Skel"
    {
        uniform token[] joints = ["Hips", "Hips/LeftLeg", "Hips/RightLeg"]
        uniform matrix4d[] bindTransforms = [( (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1) ), ( (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (1, 0, 0, 1) ), ( (-1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (-1, 0, 0, 1) )]
        uniform matrix4d[] restTransforms = [( (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1) ), ( (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (1, 0, 0, 1) ), ( (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (-1, 0, 0, 1) )]
    }
}
""")
    crate = F.as_usdc(text, folder / "seed.usdc")
    package = F.as_usdz(crate, folder / "seed.usdz")
    return {p.name: p.read_bytes() for p in (text, crate, package)}


#: Mutation kinds: ``(kind, where in [0, 1), value in [0, 256))``.
KINDS = ("flip", "byte", "truncate", "insert", "delete", "duplicate", "zero-run", "ff-run")


def mutate(data: bytes, ops: list[tuple[str, float, int]]) -> bytes:
    """``data`` with each op applied in turn (positions scale with the current length)."""
    out = bytearray(data)
    for kind, where, value in ops:
        if not out:
            break
        i = min(int(where * len(out)), len(out) - 1)
        if kind == "flip":
            out[i] ^= 1 << (value % 8)
        elif kind == "byte":
            out[i] = value
        elif kind == "truncate":
            del out[max(i, 1):]
        elif kind == "insert":
            out[i:i] = bytes([value]) * (1 + value % 16)
        elif kind == "delete":
            del out[i: i + 1 + value % 64]
        elif kind == "duplicate":
            out[i:i] = out[i: i + 1 + value]
        elif kind == "zero-run":
            out[i: i + 1 + value % 32] = bytes(len(out[i: i + 1 + value % 32]))
        elif kind == "ff-run":
            out[i: i + 1 + value % 32] = b"\xff" * len(out[i: i + 1 + value % 32])
    return bytes(out)


def random_ops(rng: random.Random, most: int = 4) -> list[tuple[str, float, int]]:
    return [(rng.choice(KINDS), rng.random(), rng.randrange(256)) for _ in range(rng.randint(1, most))]


def _read(path: str) -> dict:
    """In the child: open_stage, then check_file with every rule (the default selection
    leaves some reads out); what happened, as plain data."""
    from usd_xform.check import CheckOptions, check_file
    from usd_xform.errors import InputError
    from usd_xform.read import open_stage

    outcome: dict = {"open": "ok", "raised": None, "error": None, "findings": 0}
    try:
        open_stage(path)
    except InputError as exc:
        outcome["open"] = str(exc)
    except BaseException as exc:  # noqa: BLE001 - reported to the parent
        outcome["raised"] = f"open_stage: {type(exc).__name__}: {exc}\n{traceback.format_exc()}"
        return outcome
    try:
        report = check_file(path, CheckOptions(select=["ALL"]))
    except BaseException as exc:  # noqa: BLE001
        outcome["raised"] = f"check_file: {type(exc).__name__}: {exc}\n{traceback.format_exc()}"
        return outcome
    outcome["error"], outcome["findings"] = report.error, len(report.findings)
    return outcome


def _child(conn, memory_mb: int) -> None:
    import resource

    import usd_xform.check  # noqa: F401 - import once, before the first file

    if memory_mb:
        resource.setrlimit(resource.RLIMIT_AS, (memory_mb << 20, memory_mb << 20))

    conn.send("ready")
    while (path := conn.recv()) is not None:
        conn.send(_read(path))


#: Address-space limit of the reading process, as the service gives its workers: a
#: corrupt array size makes usd-core allocate (and zero) gigabytes before it notices
#: that the file is too short, which takes seconds without a limit.
MEMORY_MB = 3072


class IsolatedReader:
    """Reads files in a child process (under ``memory_mb`` of address space); restarts
    it after a crash or a hang."""

    def __init__(self, memory_mb: int = MEMORY_MB) -> None:
        self._ctx = multiprocessing.get_context("spawn")
        self._memory_mb = memory_mb
        self._start()

    def _start(self) -> None:
        self.conn, child = self._ctx.Pipe()
        self.process = self._ctx.Process(target=_child, args=(child, self._memory_mb), daemon=True)
        self.process.start()
        child.close()
        if not self.conn.poll(120) or self.conn.recv() != "ready":
            raise RuntimeError("the fuzz reader did not start")

    def read(self, path: Path, timeout: float = READ_TIMEOUT) -> dict:
        """The outcome of reading ``path``; ``{"crashed": exit code}`` or ``{"hung": timeout}``
        when the child died or took too long (it is then replaced)."""
        self.conn.send(str(path))
        if self.conn.poll(timeout):
            try:
                return self.conn.recv()
            except EOFError:
                pass
        hung = self.process.is_alive()
        self.process.kill()
        self.process.join()
        outcome = {"hung": timeout} if hung else {"crashed": self.process.exitcode}
        self._start()
        return outcome

    def close(self) -> None:
        try:
            self.conn.send(None)
        except OSError:
            pass
        self.process.join(5)
        if self.process.is_alive():
            self.process.kill()


#: Mutations the long run found that make usd-core misbehave outside Python's reach,
#: as ``(seed file, ops)``: ``forever`` makes ``Usd.Stage.Open`` of a 2 KB usdc run for
#: minutes, allocating about 250 MB a second; ``madvise`` makes usd-core print
#: ``failed call to posix_madvise(...)`` on stderr, and ``converter`` a Python
#: ``TypeError: No to_python (by-value) converter ...`` line, both straight to file
#: descriptor 2 while the file is read.
FOREVER = ("seed.usdc", [("byte", 0.8820537927402398, 234)])
STRAY_MADVISE = ("seed.usdc", [("duplicate", 0.8262955117986266, 233)])
STRAY_CONVERTER = ("seed.usdz", [("zero-run", 0.5223162444315796, 67)])


def write_case(originals: dict[str, bytes], case: tuple[str, list], path: Path) -> Path:
    """Write the mutated seed of ``case`` (one of the constants above) to ``path``."""
    seed, ops = case
    path.write_bytes(mutate(originals[seed], ops))
    return path


@dataclass
class Case:
    """One mutated file and what reading it did."""

    name: str
    data: bytes
    outcome: dict


def problems(outcome: dict, before: bytes, after: bytes) -> list[str]:
    """What is wrong with one read (empty: it behaved)."""
    found = []
    if "crashed" in outcome:
        found.append(f"the reader died (exit code {outcome['crashed']})")
    elif "hung" in outcome:
        found.append(f"the read took more than {outcome['hung']:g} s")
    else:
        if outcome["raised"]:
            found.append(f"raised instead of reporting: {outcome['raised']}")
        error = outcome["error"]
        if error is not None and ("\n" in error or "Traceback" in error):
            found.append(f"error is not one line: {error!r}")
        if error is not None and error.startswith("internal error"):
            found.append(f"a rule broke on the input: {error}")
    if hashlib.sha256(before).digest() != hashlib.sha256(after).digest():
        found.append("the input file was modified")
    return found
