"""``usd-xform serve [--host H] [--port P] [--workers N] [--print-openapi]``.

Starts the HTTP service (uvicorn on :mod:`service.main`) on ``127.0.0.1:8000`` by
default; every other setting comes from the ``USD_XFORM_*`` environment variables
(see ``docs/service.md``), and these flags override their variables.
``--print-openapi`` prints the OpenAPI document as YAML instead (what
``openapi.yaml`` holds) and exits.
"""

from __future__ import annotations

import argparse
import os
import sys

from usd_xform.errors import UsageError


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "serve", help="run the HTTP service", description=__doc__.split("\n\n", 1)[1]
    )
    parser.add_argument("--host", help="address to bind (default: USD_XFORM_HOST or 127.0.0.1)")
    parser.add_argument("--port", type=int, help="port to bind (default: USD_XFORM_PORT or 8000)")
    parser.add_argument("--workers", type=int, help="worker processes (default: USD_XFORM_WORKERS or 2)")
    parser.add_argument("--log-level", default="info", choices=("critical", "error", "warning", "info", "debug"))
    parser.add_argument("--print-openapi", action="store_true", help="print the OpenAPI document (YAML) and exit")
    parser.set_defaults(func=run)


def openapi_yaml() -> str:
    """The service's OpenAPI document as YAML text (the content of ``openapi.yaml``)."""
    import yaml

    from service.core.config import Settings
    from service.main import create_app

    class _Dumper(yaml.SafeDumper):
        pass

    def _text(dumper: yaml.SafeDumper, value: str) -> yaml.Node:
        style = "|" if "\n" in value else None  # multi-line descriptions as literal blocks
        return dumper.represent_scalar("tag:yaml.org,2002:str", value, style=style)

    _Dumper.add_representer(str, _text)
    schema = create_app(Settings()).openapi()
    return yaml.dump(schema, Dumper=_Dumper, sort_keys=False, allow_unicode=True, width=100)


def run(args: argparse.Namespace) -> int:
    if args.print_openapi:
        sys.stdout.write(openapi_yaml())
        return 0
    for flag, variable in (("host", "USD_XFORM_HOST"), ("port", "USD_XFORM_PORT"), ("workers", "USD_XFORM_WORKERS")):
        value = getattr(args, flag)
        if value is not None:
            os.environ[variable] = str(value)

    from pydantic import ValidationError

    from service.core.config import Settings
    from service.errors import validation_message

    try:
        settings = Settings()
    except ValidationError as exc:
        raise UsageError(f"invalid setting: {validation_message(exc.errors())}") from None
    try:  # where jobs are kept: refused here in one line rather than by the server's start-up
        settings.state_dir.mkdir(parents=True, exist_ok=True)
        if not os.access(settings.state_dir, os.W_OK | os.X_OK):
            raise PermissionError(13, "Permission denied")
    except OSError as exc:
        raise UsageError(f"invalid setting: state_dir: {settings.state_dir}: {exc.strerror} (USD_XFORM_STATE_DIR)") from None
    # A fresh interpreter runs the server: this one has imported every subcommand
    # (usd-core, numpy), which the server process must not hold.
    command = [
        sys.executable, "-m", "uvicorn", "service.main:app",
        "--host", settings.host, "--port", str(settings.port), "--log-level", args.log_level,
    ]
    sys.stdout.flush()
    sys.stderr.flush()
    os.execv(sys.executable, command)
    return 0  # not reached
