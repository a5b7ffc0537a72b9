"""Errors of the planner: bad requests, time limits, and plans that cannot exist."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from opsynth.planner.explanation import Alternative, Diagnosis, GoalState


class PlanningError(Exception):
    """Planning failed; the message says why in plant terms."""


class InvalidRequestError(PlanningError):
    """An observation, goal or option names something the knowledge base does not have.

    ``field`` names the request field ("observations", "goals", ...) and ``item`` the entry.
    """

    def __init__(self, field: str, item: str, message: str) -> None:
        self.field = field
        self.item = item
        self.reason = message
        super().__init__(f"{field} {item!r}: {message}")


class PlanningLimitError(PlanningError):
    """Planning went past one of its limits: ``limit`` names it (a setting such as
    ``OPSYNTH_PLANNER_DEADLINE_S``, or the knowledge base's ``planner.timeout_s``) and
    ``stage`` says what the planner was doing then."""

    def __init__(self, message: str, stage: str, limit: str) -> None:
        self.stage = stage
        self.limit = limit
        super().__init__(message)


class PlanningTimeoutError(PlanningLimitError):
    """Planning did not finish within its time limit (one deadline for a whole planning
    call: grounding, solving and the unsat-core loop)."""

    def __init__(self, stage: str, timeout_s: float, limit: str = "planner.timeout_s") -> None:
        self.timeout_s = timeout_s
        super().__init__(
            f"planning stopped at the time limit of {timeout_s:g} s ({limit}) during {stage}; "
            "raise the time limit or shorten max_path_length in the knowledge base",
            stage,
            limit,
        )


class PlanningMemoryError(PlanningLimitError):
    """Planning needed more memory than its limit allows (the planner's child process)."""

    def __init__(self, stage: str, memory_mb: int, limit: str) -> None:
        self.memory_mb = memory_mb
        super().__init__(
            f"planning stopped at the memory limit of {memory_mb} MB ({limit}) during {stage}; "
            "raise the memory limit or shorten max_path_length in the knowledge base",
            stage,
            limit,
        )


class PlannerProcessError(PlanningError):
    """The planner's child process ended without an answer (a crash, a signal)."""


class Unsatisfiable(PlanningError):  # noqa: N818 - the name the design gives it
    """No diagnosis or no plan exists; ``reason`` states why in plant terms.

    ``core`` lists the conflicting conditions (one plant-terms sentence each, from a minimal
    unsat core over the solver's assumptions); ``stage`` is "diagnosis" or "selection". What
    the reasoning found before it failed comes along: the ``diagnosis``, the ``goals`` and
    the ``alternatives`` (why each candidate element cannot help).
    """

    def __init__(
        self,
        stage: str,
        reason: str,
        core: tuple[str, ...] = (),
        diagnosis: tuple[Diagnosis, ...] = (),
        goals: tuple[GoalState, ...] = (),
        alternatives: tuple[Alternative, ...] = (),
    ) -> None:
        self.stage = stage
        self.reason = reason
        self.core = core
        self.diagnosis = diagnosis
        self.goals = goals
        self.alternatives = alternatives
        super().__init__(reason)
