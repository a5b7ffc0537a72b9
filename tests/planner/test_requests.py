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
