"""What cannot act (knowledge format 2), on a base of equipment the VAM plant does not have.

``data/two-outlets``: surge tank TK2 whose level LC1 holds through LV1, with a hand-operated
bypass outlet HV2 into a sump that must not overfill (a one-sided constraint). A feed surge
raises the level; the plan lowers LC1.SV (LC1 opens LV1) unless LV1 cannot open further.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from opsynth.knowledge import (
    EquipmentState,
    KnowledgeError,
    Reading,
    knowledge_base_from_data,
    lint_knowledge_base,
    load_knowledge_base,
)
from opsynth.planner import (
    InvalidRequestError,
    Unsatisfiable,
    make_request,
    plan,
    qualify_observations,
    qualify_readings,
)
from opsynth.service.cli import main as cli

BASE = Path(__file__).parent / "data" / "two-outlets"
SURGE = {"LC1.PV": "up", "FI1.PV": "up"}


@pytest.fixture(scope="module")
def kb():
    return load_knowledge_base(BASE)


def _codes(p, element: str) -> list[str]:
    alt = next(a for a in p.alternatives if a.element == element)
    return [r.code for r in alt.rejected_because]


def _texts(p, element: str) -> str:
    alt = next(a for a in p.alternatives if a.element == element)
    return " ".join(r.text for r in alt.rejected_because)


def test_format_2_is_read_with_actuators_states_and_constraints(kb) -> None:
    assert kb.format_version == 2
    lv1 = kb.actuator_of_tag["LC1.MV"]
    assert (lv1.element, lv1.quantity, lv1.controller, lv1.limits) == (
        "LV1",
        "lv1_position",
        "LC1",
        (0.0, 100.0),  # the tag's span
    )
    assert lv1.citations[0].section == "lv1"
    assert [(c.tag, c.must_not.value) for c in kb.constraints] == [("LI3.PV", "up")]
    assert kb.element_manipulables("HV2") == ("HV2.POS",)
    assert kb.element_quantities("LV1") == ("lv1_position",)


def test_format_2_sections_in_a_version_1_file_are_reported_with_their_line(tmp_path) -> None:
    data = yaml.safe_load((BASE / "base.yaml").read_text())
    data["format_version"] = 1
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "outlet-notes.md").write_text((BASE / "docs/outlet-notes.md").read_text())
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    issues = lint_knowledge_base(tmp_path)
    found = {(i.code, i.message.split(":")[0]) for i in issues}
    assert ("needs-format-2", "actuators") in found
    assert ("needs-format-2", "constraints") in found
    assert all(i.line is not None for i in issues)


def test_unknown_element_of_an_equipment_state_is_a_lint_error() -> None:
    data = yaml.safe_load((BASE / "base.yaml").read_text())
    data["equipment"] = [{"element": "XV9", "state": "locked"}]
    docs = {"notes": (BASE / "docs/outlet-notes.md").read_text()}
    with pytest.raises(KnowledgeError, match="unknown-element"):
        knowledge_base_from_data(data, documents=docs)


def test_without_restrictions_the_set_point_is_moved(kb) -> None:
    p = plan(make_request(kb, SURGE, ["LC1.PV"]))
    assert p.elements == ("LC1.SV",)
    assert p.restrictions == ()
    # the one-sided constraint: opening HV2 would fill the sump
    assert "adverse" in _codes(p, "HV2.POS")


def test_a_saturated_actuator_is_routed_around_and_named(kb) -> None:
    request = make_request(kb, {**SURGE, "LC1.MV": "at-high-limit"}, ["LC1.PV"])
    assert dict(request.observations)["LC1.MV"].value == "up"  # still a deviation up
    p = plan(request)
    assert p.elements == ("HV2.POS",)
    for element in ("LC1.SV", "LC1.MV"):
        assert "at_limit" in _codes(p, element)
        text = _texts(p, element)
        assert "LV1 is at its high limit" in text and "LC1 cannot act further up" in text
    (routed,) = p.restrictions
    assert routed.restriction.element == "LV1" and routed.restriction.controller == "LC1"
    assert routed.left_out == ("LC1.MV", "LC1.SV") and routed.moved_instead == ("HV2.POS",)
    assert "HV2.POS is moved instead" in routed.text
    assert "LV1 is at its high limit" in p.reasoning[1].summary
    # the only way left fills the sump: the one-sided constraint flags it
    (side,) = p.manipulations[0].side_effects
    assert (side.tag, side.direction.value, side.adverse) == ("LI3.PV", "up", True)


def test_an_actuator_at_its_other_limit_does_not_block_this_direction(kb) -> None:
    # HV2 shut (its normal position, so no deviation): it can still be opened
    request = make_request(
        kb, {**SURGE, "HV2.POS": "at-low-limit"}, ["LC1.PV"], exclude=["LC1.SV", "LC1.MV"]
    )
    assert dict(request.observations)["HV2.POS"].value == "normal"
    p = plan(request)
    assert p.elements == ("HV2.POS",)
    (routed,) = p.restrictions
    assert routed.left_out == () and "HV2 is at its low limit" in routed.text


def test_a_numeric_reading_at_full_travel_qualifies_as_at_high_limit(kb) -> None:
    readings = {"LC1.PV": 70.0, "LC1.MV": 100.0, "FI1.PV": 25.0, "HV2.POS": 0.0}
    qualified = qualify_observations(readings, kb)
    assert qualified["LC1.MV"] is Reading.AT_HIGH_LIMIT
    assert qualified["HV2.POS"] is Reading.AT_LOW_LIMIT
    assert qualified["LC1.PV"] is Reading.UP
    assert qualify_readings(readings, kb)["LC1.MV"].value == "up"  # the plain qualification
    assert qualify_observations({"LC1.MV": 99.0}, kb)["LC1.MV"] is Reading.UP
    p = plan(make_request(kb, qualified, []))
    assert p.elements == ("HV2.POS",)


def test_an_out_of_service_valve_leads_to_another_element(kb) -> None:
    p = plan(make_request(kb, SURGE, ["LC1.PV"], equipment={"LV1": "out-of-service"}))
    assert p.elements == ("HV2.POS",)
    assert "out_of_service" in _codes(p, "LC1.SV")
    assert "LV1 is out of service (request)" in _texts(p, "LC1.SV")


def test_an_out_of_service_hand_valve_cannot_be_moved(kb) -> None:
    p = plan(
        make_request(
            kb,
            {**SURGE, "LC1.MV": "at-high-limit"},
            ["LC1.PV"],
            max_steps=4,
            equipment={"HV2": "in-service"},
        )
    )
    assert p.elements == ("HV2.POS",)
    with pytest.raises(Unsatisfiable) as info:
        plan(
            make_request(
                kb, {**SURGE, "LC1.MV": "at-high-limit"}, ["LC1.PV"], equipment={"HV2": "locked"}
            )
        )
    exc = info.value
    core = " | ".join(exc.core)
    assert "LV1 is at its high limit" in core and "HV2 is locked (request)" in core
    assert 'notes #lv1: "at 100 % it cannot open any further."' in core  # with its citation
    assert "bring LC1.PV (up) back to normal" in core
    assert len(exc.core) == 3
    codes = {a.element: [r.code for r in a.rejected_because] for a in exc.alternatives}
    assert codes["HV2.POS"] == ["unavailable"]


def test_a_documented_out_of_service_state_is_named_with_its_citation() -> None:
    data = yaml.safe_load((BASE / "base.yaml").read_text())
    data["equipment"] = [
        {
            "element": "HV2",
            "state": "out-of-service",
            "note": "maintenance",
            "citations": [
                {
                    "document": "notes",
                    "section": "maintenance",
                    "excerpt": "HV2 is out of service for maintenance until the next turnaround.",
                }
            ],
        }
    ]
    docs = {"notes": (BASE / "docs/outlet-notes.md").read_text()}
    kb = knowledge_base_from_data(data, documents=docs)
    p = plan(make_request(kb, SURGE, ["LC1.PV"]))
    assert p.elements == ("LC1.SV",)
    assert _codes(p, "HV2.POS")[0] == "unavailable"
    with pytest.raises(Unsatisfiable) as info:
        plan(make_request(kb, {**SURGE, "LC1.MV": "at-high-limit"}, ["LC1.PV"]))
    core = " | ".join(info.value.core)
    assert "HV2 is out of service (knowledge base: maintenance)" in core
    assert "notes #maintenance" in core
    # the request's own state overrides the base's
    p = plan(
        make_request(
            kb, {**SURGE, "LC1.MV": "at-high-limit"}, ["LC1.PV"], equipment={"HV2": "in-service"}
        )
    )
    assert p.elements == ("HV2.POS",)


def test_mode_switches_come_before_the_moves_that_need_them(kb) -> None:
    p = plan(make_request(kb, SURGE, ["LC1.PV"], exclude=["LC1.SV"], equipment={"HV2": "locked"}))
    steps = [
        (m.step, m.action, m.mode or (m.direction and m.direction.value)) for m in p.manipulations
    ]
    assert steps == [(1, "switch_mode", "MAN"), (2, "move", "up")]
    assert p.manipulations[1].element == "LC1.MV"


def test_the_controller_mode_is_named_in_the_core(kb) -> None:
    with pytest.raises(Unsatisfiable) as info:
        plan(
            make_request(
                kb,
                SURGE,
                ["LC1.PV"],
                modes={"LC1": "MAN"},
                hold_modes=["LC1"],
                exclude=["LC1.MV"],
                equipment={"HV2": "out-of-service"},
            )
        )
    core = info.value.core
    assert "LC1 is in MAN now" in core
    assert "LC1 must stay in MAN" in core
    assert any(c.startswith("HV2 is out of service") for c in core)


def test_contradictory_observations_name_the_tag(kb) -> None:
    with pytest.raises(InvalidRequestError) as info:
        make_request(kb, [("LC1.PV", "up"), ("LC1.PV", "down")], [])
    assert info.value.field == "observations" and info.value.item == "LC1.PV"
    assert "contradictory" in info.value.reason
    make_request(kb, [("LC1.PV", "up"), ("LC1.PV", "up")], [])  # a repeat is fine


def test_bad_equipment_states_name_the_field(kb) -> None:
    with pytest.raises(InvalidRequestError, match="unknown element"):
        make_request(kb, SURGE, [], equipment={"XV9": "locked"})
    with pytest.raises(InvalidRequestError, match="state must be"):
        make_request(kb, SURGE, [], equipment={"HV2": "broken"})
    assert make_request(kb, SURGE, [], equipment={"HV2": EquipmentState.LOCKED}).equipment


def test_a_protected_tag_off_normal_is_a_goal_unless_the_request_says_otherwise(kb) -> None:
    p = plan(make_request(kb, SURGE, []))
    assert [g.tag for g in p.goals] == ["LC1.PV"] and p.status == "planned"
    p = plan(make_request(kb, SURGE, [], auto_goals=False))
    assert p.goals == () and p.status == "satisfied"


def test_cli_contradiction_is_exit_2_naming_the_tag(capsys) -> None:
    rc = cli(["plan", "--kb", str(BASE), "--observe", "LC1.PV=up", "--observe", "LC1.PV=down"])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--observe 'LC1.PV'" in err[0] and "contradictory" in err[0]


def test_cli_text_names_the_limit_and_the_no_plan_core(capsys) -> None:
    args = ["plan", "--kb", str(BASE), "--observe", "LC1.PV=up", "--observe", "LC1.MV=high-limit"]
    assert cli(args) == 0
    out = capsys.readouterr().out
    assert "Cannot act: LV1 is at its high limit (LC1.MV at-high-limit, observed)" in out
    assert "HV2.POS is moved instead" in out
    assert cli([*args, "--equipment", "HV2=out-of-service"]) == 1
    out = capsys.readouterr().out
    assert "Every fact of the unsatisfiable core:" in out and "HV2 is out of service" in out
    assert cli([*args, "--equipment", "HV2=out-of-service", "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "unsatisfiable" and len(data["core"]) == 3


def test_cli_json_carries_the_restrictions(capsys) -> None:
    args = [
        "plan",
        "--kb",
        str(BASE),
        "--observe",
        "LC1.PV=up",
        "--observe",
        "LC1.MV=at-high-limit",
    ]
    assert cli([*args, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    (r,) = data["restrictions"]
    assert r["restriction"]["element"] == "LV1" and r["restriction"]["blocked"] == ["up"]
    assert r["moved_instead"] == ["HV2.POS"]


def test_the_api_request_refuses_contradictory_observations_with_the_field(tmp_path) -> None:
    from fastapi.testclient import TestClient

    from opsynth.service.api.main import create_app
    from opsynth.service.settings import Settings

    app = create_app(Settings(data_dir=tmp_path))
    app.state.settings = Settings(data_dir=tmp_path)  # no lifespan: the body fails first
    app.state.store = app.state.dispatcher = app.state.knowledge_bases = None
    client = TestClient(app)
    body = {
        "scenario": {"name": "mal03"},
        "observations": [
            {"tag": "FI101.PV", "reading": "up"},
            {"tag": "FI101.PV", "reading": "down"},
        ],
    }
    response = client.post("/synthesize", json=body)
    assert response.status_code == 422
    (problem,) = response.json()["detail"]
    assert problem["loc"][-1] == "observations" and "FI101.PV" in problem["msg"]
