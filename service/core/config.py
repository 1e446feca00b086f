"""Service settings, read from ``USD_XFORM_*`` environment variables.

Every field of :class:`Settings` is one variable (``workers`` is ``USD_XFORM_WORKERS``);
``docs/service.md`` lists them.  Lists are written the way shells write them:
``USD_XFORM_TOKENS`` comma-separated, ``USD_XFORM_ASSET_ROOTS`` separated by
``os.pathsep`` (``:`` on POSIX), like ``PATH``.
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path
from typing import Annotated

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

MIB = 1024 * 1024


class Settings(BaseSettings):
    """The service's configuration; defaults work on a fresh machine."""

    model_config = SettingsConfigDict(env_prefix="USD_XFORM_", extra="ignore")

    host: str = Field(default="127.0.0.1", description="address `usd-xform serve` binds")
    port: int = Field(default=8000, ge=0, le=65535, description="port `usd-xform serve` binds")
    workers: int = Field(default=2, ge=1, le=64, description="worker processes that open USD files")
    tokens: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        description="accepted bearer tokens, comma-separated; empty = no authentication",
    )
    asset_roots: Annotated[list[Path], NoDecode] = Field(
        default_factory=list,
        description="directories `path` inputs and outputs may live in, os.pathsep-separated; "
        "empty = path inputs are refused",
    )
    max_upload_bytes: int = Field(default=256 * MIB, ge=1, description="largest accepted upload (413 beyond)")
    max_json_bytes: int = Field(
        default=16 * MIB, ge=1024, description="largest JSON body or multipart 'options' field (413 beyond)"
    )
    request_timeout: float = Field(
        default=120.0, gt=0, description="seconds a worker may spend on one request (504 beyond)"
    )
    worker_memory_mb: int = Field(
        default=4096, ge=0, description="address-space limit of each worker in MiB (0 = unlimited)"
    )
    max_queue: int = Field(
        default=64, ge=0, description="requests that may wait for a busy worker (503 beyond)"
    )
    tmp_dir: Path | None = Field(default=None, description="where uploads are staged (default: the system's)")
    state_dir: Path = Field(
        default_factory=lambda: default_state_dir(),
        description="where jobs are kept: their SQLite database, uploads and results "
        "(default: $XDG_STATE_HOME/usd-xform, else ~/.local/state/usd-xform)",
    )
    scheduler: str = Field(
        default="",
        description="Dask scheduler that runs the service's jobs (`tcp://HOST:PORT`, or `local:N` worker processes "
        "started with the service); empty = the service's own worker pool",
    )
    job_timeout: float = Field(
        default=3600.0, gt=0, description="seconds a job may spend on one file in its worker (the job fails beyond)"
    )
    job_workers: int = Field(
        default=1, ge=1, le=64, description="workers jobs may hold at once (the rest serve synchronous requests)"
    )
    job_ttl: float = Field(
        default=86400.0, gt=0, description="seconds a finished job and its result are kept (404 after)"
    )
    max_jobs_per_token: int = Field(
        default=16, ge=1, description="unfinished (queued or running) jobs one token may have (429 beyond)"
    )
    max_result_bytes: int = Field(
        default=256 * MIB, ge=1024, description="largest result of a job, report and layer (the job fails with 413 beyond)"
    )

    @field_validator("tokens", mode="before")
    @classmethod
    def _split_tokens(cls, value: object) -> object:
        if isinstance(value, str):
            return [t.strip() for t in value.split(",") if t.strip()]
        return value

    @field_validator("asset_roots", mode="before")
    @classmethod
    def _split_roots(cls, value: object) -> object:
        if isinstance(value, str):
            return [p for p in value.split(os.pathsep) if p.strip()]
        return value

    @field_validator("asset_roots")
    @classmethod
    def _resolve_roots(cls, roots: list[Path]) -> list[Path]:
        resolved = []
        for root in roots:
            real = Path(os.path.realpath(root.expanduser()))
            if not real.is_dir():
                raise ValueError(f"asset root {root} is not a directory")
            resolved.append(real)
        return resolved


def default_state_dir() -> Path:
    """``$XDG_STATE_HOME/usd-xform``, else ``~/.local/state/usd-xform`` (the XDG default)."""
    base = os.environ.get("XDG_STATE_HOME", "")
    if not os.path.isabs(base):  # unset, empty or relative: the spec says to ignore it
        base = os.path.join(os.path.expanduser("~"), ".local", "state")
    return Path(base) / "usd-xform"


@lru_cache
def get_settings() -> Settings:
    """The settings of this process's environment (read once)."""
    return Settings()
