"""Diagnosis at scale on the whole plant, from the cached simulated readings
(``data/vam_plant_readings.json``, made by ``data/make_vam_plant_readings.py``)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from opsynth.benchmarks.bench_planner import diagnose_scenario, look_minute, simulate_whole_plant
from opsynth.knowledge import load_knowledge_base
from opsynth.planner import Unsatisfiable, diagnose, make_request, plan, qualify_observations
from opsynth.simulator.vam.signals import SIGNALS_BY_TAG

CACHE = json.loads(Path(__file__).with_name("data").joinpath("vam_plant_readings.json").read_text())
# Steady at every reading: only their trend, exactly flat while the plant moves, shows them.
FROZEN = {"analyser_bottoms_hold", "analyser_gas_hold", "tc140_freeze"}
# A tie on every reading of the base (each a single-cause explanation of the same signs; the
# prior ranks the header pressure first): only the valve's stem position, a field check, tells
# a stuck PCV101 from a header pressure rise. Measured, kept visible.
TIED = {"pcv101_stuck": 2}


@pytest.fixture(scope="module")
def kb():
    return load_knowledge_base("vam-plant", known_tags=SIGNALS_BY_TAG)


@pytest.mark.parametrize("name", sorted(CACHE))
def test_true_cause_is_diagnosed_within_its_measured_rank(kb, name):
    observations = qualify_observations(CACHE[name]["readings"], kb)
    result = diagnose(make_request(kb, observations, [], frozen=CACHE[name]["frozen"]))
    ranked = [d.malfunctions for d in result.diagnoses]
    rank = next(i + 1 for i, m in enumerate(ranked) if name in m)
    assert rank == TIED.get(name, 1), ranked


@pytest.mark.parametrize("name", sorted(FROZEN))
def test_a_frozen_measurement_is_diagnosed_as_the_hold(kb, name):
    """Nothing reads off normal; the held readings, flat for 10 minutes while the plant moves,
    are explained by the malfunction that holds them, and by nothing else."""
    entry = CACHE[name]
    assert entry["look_min"] == 10 and entry["frozen"]
    observations = qualify_observations(entry["readings"], kb)
    assert all(r.value == "normal" for r in observations.values())
    result = diagnose(make_request(kb, observations, [], frozen=entry["frozen"]))
    assert [d.malfunctions for d in result.diagnoses] == [(name,)]
    cause = result.diagnoses[0].causes[0]
    assert sorted(e.tag for e in cause.explains) == sorted(entry["frozen"])
    assert not cause.contradictions


def test_without_the_trend_a_hold_is_silent_and_says_what_to_check(kb):
    """The same steady readings without the frozen trend: no symptom, and the base's check."""
    out = diagnose_scenario("tc140_freeze", CACHE["tc140_freeze"]["readings"], kb, repeats=1)
    assert out["silent"] and out["rank"] is None
    assert "compare TC140.PV with a second thermocouple" in out["cannot_separate"]


def test_cache_matches_a_fresh_simulation(kb):
    """One scenario regenerated up to its look minute (5 plant minutes) equals the cache."""
    look = CACHE["hac_feed_loss"]["look_min"]
    rows = simulate_whole_plant("hac_feed_loss", minutes=look)
    assert look_minute(rows, kb) == look
    assert look == CACHE["hac_feed_loss"]["look_min"]
    cached = CACHE["hac_feed_loss"]["readings"]
    assert set(rows[look]) == set(cached)
    for tag, value in rows[look].items():
        assert value == pytest.approx(cached[tag], rel=1e-9, abs=1e-9), tag


def test_hand_operation_switches_the_mode_first(kb):
    """With PC130 the only loop left to move and its set point excluded, the gas-loop pressure
    after a header pressure rise is brought back by hand: PC130 to MAN first, then PC130.MV."""
    observations = qualify_observations(CACHE["mal03"]["readings"], kb)
    movable = [m for m in kb.manipulables if m.kind.value != "mode"]
    excluded = [m.id for m in movable if m.controller != "PC130"] + ["PC130.SV"]
    result = plan(make_request(kb, observations, ["PC130.PV"], exclude=excluded))
    steps = [(m.action, m.element) for m in result.manipulations]
    assert steps[:2] == [("switch_mode", "PC130.MODE"), ("move", "PC130.MV")], steps
    assert result.manipulations[1].direction.value == "down"
    assert all(m.because for m in result.manipulations)
    assert {a.element for a in result.alternatives} >= set(excluded)


def test_a_tie_names_the_field_check_that_would_separate_it(kb):
    """A stuck PCV101 moves every DCS tag of the base as a header pressure rise does; the answer
    says so and names the base's cited field check instead of a rank alone."""
    out = diagnose_scenario("pcv101_stuck", CACHE["pcv101_stuck"]["readings"], kb, repeats=1)
    assert out["rank"] == 2 and out["diagnoses"][0] == ["mal03"]
    assert out["cannot_separate"].startswith("cannot separate pcv101_stuck from mal03")
    assert "field check of the valve position" in out["cannot_separate"]


def test_a_moved_set_point_is_put_back(kb):
    """The production-rate change moves TC140.SV down; the plan puts it back up (moving it back
    undoes the move, so its side effects are not adverse) instead of compensating through
    the loop pressure with PC130.SV."""
    observations = qualify_observations(CACHE["production_rate_change"]["readings"], kb)
    assert observations["TC140.SV"].value == "down"
    result = plan(make_request(kb, observations, []))
    assert [(m.element, m.direction.value) for m in result.manipulations] == [("TC140.SV", "up")]
    selection = next(r.summary for r in result.reasoning if r.step == "selection")
    assert "TC140.SV reads down: it was moved" in selection


def test_the_o2_supply_loss_has_no_plan_and_says_why_in_plant_terms(kb):
    """Nothing but the O2 valve raises the O2, and it is fully open; cutting the reaction to
    save O2 would cool the reactor further: no plan, every fact of the core named with its
    citation, and the diagnosis with the manual's answer (ride it out)."""
    observations = qualify_observations(CACHE["o2_feed_loss"]["readings"], kb)
    assert observations["AC140.MV"].value == "at-high-limit"
    with pytest.raises(Unsatisfiable) as info:
        plan(make_request(kb, observations, []))
    exc = info.value
    assert len(exc.core) == 3
    assert "bring AI140.O2 (down) back to normal" in exc.core
    assert "bring TC140.PV (down) back to normal" in exc.core
    limit = next(c for c in exc.core if c.startswith("O2-FEED is at its high limit"))
    assert "AC140 cannot act further up" in limit and "manual #control-structure" in limit
    assert "diagnosed: o2_feed_loss" in exc.reason and "ride it out in hot recycle" in exc.reason
