"""Errors of the knowledge package: every problem names the file and line it comes from."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class LintIssue:
    """One problem found in a knowledge base.

    ``code`` is a stable short name (``unknown-tag``, ``duplicate-id``, ...); ``file`` and
    ``line`` (1-based) point at the offending entry.
    """

    code: str
    message: str
    file: str
    line: int | None = None

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}" if self.line is not None else self.file
        return f"{where}: {self.code}: {self.message}"


class KnowledgeError(Exception):
    """A knowledge base that cannot be used; ``issues`` lists every problem found."""

    def __init__(self, issues: tuple[LintIssue, ...] | list[LintIssue]) -> None:
        self.issues = tuple(issues)
        first = str(self.issues[0]) if self.issues else "invalid knowledge base"
        more = len(self.issues) - 1
        super().__init__(first + (f" (and {more} more)" if more > 0 else ""))

    @property
    def file(self) -> str | None:
        return self.issues[0].file if self.issues else None

    @property
    def line(self) -> int | None:
        return self.issues[0].line if self.issues else None
