"""Domain errors to HTTP, in one place: the error bodies and the exception handlers.

| error (``opsynth.service.errors`` unless noted)         | status | body                  |
|---------------------------------------------------------|--------|-----------------------|
| ``UnauthorizedError``                                   | 401    | ErrorBody             |
| ``NotFoundError``, storage ``ProcedureNotFoundError``   | 404    | ErrorBody             |
| ``ConflictError``, storage ``StorageError``             | 409    | ErrorBody             |
| ``TooLargeError``                                       | 413    | ErrorBody             |
| ``InvalidInputError``, request validation               | 422    | ValidationErrorBody   |
| ``LintFailedError``                                     | 422    | ValidationErrorBody   |
| ``UnavailableError`` (with ``Retry-After``)             | 503    | ErrorBody             |

Every 422 problem has ``loc``, ``msg`` and ``type`` (FastAPI's shape); a knowledge-base lint
problem adds ``file``, ``line``, ``code`` and ``message``. Routes raise the domain errors and
declare the statuses they can return with :func:`error_responses`.

Error bodies are bounded whatever the input: a message is cut at MAX_MESSAGE_CHARS, what a
problem echoes of the input (``input``, ``ctx``, the parts of ``loc``) at EXCERPT_CHARS, lone
surrogates are escaped, and a 422 lists at most MAX_PROBLEMS problems (then one saying how many
more there were).
"""

from __future__ import annotations

import math
import reprlib
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field

from opsynth.knowledge import LintIssue
from opsynth.service.errors import (
    ConflictError,
    InvalidInputError,
    LintFailedError,
    NotFoundError,
    ServiceError,
    TooLargeError,
    UnauthorizedError,
    UnavailableError,
)
from opsynth.service.storage import ProcedureNotFoundError, StorageError

MAX_MESSAGE_CHARS = 500  # characters of a message (it may quote a little of the input)
EXCERPT_CHARS = 200  # characters a problem echoes of the input
MAX_PROBLEMS = 50  # problems listed in one 422


class ErrorBody(BaseModel):
    """Every error but 422: one message, in plant or request terms."""

    detail: str = Field(description="what went wrong and, where there is one, the fix")


class FieldProblem(BaseModel):
    """One problem of a 422: where (``loc``, as pydantic names it) and what (``msg``)."""

    loc: list[str | int] = Field(description='the field, e.g. ["body", "knowledge_base"]')
    msg: str
    type: str = Field(description="pydantic's error type, or knowledge_base_lint")
    file: str | None = Field(None, description="lint only: file, relative to the base")
    line: int | None = Field(None, description="lint only: 1-based line in that file")
    code: str | None = Field(None, description="lint only: stable code (unknown-tag, ...)")
    message: str | None = Field(None, description="lint only: the same as msg")


class ValidationErrorBody(BaseModel):
    """A 422: every problem found, each naming its field (or file and line)."""

    detail: list[FieldProblem]


_DESCRIPTIONS = {
    401: "the API token is missing or wrong (OPSYNTH_API_TOKEN is set)",
    404: "no such procedure, knowledge base or document",
    409: "the state does not allow it (exists already, not ready yet, already finished)",
    413: "the submission exceeds a size limit (the message names the setting)",
    422: "the request is invalid; each problem names its field (or file and line)",
    503: "a capacity limit is reached or the server is stopping (the message names the "
    "setting; Retry-After says when to try again)",
}


def error_responses(*codes: int, non_json_route: bool = False) -> dict[int | str, dict[str, Any]]:
    """The ``responses=`` of an operation that can answer with these error statuses.

    ``non_json_route``: the operation succeeds with another media type (the event stream, an
    HTML page), under which FastAPI would file a ``model``; its errors are still JSON, so they
    are given as ``application/json`` by reference (the models are in the schema through the
    other operations).
    """
    out: dict[int | str, dict[str, Any]] = {}
    for code in codes:
        model = ValidationErrorBody if code == 422 else ErrorBody
        if non_json_route:
            ref = {"$ref": f"#/components/schemas/{model.__name__}"}
            out[code] = {
                "description": _DESCRIPTIONS[code],
                "content": {"application/json": {"schema": ref}},
            }
        else:
            out[code] = {"model": model, "description": _DESCRIPTIONS[code]}
    return out


_REPR = reprlib.Repr()  # Python 3.11's Repr takes no arguments
_REPR.maxlevel, _REPR.maxdict, _REPR.maxlist, _REPR.maxtuple = 3, 8, 8, 8
_REPR.maxstring = _REPR.maxother = 80


def clip(text: str, limit: int = MAX_MESSAGE_CHARS) -> str:
    """``text`` with lone surrogates escaped (they cannot be encoded as UTF-8) and cut to
    ``limit`` characters (then ``...``)."""
    safe = text.encode("utf-8", "backslashreplace").decode("utf-8")
    return safe if len(safe) <= limit else safe[:limit] + "..."


