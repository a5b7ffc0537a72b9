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


class PlanningTimeoutError(PlanningError):
    """The solver did not finish within the time limit."""

    def __init__(self, stage: str, timeout_s: float) -> None:
        self.stage = stage
        self.timeout_s = timeout_s
        super().__init__(
            f"planning stopped at the time limit of {timeout_s:g} s during {stage}; "
            "raise the time limit or shorten max_path_length in the knowledge base"
        )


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
