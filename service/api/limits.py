"""The request-body bounds, checked before any route reads a body: size (413) and JSON depth (422).

One ASGI middleware. A body is read up to its limit (``OPSYNTH_MAX_BODY_BYTES``, or
``OPSYNTH_MAX_UPLOAD_BODY_BYTES`` for ``POST /knowledge-bases``) and refused with 413 as soon
as it passes it (a ``Content-Length`` over the limit is refused unread); a body that parses as
JSON (whatever its content type) and nests deeper than ``OPSYNTH_MAX_JSON_DEPTH`` is refused
with 422 before pydantic sees it. The body is then handed on to the app unchanged.
"""

from __future__ import annotations

import json
from collections.abc import Awaitable, Callable, MutableMapping
from dataclasses import dataclass
from typing import Any

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

UPLOAD_PATH = "/knowledge-bases"


@dataclass(frozen=True)
class BodyLimits:
    """Bytes of a body (``upload_bytes`` for ``POST /knowledge-bases``) and JSON depth."""

    body_bytes: int
    upload_bytes: int
    json_depth: int

    def bytes_for(self, scope: Scope) -> tuple[int, str]:
        """The byte limit of this request and the setting that holds it."""
        if scope.get("method") == "POST" and scope.get("path", "").rstrip("/") == UPLOAD_PATH:
            return self.upload_bytes, "OPSYNTH_MAX_UPLOAD_BODY_BYTES"
        return self.body_bytes, "OPSYNTH_MAX_BODY_BYTES"


def json_depth(value: Any, limit: int) -> int:
    """The nesting depth of parsed JSON (a scalar is 0, ``[]`` is 1), counted without
    recursion and only up to ``limit + 1``."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(value, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict | list):
            depth += 1
            deepest = max(deepest, depth)
            if deepest > limit:
                return deepest
            children = item.values() if isinstance(item, dict) else item
            stack.extend((child, depth) for child in children if isinstance(child, dict | list))
    return deepest


def json_problem(body: bytes, limit: int) -> tuple[str, str] | None:
    """``(type, message)`` of a 422 for a body that parses as JSON but nests deeper than
    ``limit`` (or too deep for the parser itself), or holds a number the parser refuses (an
    integer of more than 4300 digits); None otherwise. A body that is not JSON is left to
    the route, whose own 422 says so."""
    try:
        value = json.loads(body)
        deep = json_depth(value, limit) > limit
    except RecursionError:
        deep = True
    except (json.JSONDecodeError, UnicodeDecodeError):
        return None
    except ValueError as exc:  # Python's limit on integer digits; the message quotes no input
        return "json_invalid", f"the body is not usable JSON: {exc}"
    if deep:
        return "json_too_deep", f"JSON nested deeper than {limit} levels (OPSYNTH_MAX_JSON_DEPTH)"
    return None


class BodyLimitMiddleware:
    """Refuse oversized and overly nested bodies (see the module docstring)."""

    def __init__(self, app: ASGIApp, limits: BodyLimits) -> None:
        self.app = app
        self.limits = limits

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit, setting = self.limits.bytes_for(scope)
        headers = dict(scope.get("headers") or [])
        declared = headers.get(b"content-length")
        if declared is not None and declared.strip().isdigit() and int(declared) > limit:
            await _too_large(send, limit, setting)
            return
        chunks: list[bytes] = []
        size = 0
        more = True
        while more:
            message = await receive()
            if message["type"] != "http.request":  # the client went away
                await self.app(scope, _replay([message], receive), send)
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > limit:
                await _too_large(send, limit, setting)
                return
            chunks.append(chunk)
            more = message.get("more_body", False)
        body = b"".join(chunks)
        # whatever the content type says: a body that parses as JSON is bounded as JSON
        problem = json_problem(body, self.limits.json_depth) if body else None
        if problem is not None:
            kind, text = problem
            await _respond(send, 422, {"detail": [{"loc": ["body"], "msg": text, "type": kind}]})
            return
        await self.app(scope, _replay([{"type": "http.request", "body": body}], receive), send)


def _replay(messages: list[Message], then: Receive) -> Receive:
    """A ``receive`` that gives these messages, then hands on to the server's own (which
    waits for the disconnect: a streaming response listens for it)."""
    pending = list(messages)

    async def receive() -> Message:
        if pending:
            return pending.pop(0)
        return await then()

    return receive


async def _too_large(send: Send, limit: int, setting: str) -> None:
    await _respond(
        send, 413, {"detail": f"the request body is larger than {limit} bytes ({setting})"}
    )


async def _respond(send: Send, status: int, content: dict[str, Any]) -> None:
    body = json.dumps(content).encode()
    await send(
        {
            "type": "http.response.start",
            "status": status,
            "headers": [
                (b"content-type", b"application/json"),
                (b"content-length", str(len(body)).encode()),
                (b"connection", b"close"),
            ],
        }
    )
    await send({"type": "http.response.body", "body": body})
