"""Fixtures of the hostile suite: one generated tree of hostile files, a sentinel outside
it, and one real server whose asset root is that tree.

Layout (under a session tmp dir)::

    roots/assets/      every hostile file (malformed, valid-but-hostile, escaping, odd names)
    roots/giant/       the ten-million-joint skeleton (built on first use only)
    outside/secret.usda  the sentinel: referenced by the escaping files, never to be opened

Proof that the sentinel is never opened (:class:`Sentinel`): its unique token must
not appear in any answer, and its access time must not move.  The file's atime is
set far before its mtime, so under Linux's default ``relatime`` the next read(2) of
it updates the atime; the fixture checks that this works on the tmp filesystem
(reading a probe file) and, as a control, that a bare ``Usd.Stage.Open`` of one
escaping file does move it.  Where the filesystem does not record reads (noatime),
the atime part is skipped and the token part stays.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

from . import files as F

SERVICE_TESTS = Path(__file__).resolve().parents[1] / "service"
if str(SERVICE_TESTS) not in sys.path:
    sys.path.insert(0, str(SERVICE_TESTS))

from service_harness import start_server, stop_server  # noqa: E402  (tests/service, shared harness)

HERE = Path(__file__).resolve().parent


def pytest_collection_modifyitems(config, items):
    """Hostile tests marked ``slow`` (the CLI on ten million joints: 10-70 s) run only
    with ``USD_XFORM_SLOW=1`` or when ``-m`` names markers; the rest stays within the
    suite's 60 s budget."""
    if os.environ.get("USD_XFORM_SLOW") == "1" or config.getoption("-m"):
        return
    skip = pytest.mark.skip(reason="slow: run with USD_XFORM_SLOW=1 (or -m slow)")
    for item in items:
        if "slow" in item.keywords and HERE in Path(str(item.fspath)).resolve().parents:
            item.add_marker(skip)


#: Worker address-space limit and request timeout of the hostile server.
WORKER_MEMORY_MB = 2560
REQUEST_TIMEOUT = 30
_LONG_AGO = 946684800  # 2000-01-01


@dataclass
class Sentinel:
    path: Path
    atime_works: bool

    def arm(self) -> None:
        """atime far before mtime: the next read moves it (relatime)."""
        os.utime(self.path, (_LONG_AGO, time.time()))

    def was_read(self) -> bool:
        return self.atime_works and os.stat(self.path).st_atime > _LONG_AGO + 1


def _atime_records_reads(folder: Path) -> bool:
    probe = folder / ".atime-probe"
    probe.write_text("probe")
    os.utime(probe, (_LONG_AGO, time.time()))
    probe.read_bytes()
    works = os.stat(probe).st_atime > _LONG_AGO + 1
    probe.unlink()
    return works


@dataclass
class Tree:
    base: Path
    roots: Path
    assets: Path
    outside: Path
    sentinel: Sentinel
    escapes: dict[str, Path]  #: name -> file that depends on the sentinel
    odd: dict[str, Path]  #: odd file name -> a copy of ``sheared``


def _build(base: Path) -> Tree:
    roots, outside = base / "roots", base / "outside"
    assets = roots / "assets"
    for folder in (assets, outside, roots / "out"):
        folder.mkdir(parents=True)
    secret = F.sentinel(outside / "secret.usda")
    for item in F.MALFORMED:
        item.build(assets / item.name)
    F.sheared(assets / "sheared.usda")
    F.clean(assets / "clean.usda")
    F.as_usdz(F.as_usdc(assets / "sheared.usda", assets / "sheared.usdc"), assets / "sheared.usdz")
    F.unaligned_usdz(assets / "unaligned.usdz")
    F.nan_flood_usdc(assets / "nan-flood.usdc")
    F.deep_usda(assets / "deep.usda")

    relative = os.path.relpath(secret, assets)  # ../../outside/secret.usda
    escapes = {
        "sublayer-absolute": F.escaping(assets / "esc-sublayer-abs.usda", "sublayer", str(secret)),
        "sublayer-dotdot": F.escaping(assets / "esc-sublayer-rel.usda", "sublayer", relative),
        "reference-absolute": F.escaping(assets / "esc-reference-abs.usda", "reference", str(secret)),
        "reference-dotdot": F.escaping(assets / "esc-reference-rel.usda", "reference", relative),
        "payload-absolute": F.escaping(assets / "esc-payload-abs.usda", "payload", str(secret)),
        "payload-dotdot": F.escaping(assets / "esc-payload-rel.usda", "payload", relative),
        "nested-sublayer": F.nested_escape(assets / "esc-nested.usda", relative),
        "usdz-reference": F.usdz_with_escape(assets / "esc-in.usdz", str(secret)),
    }
    (assets / "link-to-secret.usda").symlink_to(secret)
    (roots / "linked-outside").symlink_to(outside, target_is_directory=True)
    escapes["reference-through-symlink"] = F.escaping(
        assets / "esc-via-link.usda", "reference", "../linked-outside/secret.usda"
    )
    odd_dir = roots / "odd"
    odd_dir.mkdir()
    odd = {name: F.sheared(odd_dir / name) for name in F.ODD_NAMES if name.endswith(".usda")}
    odd |= {name: F.as_usdc(F.sheared(base / ".odd-seed.usda"), odd_dir / name)
            for name in F.ODD_NAMES if name.endswith(".usdc")}
    (base / ".odd-seed.usda").unlink()
    sentinel = Sentinel(secret, _atime_records_reads(outside))
    return Tree(base, roots, assets, outside, sentinel, escapes, odd)


