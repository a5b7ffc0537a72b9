"""Diagnosis at scale on the whole plant, from the cached simulated readings
(``data/vam_plant_readings.json``, made by ``data/make_vam_plant_readings.py``)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from opsynth.benchmarks.bench_planner import diagnose_scenario, look_minute, simulate_whole_plant
from opsynth.knowledge import load_knowledge_base
from opsynth.planner import diagnose, make_request, qualify_observations
from opsynth.simulator.vam.signals import SIGNALS_BY_TAG

CACHE = json.loads(
    Path(__file__).with_name("data").joinpath("vam_plant_readings.json").read_text()
)
SILENT = {"analyser_bottoms_hold", "analyser_gas_hold", "tc140_freeze"}
# Ties on every reading of the base (each is a single-cause explanation of the same signs);
# the prior ranks the other cause first. Measured, kept visible.
TIED = {
    "pcv101_stuck": 2,  # with mal03: only the valve stem position would tell
    "lcv160_stuck": 2,  # with column_feed_loss
    "steam_drum_cooling_loss": 2,  # with separator_cw_loss
    "compressor_degradation": 3,  # with catalyst_decay and o2_feed_loss
    "pc130_bias": 3,  # with separator_cw_loss and steam_drum_cooling_loss
}


@pytest.fixture(scope="module")
def kb():
    return load_knowledge_base("vam-plant", known_tags=SIGNALS_BY_TAG)


@pytest.mark.parametrize("name", sorted(set(CACHE) - SILENT))
def test_true_cause_is_diagnosed_within_its_measured_rank(kb, name):
    observations = qualify_observations(CACHE[name]["readings"], kb)
    result = diagnose(make_request(kb, observations, []))
    ranked = [d.malfunctions for d in result.diagnoses]
    rank = next(i + 1 for i, m in enumerate(ranked) if name in m)
    assert rank == TIED.get(name, 1), ranked


@pytest.mark.parametrize("name", sorted(SILENT))
def test_silent_scenarios_say_what_to_check(kb, name):
    assert CACHE[name]["look_min"] is None
    out = diagnose_scenario(name, CACHE[name]["readings"], kb)
    assert out["silent"] and out["rank"] is None
    assert "check" in out["cannot_separate"] or "compare" in out["cannot_separate"]


def test_cache_matches_a_fresh_simulation(kb):
    """One scenario regenerated (30 plant minutes, about a second) equals the cache."""
    rows = simulate_whole_plant("hac_feed_loss")
    look = look_minute(rows, kb)
    assert look == CACHE["hac_feed_loss"]["look_min"]
    cached = CACHE["hac_feed_loss"]["readings"]
    assert set(rows[look]) == set(cached)
    for tag, value in rows[look].items():
        assert value == pytest.approx(cached[tag], rel=1e-9, abs=1e-9), tag
