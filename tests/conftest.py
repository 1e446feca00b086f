"""Shared fixtures.

``corpus`` is the folder of real public USD files at ``../shared/corpus`` (beside the
repository); tests that use it are skipped, with a reason, where it is absent.  The
files are read in place and never copied or modified.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CORPUS = Path(os.environ.get("USD_XFORM_CORPUS", REPO.parent / "shared" / "corpus"))
USD_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")


def pytest_configure(config) -> None:
    """Module and session fixtures' CLI runs, before any test's own cache: a cache
    directory of this session's, removed at its end."""
    import tempfile

    config._usd_xform_cache = tempfile.mkdtemp(prefix="usd-xform-cache-")
    os.environ["USD_XFORM_CACHE_DIR"] = config._usd_xform_cache


def pytest_unconfigure(config) -> None:
    import shutil

    shutil.rmtree(getattr(config, "_usd_xform_cache", ""), ignore_errors=True)


@pytest.fixture(autouse=True)
def _result_cache(tmp_path_factory, monkeypatch) -> Path:
    """Every test's CLI runs (subprocesses inherit the environment) keep their result
    cache in a directory of their own, never in the repository or $HOME."""
    directory = tmp_path_factory.mktemp("usd-xform-cache")
    monkeypatch.setenv("USD_XFORM_CACHE_DIR", str(directory))
    return directory


def corpus_files() -> list[Path]:
    """Every USD file of the corpus, sorted; empty where the corpus is absent."""
    if not CORPUS.is_dir():
        return []
    return sorted(p for p in CORPUS.rglob("*") if p.suffix in USD_SUFFIXES and p.is_file())


@pytest.fixture(scope="session")
def corpus() -> Path:
    """Path of ../shared/corpus; skips the test where it is absent."""
    if not CORPUS.is_dir():
        pytest.skip(f"corpus folder {CORPUS} is absent")
    return CORPUS


def corpus_params() -> list:
    """``pytest.mark.parametrize`` values over the corpus files (ids relative to it);
    a single skipped param where the corpus is absent."""
    files = corpus_files()
    if not files:
        return [pytest.param(None, marks=pytest.mark.skip(reason=f"corpus folder {CORPUS} is absent"))]
    return [pytest.param(p, id=str(p.relative_to(CORPUS))) for p in files]


@pytest.fixture(scope="module")
def browser():
    """A real headless Chromium with the network blocked (``tests/browser_harness.py``);
    skipped where Chromium is missing, failed under ``CI=true``.  One per test module:
    Playwright's sync API keeps an event loop running in this thread while the browser
    is open (no ``asyncio.run`` then), so it is closed when the module's tests are done."""
    from browser_harness import Browser, chromium_path

    chromium_path()
    session = Browser()
    try:
        yield session
    finally:
        session.close()
