"""Per-malfunction table tests on the vam-feed base: symptoms -> diagnosis -> manipulations.

Each row checks the reasoning, not only the answer: the rule chains that explain the
symptoms, the chain that justifies each manipulation, and the reasons alternatives lose.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest
from pydantic import TypeAdapter

from opsynth.knowledge import Direction
from opsynth.planner import Plan, Unsatisfiable, make_request, plan

UP, DOWN = Direction.UP, Direction.DOWN


@dataclass(frozen=True)
class Row:
    malfunction: str
    direction: Direction
    symptoms: dict[str, str]
    goals: tuple[str, ...]
    explains: dict[str, tuple[str, ...]]  # tag -> rule chain of the top cause
    steps: tuple[tuple[str, Direction], ...]
    because: dict[str, tuple[str, ...]]  # element -> rule chain
    rejected: dict[str, set[str]] = field(default_factory=dict)  # element -> reason codes
    options: dict[str, object] = field(default_factory=dict)


ROWS = [
    Row(
        "mal03",
        UP,
        dict(FI101_PV="up", PC130_PV="up", PC130_MV="down"),
        ("PC130.PV",),
        {
            "FI101.PV": ("R01", "R02"),
            "PC130.PV": ("R01", "R07", "R09"),
            "PC130.MV": ("R01", "R07", "R09", "R11"),
        },
        (("PC130.SV", DOWN),),
        {"PC130.SV": ("R12", "R05", "R04", "R07", "R09")},
        {"PC130.MV": {"needs_mode", "costlier"}, "LC130.SV": {"no_path"}, "HV130.MV": {"no_path"}},
    ),
    Row(
        "lcv130_stuck",
        DOWN,
        dict(FI130_PV="down", LC130_PV="down", LC130_MV="up", LCV130_POS="down"),
        ("LC130.PV",),
        {"FI130.PV": ("R14",), "LC130.PV": ("R14", "R17"), "LC130.MV": ("R14", "R17", "R19")},
        (("HV130.MV", DOWN),),
        {"HV130.MV": ("R21", "R23", "R18")},
        {"LC130.SV": {"blocked"}, "LC130.MV": {"blocked"}, "PC130.SV": {"ambiguous"}},
    ),
    Row(
        "pc130_drift",
        DOWN,
        dict(FI101_PV="up", PC130_MV="up", FI130_PV="down"),
        ("V130.P",),
        {
            "PC130.MV": ("R10", "R11"),
            "FI101.PV": ("R10", "R11", "R05", "R04", "R02"),
            "FI130.PV": ("R10", "R11", "R05", "R04", "R07", "R16"),
        },
        (("PC130.SV", DOWN),),
        {"PC130.SV": ("R12", "R05", "R04", "R07")},
        {"PC130.MV": {"needs_mode"}, "HV130.MV": {"no_path"}},
    ),
    Row(
        "hac_pump_loss",
        DOWN,
        dict(FI130_PV="down", LC130_PV="down", LC130_MV="up", LCV130_POS="up"),
        ("LC130.PV",),
        {
            "FI130.PV": ("R15",),
            "LC130.PV": ("R15", "R17"),
            "LCV130.POS": ("R15", "R17", "R19", "R13"),
        },
        (("LC130.SV", UP),),
        {"LC130.SV": ("R20", "R13", "R14", "R17")},
        {"HV130.MV": {"adverse"}, "LC130.MV": {"needs_mode"}},
    ),
    Row(
        "hac_pump_loss",
        DOWN,
        dict(FI130_PV="down", LC130_PV="down", LC130_MV="up", LCV130_POS="up"),
        ("LC130.PV",),
        {"FI130.PV": ("R15",)},
        (("HV130.MV", DOWN),),
        {"HV130.MV": ("R21", "R23", "R18")},
        {"LC130.SV": {"excluded"}, "LC130.MV": {"excluded"}},
        {"exclude": ("LC130.SV", "LC130.MV")},  # the operator reports LC130 at its limit
    ),
    Row(
        "steam_loss",
        DOWN,
        dict(TI130_PV="down", LC130_PV="up", LC130_MV="down", FI130_PV="down"),
        ("TI130.PV", "LC130.PV"),
        {
            "TI130.PV": ("R22", "R24"),
            "LC130.PV": ("R22", "R23", "R18"),
            "LC130.MV": ("R22", "R23", "R18", "R19"),
        },
        (("HV130.MV", UP),),
        {"HV130.MV": ("R21", "R23", "R18", "R24")},
        {"LC130.SV": {"longer"}},
    ),
    Row(
        "recycle_gas_change",
        UP,
        dict(LC130_PV="down", TI130_PV="down", LC130_MV="up", FI130_PV="up"),
        ("LC130.PV",),
        {
            "TI130.PV": ("R29",),
            "LC130.PV": ("R28", "R18"),
            "FI130.PV": ("R28", "R18", "R19", "R13", "R14"),
        },
        (("LC130.SV", UP),),
        {"LC130.SV": ("R20", "R13", "R14", "R17")},
        {"HV130.MV": {"adverse"}},
    ),
    Row(
        "c2h4_uptake_change",
        DOWN,
        dict(PC130_PV="up", PC130_MV="down", FI101_PV="down", FI130_PV="down"),
        ("PC130.PV",),
        {"PC130.PV": ("R08", "R09"), "FI101.PV": ("R08", "R06", "R02"), "FI130.PV": ("R08", "R16")},
        (("PC130.SV", DOWN),),
        {"PC130.SV": ("R12", "R05", "R04", "R07", "R09")},
        {"PC130.MV": {"needs_mode"}},
    ),
]


def _rules(chain) -> tuple[str, ...]:
    return tuple(step.rule for step in chain)


def _run(kb, snapshot, row: Row) -> Plan:
    request = make_request(kb, snapshot(**row.symptoms), row.goals, **row.options)
    return plan(request)


@pytest.mark.parametrize(
    "row", ROWS, ids=lambda r: f"{r.malfunction}-{'-'.join(e for e, _ in r.steps)}"
)
def test_malfunction_table(vam, snapshot, row: Row) -> None:
    result = _run(vam, snapshot, row)
    top = result.diagnosis[0]
    assert top.malfunctions == (row.malfunction,)
    cause = top.causes[0]
    assert cause.direction is row.direction
    chains = {e.tag: _rules(e.rules) for e in cause.explains}
    for tag, expected in row.explains.items():
        assert chains[tag] == expected, tag
    # every explanation chain starts at the malfunction's root and ends at the observed tag
    for e in cause.explains:
        if not e.rules:  # the tag reads the root itself (a field check of a stuck valve)
            assert e.tag == cause.root
            continue
        assert e.rules[-1].effect == e.tag
        assert e.rules[-1].effect_direction is e.direction
        assert all(step.citations for step in e.rules)
    assert tuple((m.element, m.direction) for m in result.manipulations) == row.steps
    for m in result.manipulations:
        assert _rules(m.because) == row.because[m.element]
        assert all(step.citations for step in m.because)
        goal = m.serves[0]
        assert goal.rules[0].cause == m.element
        assert goal.rules[-1].effect == goal.goal
    reasons = {a.element: {r.code for r in a.rejected_because} for a in result.alternatives}
    for element, codes in row.rejected.items():
        assert codes <= reasons[element], element
    assert result.status == "planned"


def test_mal03_cites_the_seed_rules_through_the_manual(vam, snapshot) -> None:
    result = _run(vam, snapshot, ROWS[0])
    cause = result.diagnosis[0].causes[0]
    used = {step.rule: step for e in cause.explains for step in e.rules}
    for rule_id in ("R01", "R11"):  # the seed's first two rules explain the MAL03 symptoms
        documents = {c.document for c in used[rule_id].citations}
        assert documents == {"seed", "manual"}
    r01 = next(c for c in used["R01"].citations if c.document == "manual")
    assert r01.section == "fresh-ethylene-feed"
    assert "fresh ethylene feed pressure increases" in r01.excerpt
    assert r01.line is not None


def test_pcv101_stuck_has_no_plan_for_the_pressure(vam, snapshot) -> None:
    request = make_request(
        vam, snapshot(FI101_PV="up", PC130_PV="up", PC130_MV="down", PCV101_POS="up"), ["PC130.PV"]
    )
    with pytest.raises(Unsatisfiable) as info:
        plan(request)
    exc = info.value
    assert exc.stage == "selection"
    assert "PC130.PV (up)" in exc.reason and "R05" in exc.reason and "pcv101_stuck" in exc.reason
    assert len(exc.core) == 2
    assert exc.diagnosis[0].malfunctions == ("pcv101_stuck",)
    alternatives = {a.element: a for a in exc.alternatives}
    blocked = alternatives["PC130.SV"].rejected_because[0]
    assert blocked.code == "blocked" and blocked.rules[0].rule == "R05"


def test_pcv101_stuck_still_protects_the_level(vam, snapshot) -> None:
    # the honest answer for a stuck PCV101: nothing restores the pressure, but the level
    # (disturbed by the higher pressure) can be protected with the level loop.
    request = make_request(
        vam,
        snapshot(FI101_PV="up", PC130_PV="up", PC130_MV="down", PCV101_POS="up", LC130_PV="down"),
        ["LC130.PV"],
    )
    result = plan(request)
    assert result.diagnosis[0].malfunctions == ("pcv101_stuck",)
    assert result.elements == ("LC130.SV",)


def test_fi101_bias_needs_no_manipulation(vam, snapshot) -> None:
    result = plan(make_request(vam, snapshot(FI101_PV="up"), ["PC130.PV"]))
    assert result.diagnosis[0].malfunctions == ("fi101_bias",)
    assert len(result.diagnosis) == 1
    assert result.status == "satisfied"
    assert result.manipulations == ()
    assert result.goals[0].current is Direction.NORMAL
    assert all(r.code == "not_needed" for a in result.alternatives for r in a.rejected_because)
    # a supply-pressure rise would have moved PC130: its prediction is held (masked) or absent
    explains = result.diagnosis[0].causes[0].explains
    assert [(_rules(e.rules)) for e in explains] == [("R03",)]


def test_mal03_and_stuck_valve_tie_without_a_field_check(vam, snapshot) -> None:
    result = _run(vam, snapshot, ROWS[0])
    assert [d.malfunctions for d in result.diagnosis] == [("mal03",), ("pcv101_stuck",)]
    assert result.diagnosis[0].cost == result.diagnosis[1].cost  # ranked by prior only
    discriminators = {
        d.tag: {p.rank: p.direction for p in d.predictions} for d in result.discriminators
    }
    assert discriminators["PCV101.POS"] == {1: DOWN, 2: UP}


def test_pump_loss_and_stuck_lcv130_tie_without_a_field_check(vam, snapshot) -> None:
    request = make_request(
        vam, snapshot(FI130_PV="down", LC130_PV="down", LC130_MV="up"), ["LC130.PV"]
    )
    result = plan(request)
    assert {d.malfunctions for d in result.diagnosis} == {("hac_pump_loss",), ("lcv130_stuck",)}
    assert result.diagnosis[0].malfunctions == ("hac_pump_loss",)  # prior 2 before prior 3
    assert "LCV130.POS" in {d.tag for d in result.discriminators}


def test_a_fall_of_the_supply_pressure_is_the_mirror_image(vam, snapshot) -> None:
    result = plan(
        make_request(
            vam,
            snapshot(FI101_PV="down", PC130_PV="down", PC130_MV="up", PCV101_POS="up"),
            ["PC130.PV"],
        )
    )
    cause = result.diagnosis[0].causes[0]
    assert (cause.malfunction, cause.direction) == ("mal03", DOWN)
    assert result.elements == ("PC130.SV",) and result.manipulations[0].direction is UP


def test_override_when_pc130_is_in_manual(vam, snapshot) -> None:
    # PC130 already in MAN: the SV has no effect; moving the MV needs no switch.
    request = make_request(
        vam, snapshot(FI101_PV="up", PC130_PV="up"), ["PC130.PV"], modes={"PC130": "MAN"}
    )
    result = plan(request)
    assert [(m.element, m.action) for m in result.manipulations] == [("PC130.MV", "move")]
    reasons = {a.element: {r.code for r in a.rejected_because} for a in result.alternatives}
    assert "blocked" in reasons["PC130.SV"] or "needs_mode" in reasons["PC130.SV"]


def test_switch_to_manual_is_ordered_before_the_override(vam, snapshot) -> None:
    request = make_request(
        vam,
        snapshot(FI101_PV="up", PC130_PV="up", PC130_MV="down"),
        ["PC130.PV"],
        exclude=("PC130.SV",),
    )
    result = plan(request)
    steps = [(m.step, m.element, m.action, m.mode) for m in result.manipulations]
    assert steps == [(1, "PC130.MODE", "switch_mode", "MAN"), (2, "PC130.MV", "move", None)]
    precondition = result.manipulations[0].because[0]
    assert precondition.rule == "precondition:PC130.MV"
    assert any("switched to MAN" in c.excerpt for c in precondition.citations)


def test_held_mode_and_excluded_setpoint_explain_the_core(vam, snapshot) -> None:
    request = make_request(
        vam,
        snapshot(FI101_PV="up", PC130_PV="up", PC130_MV="down"),
        ["PC130.PV"],
        exclude=("PC130.SV",),
        hold_modes=("PC130",),
    )
    with pytest.raises(Unsatisfiable) as info:
        plan(request)
    core = " | ".join(info.value.core)
    assert "PC130.SV is excluded" in core and "PC130 must stay in AUTO" in core
    assert "bring PC130.PV (up) back to normal" in core


def test_plan_json_contract(vam) -> None:
    request = make_request(vam, {"FI101.PV": "up", "PC130.PV": "up"}, {"PC130.PV": "normal"})
    # the JSON the service serves: the dataclass fields as they are
    data = TypeAdapter(Plan).dump_python(plan(request), mode="json")
    assert data["diagnosis"][0]["malfunctions"] == ["mal03"]
    explains = data["diagnosis"][0]["causes"][0]["explains"]
    assert {e["tag"] for e in explains} == {"FI101.PV", "PC130.PV"}
    step = data["manipulations"][0]
    assert (step["element"], step["direction"]) == ("PC130.SV", "down")
    rule = step["because"][0]
    assert set(rule) >= {"rule", "text", "citations"}
    assert set(rule["citations"][0]) >= {"document", "section", "excerpt"}
    assert all("rejected_because" in a and a["rejected_because"] for a in data["alternatives"])
    assert [r["step"] for r in data["reasoning"]] == [
        "diagnosis",
        "selection",
        "ordering",
        "explanation",
    ]


def test_every_known_malfunction_reproduces_its_own_symptoms(vam) -> None:
    """KB consistency: diagnosing a malfunction's expected symptoms finds that malfunction."""
    for mal in vam.malfunctions:
        for direction in mal.directions():
            symptoms = {
                s.tag: s.direction
                for s in mal.symptoms_for(direction)
                if vam.tag(s.tag).observability.value != "hidden"
            }
            result = plan(make_request(vam, symptoms, [], auto_goals=False))
            found = [(c.malfunction, c.direction) for d in result.diagnosis for c in d.causes]
            assert (mal.id, direction) in found, (mal.id, direction, found)
