"""Bad requests, time limits and the contrastive why-not answers."""

from __future__ import annotations

import pytest

from opsynth.knowledge.synthetic import generate_knowledge_base
from opsynth.planner import InvalidRequestError, PlanningTimeoutError, make_request, plan, why_not


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"observations": {"XX101.PV": "up"}}, "observations"),
        ({"observations": {"FI101.PV": "sideways"}}, "observations"),
        ({"observations": {"V130.P": "up"}}, "observations"),
        ({"goals": ["NOPE.PV"]}, "goals"),
        ({"goals": {"PC130.PV": "up"}}, "goals"),
        ({"modes": {"PC130": "CASCADE"}}, "modes"),
        ({"modes": {"XC1": "MAN"}}, "modes"),
        ({"exclude": ["PC130.MODE"]}, "exclude"),
        ({"protect": ["Q.PV"]}, "protect"),
        ({"frozen": ["PC130.PV"]}, "frozen"),  # a frozen reading must be observed
        ({"forecast": {"NOPE.PV": "up"}}, "forecast"),
        ({"forecast": {"PC130.PV": "normal"}}, "forecast"),  # a forecast goal is off normal
        ({"forecast": {"PC130.PV": "high-limit"}}, "forecast"),
        # a forecast is for a goal still reading normal, not against its reading
        ({"observations": {"PC130.PV": "down"}, "forecast": {"PC130.PV": "up"}}, "forecast"),
        ({"forecast": [("PC130.PV", "up"), ("PC130.PV", "down")]}, "forecast"),
    ],
)
def test_invalid_requests_name_the_field(vam, kwargs, field) -> None:
    args = {"observations": {"FI101.PV": "up"}, "goals": ["PC130.PV"], **kwargs}
    with pytest.raises(InvalidRequestError) as info:
        make_request(vam, args.pop("observations"), args.pop("goals"), **args)
    assert info.value.field == field
    assert str(info.value).startswith(field)


def test_time_limit_raises_a_planning_timeout() -> None:
    kb = generate_knowledge_base(1000)
    obs = {t.tag: "normal" for t in kb.tags if t.observability.value == "dcs"}
    obs |= {"FI100.PV": "up", "LC100.PV": "up", "LC100.MV": "down"}
    with pytest.raises(PlanningTimeoutError) as info:
        plan(make_request(kb, obs, ["LC100.PV"], timeout_s=1e-9))
    assert "time limit" in str(info.value)


def test_why_not_an_override(vam) -> None:
    request = make_request(vam, {"FI101.PV": "up", "PC130.PV": "up"}, ["PC130.PV"])
    answer = why_not(request, "PC130.MV")
    assert answer.feasible
    assert answer.forced_plan is not None
    assert [m.element for m in answer.forced_plan.manipulations] == ["PC130.MODE", "PC130.MV"]
    assert answer.cost_difference["preference"] > 0
    assert "worse" in answer.summary
    assert any("overrides PC130" in r for r in answer.reasons)


def test_why_not_an_element_without_a_path(vam) -> None:
    request = make_request(vam, {"FI101.PV": "up", "PC130.PV": "up"}, ["PC130.PV"])
    answer = why_not(request, "HV130.MV")
    assert not answer.feasible
    assert "HV130.MV must be used" in answer.summary
    assert any("no causal path" in r for r in answer.reasons)


def test_why_not_the_chosen_element(vam) -> None:
    request = make_request(vam, {"FI101.PV": "up", "PC130.PV": "up"}, ["PC130.PV"])
    answer = why_not(request, "PC130.SV")
    assert answer.feasible and "already part of the plan" in answer.summary


def test_why_not_rejects_unknown_elements(vam) -> None:
    request = make_request(vam, {"FI101.PV": "up"}, ["PC130.PV"])
    with pytest.raises(InvalidRequestError):
        why_not(request, "XV9.MV")


@pytest.mark.parametrize("topology", ["chain", "tree"])
def test_generated_bases_plan(topology: str) -> None:
    kb = generate_knowledge_base(100, topology)
    obs = {"FI3.PV": "up", "LC3.PV": "up", "LC3.MV": "down"}
    result = plan(make_request(kb, obs, ["LC3.PV"]))
    assert result.diagnosis[0].malfunctions == ("feed3",)
    assert result.elements == ("LC3.SV",)


def test_a_forecast_is_a_goal_to_correct_not_evidence_for_the_diagnosis(vam) -> None:
    readings = {"FI101.PV": "up", "PC130.PV": "normal", "PC130.MV": "normal"}
    ahead = plan(make_request(vam, readings, ["PC130.PV"], forecast={"PC130.PV": "up"}))
    as_read = plan(make_request(vam, readings, ["PC130.PV"]))
    # what the forecast would have made of the diagnosis as an observation
    as_reading = plan(make_request(vam, {**readings, "PC130.PV": "up"}, ["PC130.PV"]))
    assert as_reading.diagnosis[0].malfunctions == ("mal03",)

    # the diagnosis reads the readings only; the goal is corrected from the forecast
    assert ahead.diagnosis == as_read.diagnosis
    assert [d.malfunctions for d in ahead.diagnosis] == [("fi101_bias",)]
    assert ahead.observations["PC130.PV"] == "normal"
    assert [(g.tag, g.current, g.source) for g in ahead.goals] == [("PC130.PV", "up", "forecast")]
    assert [(m.element, m.direction) for m in ahead.manipulations] == [("PC130.SV", "down")]
    assert as_read.status == "satisfied" and as_read.elements == ()
    steps = {s.step: s.summary for s in ahead.reasoning}
    assert "the forecast (PC130.PV up) is a goal, not evidence" in steps["diagnosis"]
    assert "PC130.PV as it reads (normal)" in steps["diagnosis"]
    assert steps["selection"].startswith("acting on a forecast: PID alone is forecast to take")


def test_a_forecast_names_its_goal_and_stays_out_of_the_observations(vam) -> None:
    request = make_request(vam, {"FI101.PV": "up"}, [], forecast={"PC130.PV": "up"})
    assert request.goals == ("PC130.PV",) and request.forecast_of() == {"PC130.PV": "up"}
    assert request.observed() == {"FI101.PV": "up"}
    # an off-normal reading the same way: the reading is the goal's deviation
    read = make_request(vam, {"PC130.PV": "up"}, ["PC130.PV"], forecast={"PC130.PV": "up"})
    assert [(g.source, g.current) for g in plan(read).goals] == [("observed", "up")]
