"""The service's ASGI middleware.

The trusted-host check (:class:`TrustedHostMiddleware`), and the request context
(:class:`RequestContextMiddleware`): a request id on every request, its log records and its
response, and one access-log record per request (method, path, status, duration) in the
service's log format.

Both are pure ASGI middleware (not Starlette's ``BaseHTTPMiddleware``), so that streamed
responses (the server-sent events) pass through untouched; the access record of a stream is
written when the stream ends.
"""

from __future__ import annotations

import logging
import re
import time
from collections.abc import Sequence
from datetime import UTC, datetime
from typing import Any

from starlette.concurrency import run_in_threadpool
from starlette.responses import JSONResponse
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from opsynth.service import logs
from opsynth.service.storage import AuditRecord, Store

access_logger = logging.getLogger("opsynth.access")
logger = logging.getLogger(__name__)


WRITE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})
# the procedure or knowledge base a write names in its path (POST /synthesize: its Location)
_TARGET = re.compile(r"^/(?:procedures|knowledge-bases)/([^/]{1,128})")


def _audit_record(
    scope: Scope, status: int, location: str | None, rid: str, at: datetime
) -> AuditRecord:
    path = str(scope.get("path", ""))
    match = _TARGET.match(location or "") or _TARGET.match(path)
    client: Any = scope.get("client")
    state = scope.get("state") or {}
    return AuditRecord(
        at=at,
        method=str(scope.get("method", ""))[:8],
        path=path[:512],
        status=status,
        target=match.group(1) if match else None,
        client=str(client[0])[:64] if client else None,
        token=state.get("token_name"),
        request_id=rid,
    )


async def _write_audit(scope: Scope, record: AuditRecord) -> None:
    """Append ``record`` to the store's audit trail (in a thread: the store is synchronous);
    a failure is logged, never the request's."""
    app: Any = scope.get("app")
    store: Store | None = getattr(getattr(app, "state", None), "store", None)
    if store is None:
        return
    try:
        await run_in_threadpool(store.add_audit, record)
    except Exception:  # the response is already sent; the trail must not break the service
        logger.exception("audit record of %s %s not written", record.method, record.path)


class RequestContextMiddleware:
    """Sets :data:`opsynth.service.logs.request_id` for the request (the client's
    ``X-Request-ID`` when it is a plain token, else a new one), returns it as
    ``X-Request-ID``, logs the request when its response is complete and records every
    write (POST, PUT, PATCH, DELETE; refused ones too) in the store's audit trail."""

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
        location: str | None = None
        started = time.perf_counter()
        at = datetime.now(UTC)

        async def send_with_id(message: Message) -> None:
            nonlocal status, location
            if message["type"] == "http.response.start":
                status = message["status"]
                headers = list(message.get("headers") or [])
                location = dict(headers).get(b"location", b"").decode("latin-1") or None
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
            if scope.get("method") in WRITE_METHODS:
                await _write_audit(scope, _audit_record(scope, status, location, rid, at))
            logs.request_id.reset(token)


def host_of(header: str) -> str | None:
    """The host name of a Host header, lower case, without its port (``[::1]:8000`` ->
    ``::1``); None when it is empty or malformed."""
    header = header.strip().lower()
    if header.startswith("["):  # an IPv6 address
        end = header.find("]")
        rest = header[end + 1 :]
        if end < 2 or (rest and not (rest.startswith(":") and rest[1:].isdigit())):
            return None
        return header[1:end]
    name, colon, port = header.partition(":")
    if not name or (colon and not port.isdigit()):
        return None
    return name


def host_allowed(host: str, allowed: Sequence[str]) -> bool:
    """Whether ``host`` is one of ``allowed``: exact names, ``*.example.com`` for a domain's
    subdomains, or ``*`` for any."""
    for pattern in allowed:
        pattern = pattern.lower().strip("[]")
        if pattern == "*" or host == pattern:
            return True
        if pattern.startswith("*.") and host.endswith(pattern[1:]):
            return True
    return False


class TrustedHostMiddleware:
    """Refuses a request whose Host header is not an allowed host (``OPSYNTH_ALLOWED_HOSTS``,
    loopback names by default) with a 400 naming the host and the setting: a web page on
    another site cannot reach the API through a DNS name rebound to this machine."""

    def __init__(self, app: ASGIApp, allowed_hosts: Sequence[str]) -> None:
        self.app = app
        self.allowed_hosts = list(allowed_hosts)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket") or "*" in self.allowed_hosts:
            await self.app(scope, receive, send)
            return
        header = dict(scope.get("headers") or []).get(b"host", b"").decode("latin-1")
        host = host_of(header)
        if host is not None and host_allowed(host, self.allowed_hosts):
            await self.app(scope, receive, send)
            return
        shown = header[:100] or "(none)"
        detail = (
            f"Host header {shown!r} is not an allowed host of this service; allowed: "
            f"{', '.join(self.allowed_hosts)} (set OPSYNTH_ALLOWED_HOSTS)"
        )
        await JSONResponse({"detail": detail}, status_code=400)(scope, receive, send)
