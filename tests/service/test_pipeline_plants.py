"""The pipeline and the request checks take the plant: the request's ``plant``, else the
knowledge base's ``paired_simulator``, else the feed section.

A tiny test base paired with the whole plant (``data/vam-plant-tiny``: planner rules over
PC130 and TC140 of ``vam-plant``) stands in for a real whole-plant base; the steps here plan
and observe, they do not train (the whole plant is too slow for a training in the suite).
"""

import shutil
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from pydantic import ValidationError

from opsynth.planner import make_request, plan
from opsynth.service.api.main import create_app
from opsynth.service.errors import PipelineError
from opsynth.service.knowledge_bases import load_source
from opsynth.service.models import SynthesizeCreate
from opsynth.service.pipeline import element_for, family_key, objective_for, observe, plant_for
from opsynth.service.settings import Settings
from opsynth.simulator.plants import get_plant

HERE = __file__  # the app's workers would load the pipeline from this file
TINY = Path(__file__).parent / "data" / "vam-plant-tiny"
MAL03 = {"name": "mal03", "params": {"magnitude": 1.2}}


def refuses(request, report, ctx):  # pragma: no cover - no test here starts a job
    raise PipelineError("not run in these tests")


@pytest.fixture(scope="module")
def tiny_kb():
    return load_source(TINY)


def _errors(body):
    with pytest.raises(ValidationError) as info:
        SynthesizeCreate.model_validate(body)
    return [(e["loc"], e["msg"]) for e in info.value.errors()]


def test_a_request_naming_the_whole_plant_is_checked_against_its_scenarios_and_tags():
    ok = SynthesizeCreate.model_validate(
        {"plant": "vam-plant", "scenario": {"name": "o2_feed_loss"}}
    )
    assert ok.plant == "vam-plant"
    [(loc, msg)] = _errors({"plant": "vam-plant", "scenario": {"name": "mal99"}})
    assert loc == ("scenario",) and "unknown scenario 'mal99'" in msg and "vam-plant" in msg
    [(loc, msg)] = _errors(
        {"plant": "vam-plant", "scenario": MAL03, "objective": {"target": "HV130.MV"}}
    )
    assert (
        loc == ("objective", "target")
        and "unknown measured tag 'HV130.MV' of plant vam-plant" in msg
    )
    [(loc, msg)] = _errors(
        {
            "plant": "vam-plant",
            "scenario": MAL03,
            "objective": {"target": "TC140.PV", "normal": 300},
        }
    )
    assert loc == ("objective",) and "outside TC140.PV's span 0..200 degC" in msg
    [(loc, msg)] = _errors({"plant": "nope", "scenario": MAL03})
    assert loc == ("plant",) and "known plants:" in msg and "vam-plant" in msg
    # without a plant the bundled base's pairing (the feed section) decides: no O2 feed there
    [(loc, msg)] = _errors({"scenario": {"name": "o2_feed_loss"}})
    assert loc == ("scenario",) and "unknown scenario 'o2_feed_loss'" in msg


def test_the_api_checks_a_request_against_its_bases_paired_plant(tmp_path):
    shutil.copytree(TINY, tmp_path / "knowledge-bases" / "vam-plant-tiny")
    app = create_app(Settings(data_dir=tmp_path, workers=1), pipeline=f"{HERE}:refuses")
    bad = [
        ({"scenario": {"name": "mal99"}}, ["body", "scenario"], "(plant vam-plant)"),
        (
            {"scenario": MAL03, "objective": {"target": "HV130.MV"}},
            ["body", "objective", "target"],
            "of plant vam-plant",
        ),
        (
            {"scenario": {"name": "mal03", "params": {"magnitude": 2}}},
            ["body", "scenario"],
            "'magnitude' = 2 is outside its range",
        ),
    ]
    with TestClient(app) as client:
        for body, loc, message in bad:
            r = client.post("/synthesize", json={"knowledge_base": "vam-plant-tiny", **body})
            assert r.status_code == 422, r.text
            detail = r.json()["detail"]
            assert any(d["loc"] == loc and message in d["msg"] for d in detail), detail
        # the request's plant is checked first; the base must be paired with it
        r = client.post("/synthesize", json={"plant": "vam-plant", "scenario": {"name": "mal99"}})
        assert r.status_code == 422 and "vam-plant" in r.json()["detail"][0]["msg"]
        r = client.post("/synthesize", json={"plant": "vam-plant", "scenario": MAL03})
        assert r.status_code == 422, r.text
        [problem] = r.json()["detail"]
        assert problem["loc"] == ["body", "plant"]
        assert "knowledge base 'vam-feed' is for plant 'vam-feed-section'" in problem["msg"]
        assert client.get("/procedures").json() == []


