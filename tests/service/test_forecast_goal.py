"""A forecast is a goal, not a reading: when the target still reads normal but PID alone is
forecast to lose too much, the pipeline gives the planner the target as a goal to correct on the
forecast's side (Observed.forecast_goals -> make_request(forecast=...)), and the diagnosis reads
the readings alone (service.pipeline.observe / plan_stage; planner in this process, no
training)."""

import pytest

from opsynth.knowledge import Direction
from opsynth.planner import plan
from opsynth.service.models import SynthesizeCreate
from opsynth.service.pipeline import load_base, objective_for, observe, plan_stage
from opsynth.service.results import Forecast, Observed
from opsynth.simulator.plants import get_plant

UP, DOWN, NORMAL = Direction.UP, Direction.DOWN, Direction.NORMAL


class InProcess:
    """The planner of plan_stage run in this process (no child, no deadline)."""

    def deadline(self, request):
        return None

    def plan(self, request, deadline=None):
        return plan(request)


def _forecast(act: bool) -> Forecast:
    return Forecast(
        at_min=5.0,
        minutes=30,
        target="PC130.PV",
        pid_reward=20.0 if act else 29.9,
        maximum=30.0,
        loss=10.0 if act else 0.1,
        threshold=0.02,
        peak_deviation=0.004,
        peak_min=20.0,
        direction=UP,
        act=act,
        text="",
    )


def _seen(act: bool) -> Observed:
    readings = {"FI101.PV": 101.0, "PC130.PV": 0.785, "PC130.MV": 50.0}
    qualified = {"FI101.PV": UP, "PC130.PV": NORMAL, "PC130.MV": NORMAL}
    return Observed(5.0, readings, qualified, _forecast(act))


@pytest.fixture(scope="module")
def feed():
    return load_base("vam-feed")


def test_the_forecast_goes_to_the_planner_as_a_goal_and_the_reading_as_read(feed):
    req = SynthesizeCreate.model_validate({"scenario": {"name": "mal03"}})
    asked, the_plan, _ = plan_stage(req, feed, _seen(act=True), "PC130.PV", InProcess())
    assert asked.observed()["PC130.PV"] is NORMAL and asked.forecast == (("PC130.PV", UP),)
    assert [d.malfunctions for d in the_plan.diagnosis] == [("fi101_bias",)]
    assert [(g.tag, g.current, g.source) for g in the_plan.goals] == [("PC130.PV", UP, "forecast")]
    assert the_plan.elements == ("PC130.SV",)
    assert "acting on a forecast" in the_plan.reasoning[1].summary

    # a forecast that says nothing to do sets no goal deviation
    _, calm, _ = plan_stage(req, feed, _seen(act=False), "PC130.PV", InProcess())
    assert calm.status == "satisfied" and calm.goals[0].source == "observed"


def test_the_operators_reading_of_the_target_comes_before_the_forecast(feed):
    req = SynthesizeCreate.model_validate(
        {"scenario": {"name": "mal03"}, "observations": [{"tag": "PC130.PV", "reading": "down"}]}
    )
    asked, the_plan, _ = plan_stage(req, feed, _seen(act=True), "PC130.PV", InProcess())
    assert asked.forecast == () and asked.observed()["PC130.PV"] is DOWN
    assert [(g.current, g.source) for g in the_plan.goals] == [(DOWN, "observed")]


def test_a_zero_reading_analyser_is_diagnosed_from_the_readings_not_the_forecast():
    # vam-plant's analyser_bottoms_zero: LC211.PV still reads normal when the analysers read
    # zero; the forecast (LC211.PV up under PID alone) was diagnosed as separator_cw_loss
    plant, kb = get_plant("vam-plant"), load_base("vam-plant")
    req = SynthesizeCreate.model_validate(
        {"plant": "vam-plant", "scenario": {"name": "analyser_bottoms_zero"}}
    )
    objective = objective_for(req, plant)
    values = plant.scenario("analyser_bottoms_zero").resolve({})
    seen = observe("analyser_bottoms_zero", values, kb, objective.target, plant)
    assert objective.target == "LC211.PV" and seen.qualified["LC211.PV"] is NORMAL
    assert seen.forecast is not None and seen.forecast.act
    assert seen.forecast_goals() == {"LC211.PV": UP}
    assert "a goal forecast up (not as a reading)" in seen.forecast.text
    _, the_plan, _ = plan_stage(req, kb, seen, objective.target, InProcess())
    assert the_plan.diagnosis[0].malfunctions == ("analyser_bottoms_zero",)
    assert the_plan.goals[0].source == "forecast" and the_plan.elements
