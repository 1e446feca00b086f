"""A real server for the service tests: uvicorn in a subprocess on a free loopback port.

One server per session (starting one costs seconds): two workers, bearer tokens,
an asset root holding generated USD files, an ``outside`` folder beside it with a
sentinel layer that no request may ever open, a small upload limit and its own
staging directory (so tests can see that every request cleans up after itself).
"""

from __future__ import annotations

import pytest
from service_harness import JSON_LIMIT, SENTINEL_PRIM, SLOW_PRIMS, TOKENS, UPLOAD_LIMIT, Server, start_server, stop_server
from usd_assets import write_clean, write_many, write_quaternion, write_referencing, write_sheared


@pytest.fixture(scope="session")
def server(tmp_path_factory) -> Server:
    base = tmp_path_factory.mktemp("service")
    roots, outside, staging = base / "roots", base / "outside", base / "staging"
    for folder in (roots, outside, staging, roots / "assets", roots / "out"):
        folder.mkdir()
    sentinel = outside / "secret.usda"
    sentinel.write_text(f'#usda 1.0\n\ndef Xform "{SENTINEL_PRIM}"\n{{\n}}\n')
    write_sheared(roots / "assets" / "sheared.usda")
    write_clean(roots / "assets" / "clean.usda")
    write_quaternion(roots / "assets" / "spin.usda")
    write_many(roots / "assets" / "slow.usdc", SLOW_PRIMS)
    write_referencing(roots / "assets" / "escape.usda", "../../outside/secret.usda")
    (roots / "assets" / "link.usda").symlink_to(sentinel)
    env = {
        "USD_XFORM_ASSET_ROOTS": str(roots),
        "USD_XFORM_TOKENS": ",".join(TOKENS),
        "USD_XFORM_MAX_UPLOAD_BYTES": str(UPLOAD_LIMIT),
        "USD_XFORM_MAX_JSON_BYTES": str(JSON_LIMIT),
        "USD_XFORM_WORKERS": "2",
        "USD_XFORM_WORKER_MEMORY_MB": "3072",
        "USD_XFORM_REQUEST_TIMEOUT": "60",
        "USD_XFORM_TMP_DIR": str(staging),
    }
    log = base / "server.log"
    url, process = start_server(env, base, log)
    try:
        yield Server(url=url, process=process, roots=roots, outside=outside, staging=staging, log=log)
    finally:
        stop_server(process)


@pytest.fixture(scope="session")
def client(server: Server):
    with server.client() as http:
        yield http