@pytest.fixture(scope="session")
def tree(tmp_path_factory) -> Tree:
    return _build(tmp_path_factory.mktemp("hostile"))


@pytest.fixture(scope="session")
def giant(tree: Tree) -> Path:
    """The ten-million-joint skeleton under roots/giant (1.3 GB, about 3 s to write)."""
    folder = tree.roots / "giant"
    folder.mkdir(exist_ok=True)
    path = F.giant_skeleton_usdc(folder / "giant.usdc")
    yield path
    path.unlink()


def input_digests(tree: Tree) -> dict[str, str]:
    """sha256 of every input file (the assets, the odd names, the sentinel)."""
    return {f"{folder.name}/{name}": digest for folder in (tree.assets, tree.roots / "odd", tree.outside)
            for name, digest in F.digests(folder).items()}


@pytest.fixture(scope="session")
def digests_before(tree: Tree) -> dict[str, str]:
    return input_digests(tree)


#: Stack size of the processes the tests start (Linux's usual default), so that
#: :func:`files.stack_overflow_usda` overflows usd-core's stack wherever the suite runs.
STACK_MB = 8


def limit_process(memory_mb: int | None = None) -> None:
    """In a child before exec: the stack at :data:`STACK_MB`; with ``memory_mb``, an
    address-space limit."""
    import resource

    _, hard = resource.getrlimit(resource.RLIMIT_STACK)
    stack = STACK_MB << 20 if hard == resource.RLIM_INFINITY else min(STACK_MB << 20, hard)
    resource.setrlimit(resource.RLIMIT_STACK, (stack, hard))
    if memory_mb:
        resource.setrlimit(resource.RLIMIT_AS, (memory_mb << 20, memory_mb << 20))


def cli(*args: str, cwd: Path | None = None, memory_mb: int | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    """``python -m usd_xform *args`` in a subprocess (optionally under an address-space limit)."""
    return subprocess.run(
        [sys.executable, "-m", "usd_xform", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
        preexec_fn=lambda: limit_process(memory_mb),
    )


@dataclass
class Server:
    url: str
    process: subprocess.Popen
    log: Path

    def client(self, timeout: float = 120.0) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=timeout)


@pytest.fixture(scope="session")
def server(tree: Tree) -> Server:
    staging = tree.base / "staging"
    staging.mkdir()
    log = tree.base / "server.log"
    env = {
        "USD_XFORM_ASSET_ROOTS": str(tree.roots),
        "USD_XFORM_TOKENS": "",
        "USD_XFORM_WORKERS": "2",
        "USD_XFORM_WORKER_MEMORY_MB": str(WORKER_MEMORY_MB),
        "USD_XFORM_REQUEST_TIMEOUT": str(REQUEST_TIMEOUT),
        "USD_XFORM_TMP_DIR": str(staging),
    }
    url, process = start_server(env, tree.base, log)
    try:
        yield Server(url, process, log)
    finally:
        stop_server(process)


@pytest.fixture(scope="session")
def client(server: Server):
    with server.client() as http:
        yield http
