"""The planner's reasons as one table beside the encodings: ASP term -> sentence template.

``plan.lp`` says why a candidate element is left out with ``rejected(E,Why)``, why a rule on
its path does not hold with ``why_blocked(R,Why)``, and an unsatisfiable request is explained
by an unsat core over its ``#external`` assumptions. Each ``Why`` term (and each assumption)
has one entry here: its name and arguments as the encoding writes them, and the sentence with
named fields that ``planner.selection`` renders. Reason text and encoding stay together in
the sense of xclingo's annotations: ``tests/planner/test_reasons.py`` parses the encodings and
fails when a shown term has no entry, an entry's arity differs from the encoding's, or an
entry is used by no encoding.

Fields of a template: ``{element}`` (the rejected element) and ``{horizon}`` (the longest rule
chain followed) always; per argument ``name`` of kind

- ``GOAL``: ``{name}`` the quantity's label, ``{name_now}`` label and current deviation;
- ``QUANTITY``: ``{name}`` the label;  ``SIGN``: ``{name}`` up / down;
- ``RULE``: ``{name}`` the rule id, ``{name_text}`` its text, ``{name_malfunction}`` and
  ``{name_malfunction_title}`` the diagnosed malfunction that breaks it (empty if none),
  ``{name_blocked_by}`` why it does not hold (the ``why_blocked`` reasons, joined);
- ``CONTROLLER``: ``{name}``, ``{name_mode}`` its mode now;
- ``LIMIT``: ``{name}`` the restriction in plant terms (which valve is at which limit or out
  of service, which controller therefore cannot act which way), ``{name_element}`` its element;
- ``ELEMENT``, ``MODE``, ``NUMBER``: ``{name}`` as written.

``why_blocked`` templates see the blocked rule as argument ``rule`` (without ``_blocked_by``).
"""

from __future__ import annotations

import string
from dataclasses import dataclass
from enum import StrEnum


class Arg(StrEnum):
    """How an argument of a reason term is rendered (see the module docstring)."""

    GOAL = "goal"
    QUANTITY = "quantity"
    SIGN = "sign"
    RULE = "rule"
    CONTROLLER = "controller"
    ELEMENT = "element"
    MODE = "mode"
    NUMBER = "number"
    LIMIT = "limit"


FIELD_SUFFIXES: dict[Arg, tuple[str, ...]] = {
    Arg.GOAL: ("", "_now"),
    Arg.QUANTITY: ("",),
    Arg.SIGN: ("",),
    Arg.RULE: ("", "_text", "_malfunction", "_malfunction_title", "_blocked_by"),
    Arg.CONTROLLER: ("", "_mode"),
    Arg.ELEMENT: ("",),
    Arg.MODE: ("",),
    Arg.NUMBER: ("",),
    Arg.LIMIT: ("", "_element"),
}
ALWAYS_FIELDS = ("element", "horizon")


class Evidence(StrEnum):
    """Which rules back a rejection."""

    NONE = "none"
    RULE = "rule"  # the rule named by the reason's ``rule`` argument
    CHAIN_TO_GOAL = "chain_to_goal"  # the element's causal chain to the ``goal`` argument
    CHAIN_TO_QUANTITY = "chain_to_quantity"  # its chain to ``quantity``, moved in ``direction``


@dataclass(frozen=True)
class ReasonTemplate:
    """One reason term: ``code`` is the term's name, ``args`` its arguments in order."""

    code: str
    args: tuple[tuple[str, Arg], ...]
    template: str
    evidence: Evidence = Evidence.NONE

    @property
    def arity(self) -> int:
        return len(self.args)

    def fields(self, context: tuple[tuple[str, Arg], ...] = ()) -> set[str]:
        """Every field the renderer provides for this entry (plus ``context`` arguments)."""
        out = set(ALWAYS_FIELDS)
        for name, kind in (*self.args, *context):
            out.update(name + suffix for suffix in FIELD_SUFFIXES[kind])
        return out

    def placeholders(self) -> set[str]:
        """Every field the template uses."""
        return {f for _, f, _, _ in string.Formatter().parse(self.template) if f}


def _t(
    code: str, template: str, *args: tuple[str, Arg], evidence: Evidence = Evidence.NONE
) -> ReasonTemplate:
    return ReasonTemplate(code, tuple(args), template, evidence)


