"""The request context: a request id on every request, its log records and its response, and
one access-log record per request (method, path, status, duration) in the service's log format.

A pure ASGI middleware (not Starlette's ``BaseHTTPMiddleware``), so that streamed responses
(the server-sent events) pass through untouched; the access record of a stream is written
when the stream ends.
"""

from __future__ import annotations

import logging
import time
from typing import Any

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from opsynth.service import logs

access_logger = logging.getLogger("opsynth.access")


class RequestContextMiddleware:
    """Sets :data:`opsynth.service.logs.request_id` for the request (the client's
    ``X-Request-ID`` when it is a plain token, else a new one), returns it as
    ``X-Request-ID`` and logs the request when its response is complete."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        given = dict(scope.get("headers") or []).get(b"x-request-id", b"")
        rid = logs.new_request_id(given.decode("latin-1"))
        token = logs.request_id.set(rid)
        status = 500
        started = time.perf_counter()

        async def send_with_id(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]
                headers = list(message.get("headers") or [])
                headers.append((b"x-request-id", rid.encode("ascii")))
                message = {**message, "headers": headers}
            await send(message)

        try:
            await self.app(scope, receive, send_with_id)
        finally:
            client: Any = scope.get("client")
            access_logger.info(
                "%s %s %d",
                scope.get("method", ""),
                scope.get("path", ""),
                status,
                extra={
                    "request_id": rid,
                    "method": scope.get("method", ""),
                    "path": scope.get("path", ""),
                    "status": status,
                    "duration_ms": round((time.perf_counter() - started) * 1000.0, 1),
                    "client": client[0] if client else None,
                },
            )
            logs.request_id.reset(token)
