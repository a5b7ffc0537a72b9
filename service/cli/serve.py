"""``opsynth serve``: the service with its job workers (and, from issue 6, the web client)."""

from __future__ import annotations

import argparse
import logging

from opsynth.service.cli.common import CliError


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("serve", help="run the service (API and web client)")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    p.add_argument("--log-level", default="info", choices=["debug", "info", "warning", "error"])
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from opsynth.service.api.main import create_app
    from opsynth.service.settings import get_settings

    if not 0 < args.port < 65536:
        raise CliError(f"--port {args.port}: must be between 1 and 65535")
    logging.basicConfig(
        level=args.log_level.upper(), format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    try:
        settings = get_settings()
    except ValueError as exc:  # pydantic's ValidationError names the OPSYNTH_ variable
        raise CliError(f"bad settings: {exc}") from exc
    uvicorn.run(create_app(settings), host=args.host, port=args.port, log_level=args.log_level)
    return 0
