"""Domain errors to HTTP, in one place: the error bodies and the exception handlers.

| error (``opsynth.service.errors`` unless noted)         | status | body                  |
|---------------------------------------------------------|--------|-----------------------|
| ``UnauthorizedError``                                   | 401    | ErrorBody             |
| ``NotFoundError``, storage ``ProcedureNotFoundError``   | 404    | ErrorBody             |
| ``ConflictError``, storage ``StorageError``             | 409    | ErrorBody             |
| ``TooLargeError``                                       | 413    | ErrorBody             |
| ``InvalidInputError``, request validation               | 422    | ValidationErrorBody   |
| ``LintFailedError``                                     | 422    | ValidationErrorBody   |

Every 422 problem has ``loc``, ``msg`` and ``type`` (FastAPI's shape); a knowledge-base lint
problem adds ``file``, ``line``, ``code`` and ``message``. Routes raise the domain errors and
declare the statuses they can return with :func:`error_responses`.
"""

from __future__ import annotations

import math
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
)
from opsynth.service.storage import ProcedureNotFoundError, StorageError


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
    413: "the submission exceeds a size limit",
    422: "the request is invalid; each problem names its field (or file and line)",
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


def json_safe(obj: Any) -> Any:
    """JSON-safe copy: non-finite floats and unknown objects as strings."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else str(obj)
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if obj is None or isinstance(obj, str | int | bool):
        return obj
    return str(obj)


def lint_problem(issue: LintIssue) -> FieldProblem:
    """A lint issue as a 422 problem: ``loc`` is the file within the uploaded ``files``."""
    return FieldProblem(
        loc=["body", "files", issue.file],
        msg=issue.message,
        type="knowledge_base_lint",
        file=issue.file,
        line=issue.line,
        code=issue.code,
        message=issue.message,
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
    return 500  # a ServiceError kind nobody mapped


def error_response(exc: Exception) -> JSONResponse:
    """The response for a domain error (see the module docstring)."""
    code = _status_of(exc)
    body: BaseModel
    if isinstance(exc, InvalidInputError):
        body = ValidationErrorBody(
            detail=[FieldProblem(loc=list(exc.loc), msg=exc.message, type="value_error")]
        )
    elif isinstance(exc, LintFailedError):
        body = ValidationErrorBody(detail=[lint_problem(i) for i in exc.issues])
    else:
        body = ErrorBody(detail=str(exc))
    headers = {"WWW-Authenticate": "Bearer"} if code == 401 else None
    return JSONResponse(
        status_code=code, content=body.model_dump(mode="json", exclude_none=True), headers=headers
    )


def register_error_handlers(app: FastAPI) -> None:
    """Install the handlers of the table above on ``app``."""

    @app.exception_handler(RequestValidationError)
    async def _invalid(_request: Request, exc: RequestValidationError) -> JSONResponse:
        # the errors echo the input, which may hold NaN or infinity: make them JSON-safe
        return JSONResponse(status_code=422, content={"detail": json_safe(exc.errors())})

    @app.exception_handler(ServiceError)
    async def _domain(_request: Request, exc: ServiceError) -> JSONResponse:
        return error_response(exc)

    @app.exception_handler(StorageError)
    async def _storage(_request: Request, exc: StorageError) -> JSONResponse:
        return error_response(exc)
