"""The ASP planner: diagnosis by abduction, selection and ordering of manipulations, cited
explanations (clingo, encodings in ``planner/encodings``)."""

from opsynth.planner.bounded import PlannerProcess, deadline_for, plan, why_not
from opsynth.planner.diagnosis import DiagnosisResult, diagnose
from opsynth.planner.errors import (
    InvalidRequestError,
    PlannerProcessError,
    PlanningError,
    PlanningLimitError,
    PlanningMemoryError,
    PlanningTimeoutError,
    Unsatisfiable,
)
from opsynth.planner.explanation import (
    Alternative,
    Cause,
    Diagnosis,
    Discriminator,
    Explanation,
    GoalChain,
    GoalState,
    Manipulation,
    Plan,
    Reason,
    ReasoningStep,
    RoutedAround,
    RuleStep,
    SideEffect,
    WhyNot,
)
from opsynth.planner.qualify import (
    frozen_tags,
    moving_tags,
    qualify_observations,
    qualify_reading,
    qualify_readings,
)
from opsynth.planner.request import PlanRequest, make_request
from opsynth.planner.restrictions import Restriction
from opsynth.planner.solving import Deadline

__all__ = [
    "Alternative",
    "Cause",
    "Deadline",
    "Diagnosis",
    "DiagnosisResult",
    "Discriminator",
    "Explanation",
    "GoalChain",
    "GoalState",
    "InvalidRequestError",
    "Manipulation",
    "Plan",
    "PlanRequest",
    "PlannerProcess",
    "PlannerProcessError",
    "PlanningError",
    "PlanningLimitError",
    "PlanningMemoryError",
    "PlanningTimeoutError",
    "Reason",
    "ReasoningStep",
    "Restriction",
    "RoutedAround",
    "RuleStep",
    "SideEffect",
    "Unsatisfiable",
    "WhyNot",
    "deadline_for",
    "diagnose",
    "frozen_tags",
    "make_request",
    "moving_tags",
    "plan",
    "qualify_observations",
    "qualify_reading",
    "qualify_readings",
    "why_not",
]
