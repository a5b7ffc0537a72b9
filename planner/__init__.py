"""The ASP planner: diagnosis by abduction, selection and ordering of manipulations, cited
explanations (clingo, encodings in ``planner/encodings``)."""

from planner.diagnosis import DiagnosisResult, diagnose
from planner.errors import InvalidRequestError, PlanningError, PlanningTimeoutError, Unsatisfiable
from planner.explanation import (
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
    RuleStep,
    SideEffect,
    WhyNot,
)
from planner.qualify import qualify_reading, qualify_readings
from planner.request import PlanRequest, make_request
from planner.selection import plan, why_not

__all__ = [
    "Alternative",
    "Cause",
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
    "PlanningError",
    "PlanningTimeoutError",
    "Reason",
    "ReasoningStep",
    "RuleStep",
    "SideEffect",
    "Unsatisfiable",
    "WhyNot",
    "diagnose",
    "make_request",
    "plan",
    "qualify_reading",
    "qualify_readings",
    "why_not",
]