# rejected(E,Why) of plan.lp, in the order an alternative lists its reasons.
REJECTION_REASONS: tuple[ReasonTemplate, ...] = (
    _t("not_needed", "no goal deviates from normal, so nothing needs to move"),
    _t("excluded", "{element} is excluded by the operator"),
    _t(
        "no_path",
        "no causal path leads from {element} to {goal_now} within {horizon} rules",
        ("goal", Arg.GOAL),
    ),
    _t(
        "blocked",
        "its causal path to {goal_now} runs through rule {rule} ({rule_text}), which does not "
        "hold: {rule_blocked_by}",
        ("goal", Arg.GOAL),
        ("rule", Arg.RULE),
        evidence=Evidence.RULE,
    ),
    _t(
        "at_limit",
        "moving it would need {quantity} to go {direction} on the way to {goal_now}, but {limit}",
        ("goal", Arg.GOAL),
        ("quantity", Arg.QUANTITY),
        ("direction", Arg.SIGN),
        ("limit", Arg.LIMIT),
    ),
    _t(
        "out_of_service",
        "its causal path to {goal_now} runs through {quantity}, which cannot move: {limit}",
        ("goal", Arg.GOAL),
        ("quantity", Arg.QUANTITY),
        ("limit", Arg.LIMIT),
    ),
    _t("unavailable", "it cannot be moved: {limit}", ("limit", Arg.LIMIT)),
    _t(
        "ambiguous",
        "its effect on {goal_now} is undetermined: causal chains of equal length move it both ways",
        ("goal", Arg.GOAL),
    ),
    _t("worsens", "it would push {goal_now} further from normal", ("goal", Arg.GOAL)),
    _t(
        "adverse",
        "counteracting the goal with it would move the protected {quantity} {direction}",
        ("quantity", Arg.QUANTITY),
        ("direction", Arg.SIGN),
        evidence=Evidence.CHAIN_TO_QUANTITY,
    ),
    _t("held", "{controller} must stay in its current mode", ("controller", Arg.CONTROLLER)),
    _t(
        "needs_mode",
        "it overrides {controller}: {controller} must first be switched to {mode} "
        "(set-point changes are preferred over overriding a controller)",
        ("controller", Arg.CONTROLLER),
        ("mode", Arg.MODE),
    ),
    _t(
        "costlier",
        "it costs more than {other} ({cost} against {other_cost} in the base's preference costs)",
        ("other", Arg.ELEMENT),
        ("cost", Arg.NUMBER),
        ("other_cost", Arg.NUMBER),
    ),
    _t(
        "longer",
        "its causal chain to {goal} is longer than {other}'s ({length} rules against "
        "{other_length})",
        ("goal", Arg.GOAL),
        ("length", Arg.NUMBER),
        ("other", Arg.ELEMENT),
        ("other_length", Arg.NUMBER),
        evidence=Evidence.CHAIN_TO_GOAL,
    ),
    _t(
        "covered",
        "{goal} is already brought back by {other}",
        ("goal", Arg.GOAL),
        ("other", Arg.ELEMENT),
        evidence=Evidence.CHAIN_TO_GOAL,
    ),
)

# why_blocked(R,Why) of plan.lp: why rule R on a candidate's path does not hold.
BLOCKED_REASONS: tuple[ReasonTemplate, ...] = (
    _t(
        "broken",
        "the diagnosed malfunction {rule_malfunction} ({rule_malfunction_title}) breaks it",
    ),
    _t(
        "needs_mode",
        "it holds only while {controller} is in {mode}",
        ("controller", Arg.CONTROLLER),
        ("mode", Arg.MODE),
    ),
)

# The #external assumptions of plan.lp, as an unsat core names them ("why no plan").
ASSUMPTIONS: tuple[ReasonTemplate, ...] = (
    _t("goal_on", "bring {goal_now} back to normal", ("goal", Arg.GOAL)),
    _t(
        "broken",
        "rule {rule} ({rule_text}) does not hold because of {rule_malfunction} "
        "({rule_malfunction_title})",
        ("rule", Arg.RULE),
    ),
    _t("excluded_on", "{other} is excluded by the operator", ("other", Arg.ELEMENT)),
    _t("hold_on", "{controller} must stay in {controller_mode}", ("controller", Arg.CONTROLLER)),
    _t("forced_on", "{other} must be used", ("other", Arg.ELEMENT)),
    _t("limit_on", "{limit}", ("limit", Arg.LIMIT)),
    _t(
        "mode_at",
        "{controller} is in {mode} now",
        ("controller", Arg.CONTROLLER),
        ("mode", Arg.MODE),
    ),
)


def _by_code(table: tuple[ReasonTemplate, ...]) -> dict[str, ReasonTemplate]:
    return {r.code: r for r in table}


REJECTIONS_BY_CODE = _by_code(REJECTION_REASONS)
BLOCKED_BY_CODE = _by_code(BLOCKED_REASONS)
ASSUMPTIONS_BY_CODE = _by_code(ASSUMPTIONS)
# the blocked rule is the context of every why_blocked template
BLOCKED_CONTEXT: tuple[tuple[str, Arg], ...] = (("rule", Arg.RULE),)
