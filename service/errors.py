"""The service's domain errors, one tree: routes, repository and pipeline raise these.

Each kind says what went wrong in plant or request terms; ``opsynth.service.api.errors``
maps each kind to one HTTP status (404, 409, 422, 413, 401, 503) in one place, and the CLI prints
the message. Nothing here knows about HTTP.
"""

from __future__ import annotations

from collections.abc import Sequence

from opsynth.knowledge import LintIssue

Location = tuple[str | int, ...]


class ServiceError(Exception):
    """Root of the service's domain errors; ``str(exc)`` is the message for the user."""


class NotFoundError(ServiceError):
    """The thing asked for (knowledge base, document, ...) does not exist here."""


class ConflictError(ServiceError):
    """The request is valid but the state does not allow it (exists already, not ready yet)."""


class NotReadyError(ConflictError):
    """Asked for what a procedure has only later (its explanation, its observations)."""


class InvalidInputError(ServiceError):
    """One field of the request is wrong; ``loc`` names it the way pydantic does, e.g.
    ``("body", "knowledge_base")``."""

    def __init__(self, loc: Sequence[str | int], message: str) -> None:
        super().__init__(message)
        self.loc: Location = tuple(loc)
        self.message = message


class LintFailedError(ServiceError):
    """Submitted knowledge fails its checks; ``issues`` holds every problem with file and line
    (files relative to the submitted base)."""

    def __init__(self, issues: Sequence[LintIssue]) -> None:
        self.issues = tuple(issues)
        first = str(self.issues[0]) if self.issues else "the knowledge base fails its checks"
        super().__init__(first)


class TooLargeError(ServiceError):
    """The submission exceeds a size limit; the message names the field and the limit."""


class UnauthorizedError(ServiceError):
    """A write without the API token (or with a wrong one)."""


class UnavailableError(ServiceError):
    """The service cannot take this request now (a capacity limit is reached, or it is
    stopping); the client may try again after ``retry_after_s`` seconds."""

    def __init__(self, message: str, retry_after_s: int) -> None:
        super().__init__(message)
        self.retry_after_s = retry_after_s


class PipelineError(ServiceError):
    """A request that cannot be served (bad scenario, no plan, ...): the job fails with this
    message, in plant terms, and the procedure is stored as failed, with ``partial`` (what the
    reasoning found before it failed: a :class:`~opsynth.service.results.Partial`) as its
    result."""

    def __init__(self, message: str, partial: object = None) -> None:
        super().__init__(message)
        self.partial = partial
