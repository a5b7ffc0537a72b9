"""``opsynth serve``: the service with its job workers (and, from issue 6, the web client)."""

from __future__ import annotations

import argparse
import os
from typing import TYPE_CHECKING

from opsynth.service.cli.common import CliError

if TYPE_CHECKING:
    import socket

    import uvicorn
    from fastapi import FastAPI

    from opsynth.service.settings import Settings


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("serve", help="run the service (API and web client)")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    p.add_argument(
        "--log-level",
        default=None,
        choices=["debug", "info", "warning", "error"],
        help="lowest level logged (default: OPSYNTH_LOG_LEVEL, else info)",
    )
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:

    from opsynth.service.api.main import create_app
    from opsynth.service.logs import configure_logging
    from opsynth.service.settings import get_settings

    if not 0 < args.port < 65536:
        raise CliError(f"--port {args.port}: must be between 1 and 65535")
    try:
        settings = get_settings()
    except ValueError as exc:  # pydantic's ValidationError names the OPSYNTH_ variable
        raise CliError(f"bad settings: {exc}") from exc
    host = args.host.strip("[]").lower()
    if host not in ("0.0.0.0", "::", "") and host not in settings.allowed_hosts:
        # the address the service binds is one its clients may name
        settings = settings.model_copy(update={"allowed_hosts": [*settings.allowed_hosts, host]})
    level = args.log_level or settings.log_level
    if args.log_level:  # the workers read the level from the settings
        os.environ["OPSYNTH_LOG_LEVEL"] = level
    # one format for everything: uvicorn's own handlers and its access log are off (the
    # request middleware writes the access records, with the request id)
    configure_logging(level, settings.log_format)
    make_server(create_app(settings), settings, args.host, args.port, level).run()
    return 0


def make_server(
    app: FastAPI, settings: Settings, host: str, port: int, level: str
) -> uvicorn.Server:
    """The uvicorn server of the service (:func:`server_config`), which on a stop (SIGTERM,
    Ctrl-C) first ends the app's event streams (``api/events.py``), then lets uvicorn wait
    for the connections: a browser following a run does not hold the stop until the
    shutdown timeout cuts it."""
    import uvicorn

    class Server(uvicorn.Server):
        async def shutdown(self, sockets: list[socket.socket] | None = None) -> None:
            app.state.event_streams.close()
            await super().shutdown(sockets)

    return Server(server_config(app, settings, host, port, level))


def server_config(
    app: FastAPI, settings: Settings, host: str, port: int, level: str
) -> uvicorn.Config:
    """uvicorn's configuration of the service: no log configuration or access log of its own
    (the request middleware writes the access records, in the one log format), and on SIGTERM
    at most ``OPSYNTH_SHUTDOWN_TIMEOUT_S`` for open connections (a request still running; the
    event streams are ended first, by :func:`make_server`'s server) before they are cut."""
    import uvicorn

    return uvicorn.Config(
        app,
        host=host,
        port=port,
        log_level=level,
        log_config=None,
        access_log=False,
        timeout_graceful_shutdown=settings.shutdown_timeout_s,
    )
