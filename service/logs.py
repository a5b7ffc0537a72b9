"""One log format for the server, uvicorn and the job workers: a JSON object per line.

Every record carries ``ts`` (UTC, ISO 8601 with milliseconds), ``level``, ``logger`` and
``message``; the request being served and the procedure being worked on are fields of their
own (``request_id``, ``procedure_id``), set through context variables by the request
middleware (:mod:`opsynth.service.api.main`) and by a worker for its job
(:func:`opsynth.service.jobs.execute`), so that nothing has to format them into the message.
Fields given as ``extra={...}`` to a logging call are kept (``method``, ``path``, ``status``,
``duration_ms`` of the access log), and an exception becomes ``exc`` (its formatted
traceback) instead of lines of its own.

``text`` (``OPSYNTH_LOG_FORMAT=text``) is the same records as one readable line each, for a
developer's terminal.
"""

from __future__ import annotations

import contextvars
import json
import logging
import re
import sys
import uuid
from datetime import UTC, datetime
from typing import Any, Literal

LogFormat = Literal["json", "text"]

request_id: contextvars.ContextVar[str | None] = contextvars.ContextVar("request_id", default=None)
procedure_id: contextvars.ContextVar[str | None] = contextvars.ContextVar(
    "procedure_id", default=None
)

# A client's own X-Request-ID is kept when it is a plain token (no spaces, no control
# characters) of at most 64 characters; anything else is replaced by one of ours.
_CLIENT_REQUEST_ID = re.compile(r"[A-Za-z0-9._:-]{1,64}")

# the attributes every LogRecord has; anything else on a record came in as ``extra``
_RECORD_ATTRIBUTES = frozenset(
    set(vars(logging.LogRecord("x", logging.INFO, "x", 0, "x", None, None)))
    | {"message", "asctime"}
)
# the loggers uvicorn configures itself unless told not to: here they hand their records to
# the root logger's one handler
UVICORN_LOGGERS = ("uvicorn", "uvicorn.error", "uvicorn.access", "uvicorn.asgi")


def new_request_id(client_value: str | None = None) -> str:
    """The client's X-Request-ID if it is a plain token of <= 64 characters, else a new one."""
    if client_value and _CLIENT_REQUEST_ID.fullmatch(client_value):
        return client_value
    return uuid.uuid4().hex


class ContextFilter(logging.Filter):
    """Puts the current request and procedure ids on every record (None when unset)."""

    def filter(self, record: logging.LogRecord) -> bool:
        if getattr(record, "request_id", None) is None:
            record.request_id = request_id.get()
        if getattr(record, "procedure_id", None) is None:
            record.procedure_id = procedure_id.get()
        return True


def _extras(record: logging.LogRecord) -> dict[str, Any]:
    """The fields a call gave as ``extra``: not the standard attributes, nor the private ones
    a library's record factory adds (Ray's ``_ray_timestamp_ns``)."""
    return {
        k: v
        for k, v in vars(record).items()
        if k not in _RECORD_ATTRIBUTES and not k.startswith("_")
    }


class JsonFormatter(logging.Formatter):
    """One JSON object per record (see the module docstring for its fields)."""

    def format(self, record: logging.LogRecord) -> str:
        out: dict[str, Any] = {
            "ts": datetime.fromtimestamp(record.created, UTC).isoformat(timespec="milliseconds"),
            "level": record.levelname,
            "logger": record.name,
            "message": record.getMessage(),
        }
        for key, value in _extras(record).items():
            if value is not None:
                out[key] = value
        if record.exc_info:
            out["exc"] = self.formatException(record.exc_info)
        elif record.exc_text:
            out["exc"] = record.exc_text
        return json.dumps(out, default=str, ensure_ascii=False)


class TextFormatter(logging.Formatter):
    """``ts LEVEL logger [request procedure]: message key=value ...``: the same fields."""

    def format(self, record: logging.LogRecord) -> str:
        ts = datetime.fromtimestamp(record.created, UTC).isoformat(timespec="milliseconds")
        extras = {k: v for k, v in _extras(record).items() if v is not None}
        ids = " ".join(str(extras.pop(k)) for k in ("request_id", "procedure_id") if k in extras)
        line = f"{ts} {record.levelname} {record.name}"
        line += f" [{ids}]: " if ids else ": "
        line += record.getMessage()
        if extras:
            line += " " + " ".join(f"{k}={v}" for k, v in extras.items())
        if record.exc_info:
            line += "\n" + self.formatException(record.exc_info)
        return line


def configure_logging(level: str | int = "INFO", fmt: LogFormat = "json") -> None:
    """Send every record of this process (ours, uvicorn's, the libraries') through one
    handler on stderr in ``fmt``. Safe to call again (a worker after a fork): the handler is
    replaced, not added."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(JsonFormatter() if fmt == "json" else TextFormatter())
    handler.addFilter(ContextFilter())
    root = logging.getLogger()
    for old in list(root.handlers):
        root.removeHandler(old)
    root.addHandler(handler)
    root.setLevel(level.upper() if isinstance(level, str) else level)
    for name in UVICORN_LOGGERS:
        lg = logging.getLogger(name)
        for old in list(lg.handlers):
            lg.removeHandler(old)
        lg.propagate = True