def excerpt(obj: Any) -> Any:
    """What an error may echo of an input value: small JSON scalars as they are, a string
    clipped to EXCERPT_CHARS, a container as a short ``repr`` excerpt (never walked deeper
    than three levels), anything else (a non-finite float, an exception) as its text."""
    if obj is None or isinstance(obj, bool):
        return obj
    if isinstance(obj, int):
        return obj if abs(obj) < 2**53 else clip(str(obj), EXCERPT_CHARS)
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else str(obj)
    if isinstance(obj, str):
        return clip(obj, EXCERPT_CHARS)
    if isinstance(obj, dict | list | tuple | set | frozenset | bytes):
        return clip(_REPR.repr(obj), EXCERPT_CHARS)
    return clip(str(obj), EXCERPT_CHARS)  # e.g. the ValueError in a ctx: its message


def _loc(parts: Any) -> list[str | int]:
    items = list(parts)[:32] if isinstance(parts, list | tuple) else [parts]
    return [
        p if isinstance(p, int) and not isinstance(p, bool) else clip(str(p), EXCERPT_CHARS)
        for p in items
    ]


def validation_problems(errors: Any) -> list[dict[str, Any]]:
    """FastAPI's request-validation errors, bounded (see the module docstring): each keeps
    ``type``, ``loc``, ``msg`` and, as excerpts, ``input`` and ``ctx``."""
    errors = list(errors)
    out: list[dict[str, Any]] = []
    for error in errors[:MAX_PROBLEMS]:
        problem: dict[str, Any] = {
            "type": clip(str(error.get("type", "value_error")), EXCERPT_CHARS),
            "loc": _loc(error.get("loc", ())),
            "msg": clip(str(error.get("msg", ""))),
        }
        if "input" in error:
            problem["input"] = excerpt(error["input"])
        ctx = error.get("ctx")
        if isinstance(ctx, dict):
            problem["ctx"] = {clip(str(k), 40): excerpt(v) for k, v in list(ctx.items())[:8]}
        out.append(problem)
    return out + _more(len(errors))


def _more(count: int) -> list[dict[str, Any]]:
    if count <= MAX_PROBLEMS:
        return []
    return [
        {
            "type": "too_many_errors",
            "loc": ["body"],
            "msg": f"{count - MAX_PROBLEMS} more problems not listed (first {MAX_PROBLEMS} shown)",
        }
    ]


def lint_problem(issue: LintIssue) -> FieldProblem:
    """A lint issue as a 422 problem: ``loc`` is the file within the uploaded ``files``."""
    file, message = clip(issue.file, EXCERPT_CHARS), clip(issue.message)
    return FieldProblem(
        loc=["body", "files", file],
        msg=message,
        type="knowledge_base_lint",
        file=file,
        line=issue.line,
        code=issue.code,
        message=message,
    )


def _status_of(exc: Exception) -> int:
    if isinstance(exc, UnauthorizedError):
        return 401
    if isinstance(exc, NotFoundError | ProcedureNotFoundError):
        return 404
    if isinstance(exc, TooLargeError):
        return 413
    if isinstance(exc, InvalidInputError | LintFailedError):
        return 422
    if isinstance(exc, ConflictError | StorageError):
        return 409
    if isinstance(exc, UnavailableError):
        return 503
    return 500  # a ServiceError kind nobody mapped


def error_response(exc: Exception) -> JSONResponse:
    """The response for a domain error (see the module docstring)."""
    code = _status_of(exc)
    body: BaseModel
    if isinstance(exc, InvalidInputError):
        body = ValidationErrorBody(
            detail=[FieldProblem(loc=_loc(exc.loc), msg=clip(exc.message), type="value_error")]
        )
    elif isinstance(exc, LintFailedError):
        problems = [lint_problem(i) for i in exc.issues[:MAX_PROBLEMS]]
        problems += [FieldProblem.model_validate(p) for p in _more(len(exc.issues))]
        body = ValidationErrorBody(detail=problems)
    else:
        body = ErrorBody(detail=clip(str(exc)))
    headers: dict[str, str] | None = None
    if isinstance(exc, UnauthorizedError):
        headers = {"WWW-Authenticate": "Bearer"}
    elif isinstance(exc, UnavailableError):
        headers = {"Retry-After": str(exc.retry_after_s)}
    return JSONResponse(
        status_code=code, content=body.model_dump(mode="json", exclude_none=True), headers=headers
    )


def register_error_handlers(app: FastAPI) -> None:
    """Install the handlers of the table above on ``app``."""

    @app.exception_handler(RequestValidationError)
    async def _invalid(_request: Request, exc: RequestValidationError) -> JSONResponse:
        # the errors echo the input (any size, NaN, lone surrogates): bounded excerpts only
        return JSONResponse(status_code=422, content={"detail": validation_problems(exc.errors())})

    @app.exception_handler(ServiceError)
    async def _domain(_request: Request, exc: ServiceError) -> JSONResponse:
        return error_response(exc)

    @app.exception_handler(StorageError)
    async def _storage(_request: Request, exc: StorageError) -> JSONResponse:
        return error_response(exc)