def test_the_pipeline_runs_on_the_plant_its_base_is_paired_with(tiny_kb):
    req = SynthesizeCreate.model_validate({"knowledge_base": "vam-plant-tiny", "scenario": MAL03})
    plant = plant_for(req, tiny_kb)
    assert plant is get_plant("vam-plant")
    named = SynthesizeCreate.model_validate({**req.model_dump(), "plant": "vam-plant"})
    assert plant_for(named, tiny_kb) is plant
    feed = SynthesizeCreate.model_validate({**req.model_dump(), "plant": "vam-feed-section"})
    with pytest.raises(PipelineError, match="plant: knowledge base 'vam-plant-tiny' is for plant"):
        plant_for(feed, tiny_kb)  # a base paired with one plant does not serve another
    bad = SynthesizeCreate.model_validate(
        {"knowledge_base": "vam-plant-tiny", "scenario": {"name": "mal99"}}
    )
    with pytest.raises(PipelineError, match=r"scenario: unknown scenario 'mal99'"):
        plant_for(bad, tiny_kb)

    objective = objective_for(req, plant)
    assert (objective.plant, objective.target, objective.scale) == ("vam-plant", "PC130.PV", 50.0)
    assert objective.normal == plant.signal("PC130.PV").normal

    values = plant.scenario("mal03").resolve(req.scenario.params)
    seen = observe("mal03", values, tiny_kb, objective.target, plant)
    assert seen.at_min == 2.0
    assert seen.qualified["FI101.PV"] == "up" and seen.qualified["PC130.PV"] == "up"
    assert seen.readings["PC130.PV"] > plant.signal("PC130.PV").normal

    the_plan = plan(make_request(tiny_kb, seen.qualified, [objective.target]))
    assert the_plan.elements == ("PC130.SV",)
    assert [a.element for a in the_plan.alternatives] == ["TC140.SV"]
    [move] = [m for m in the_plan.manipulations if m.action == "move"]
    element = element_for(move, plant.id)
    assert (element.tag, element.lo, element.hi, element.max_step) == ("PC130.SV", 0.7, 0.82, 0.05)
    assert element.plant == "vam-plant" and element.unit == "MPaG"
    # a whole-plant policy is never taken for a feed-section one
    assert family_key(tiny_kb, "mal03", (element,), objective, plant.id) != family_key(
        tiny_kb, "mal03", (element_for(move),), objective_for(req)
    )


def test_a_whole_plant_scenario_holds_its_own_target_unless_the_request_names_one(tiny_kb):
    plant = get_plant("vam-plant")
    hac = {"knowledge_base": "vam-plant-tiny", "scenario": {"name": "hac_feed_loss"}}
    req = SynthesizeCreate.model_validate(hac)
    objective = objective_for(req, plant)
    assert (objective.target, objective.normal) == ("LC220.PV", plant.signal("LC220.PV").normal)
    # a normal without a target is the scenario's target's, checked against that tag's span
    level = SynthesizeCreate.model_validate({**hac, "objective": {"normal": 0.6}})
    assert (objective_for(level, plant).target, objective_for(level, plant).normal) == (
        "LC220.PV",
        0.6,
    )
    steam = {"knowledge_base": "vam-plant-tiny", "scenario": {"name": "steam_drum_cooling_loss"}}
    hot = SynthesizeCreate.model_validate({**steam, "objective": {"normal": 160.0}})
    assert objective_for(hot, plant).target == "TC140.PV"
    [(loc, msg)] = _errors(
        {"plant": "vam-plant", "scenario": steam["scenario"], "objective": {"normal": 900.0}}
    )
    assert loc == ("objective",) and "TC140.PV's span" in msg
    # the request's target replaces the scenario's; a feed-section scenario has none
    named = SynthesizeCreate.model_validate({**hac, "objective": {"target": "PC130.PV"}})
    assert objective_for(named, plant).target == "PC130.PV"
    feed = SynthesizeCreate.model_validate({"scenario": MAL03})
    assert objective_for(feed, get_plant("vam-feed-section")).target == "PC130.PV"


def test_a_frozen_transmitter_is_read_from_the_watch_and_diagnosed(tiny_kb):
    plant = get_plant("vam-plant")
    kb = load_source("vam-plant")
    values = plant.scenario("tc140_freeze").resolve({})
    seen = observe("tc140_freeze", values, kb, "PC130.PV", plant)
    # nothing leaves its band: the whole watch is read, and TC140.PV alone stayed flat in it
    assert all(d == "normal" for d in seen.qualified.values())
    assert seen.frozen == ("TC140.PV",)
    result = plan(make_request(kb, seen.qualified, ["PC130.PV"], frozen=seen.frozen))
    assert result.diagnosis[0].malfunctions == ("tc140_freeze",)
    # a base none of whose malfunctions holds a reading is not read for frozen ones
    mal03 = plant.scenario("mal03").resolve({"magnitude": 1.2})
    assert observe("mal03", mal03, tiny_kb, "PC130.PV", plant).frozen == ()
