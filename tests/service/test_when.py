"""When to act: a target still inside its band is decided on the forecast of PID alone over
the objective's horizon (service.pipeline.observe / forecast): a goal forecast off normal, not a
reading (Observed.forecast_goals); planner only, no training."""

import pytest
from pydantic import ValidationError

from opsynth.agent.spec import Objective
from opsynth.planner import make_request, plan
from opsynth.service.models import SynthesizeCreate
from opsynth.service.pipeline import (
    ACT_THRESHOLD,
    HORIZON_MIN,
    act_for,
    forecast,
    load_base,
    observe,
)
from opsynth.service.settings import Settings
from opsynth.simulator.plants import get_plant
from opsynth.simulator.run import prepare

FEED = get_plant("vam-feed-section")
BAND = 0.005  # PC130.PV's qualification band in vam-feed, MPaG


@pytest.fixture(scope="module")
def kb():
    return load_base("vam-feed")


def _seen(kb, scenario, params, **kw):
    values = FEED.scenario(scenario).resolve(params)
    return observe(scenario, values, kb, "PC130.PV", FEED, **kw)


def test_a_small_ramp_inside_the_band_is_forecast_off_normal_and_gets_a_plan(kb):
    seen = _seen(kb, "mal03", {"magnitude": 0.99, "ramp_min": 10})
    # still inside its band when the watch ends: the band alone said "normal"
    assert abs(seen.readings["PC130.PV"] - 0.784) <= BAND
    ahead = seen.forecast
    assert ahead is not None and ahead.act and ahead.direction == "down"
    assert ahead.at_min == seen.at_min and ahead.minutes == HORIZON_MIN
    assert ahead.loss > ahead.threshold * ahead.maximum and ahead.peak_deviation < 0
    assert ahead.loss == pytest.approx(ahead.maximum - ahead.pid_reward)
    # the reading stays as read; the forecast is the goal's deviation to correct
    assert seen.qualified["PC130.PV"] == "normal"
    assert seen.forecast_goals() == {"PC130.PV": "down"}
    assert "act" in ahead.text and f"{ahead.pid_reward:.2f} of 30" in ahead.text
    the_plan = plan(make_request(kb, seen.qualified, ["PC130.PV"], forecast=seen.forecast_goals()))
    assert the_plan.elements == ("PC130.SV",)
    assert the_plan.goals[0].source == "forecast" and the_plan.goals[0].current == "down"

    # the same plant with a threshold no loss reaches: nothing to do, as before
    lenient = _seen(kb, "mal03", {"magnitude": 0.99, "ramp_min": 10}, act_threshold=1.0)
    assert lenient.qualified["PC130.PV"] == "normal" and not lenient.forecast.act
    assert lenient.forecast_goals() == {}
    assert lenient.forecast.pid_reward == pytest.approx(ahead.pid_reward)
    assert plan(make_request(kb, lenient.qualified, ["PC130.PV"])).elements == ()


def test_an_instrument_fault_still_needs_nothing_and_names_its_forecast(kb):
    seen = _seen(kb, "fi101_bias", {})
    assert seen.qualified["FI101.PV"] == "up" and seen.qualified["PC130.PV"] == "normal"
    ahead = seen.forecast
    assert ahead is not None and not ahead.act and ahead.direction == "normal"
    assert ahead.loss < 1e-9 and ahead.pid_reward == pytest.approx(HORIZON_MIN)
    assert ahead.text.endswith("nothing to do.") and "threshold 0.60 (2% of" in ahead.text
    assert seen.forecast_goals() == {}
    the_plan = plan(make_request(kb, seen.qualified, ["PC130.PV"]))
    assert the_plan.elements == () and the_plan.status == "satisfied"


def test_a_target_outside_its_band_is_not_forecast(kb):
    seen = _seen(kb, "mal03", {"magnitude": 1.2})
    assert seen.qualified["PC130.PV"] == "up" and seen.forecast is None


def test_the_forecast_puts_the_plant_back_as_it_was():
    running, _, _ = prepare("mal03", {"magnitude": 1.01, "start_min": 3.0}, plant=FEED)
    before, t = running.read(), running.t
    ahead = forecast(running, Objective(), 3.0, minutes=5)
    assert running.t == t and running.read()["PC130.PV"] == before["PC130.PV"]
    assert running.read()["FI101.PV"] == before["FI101.PV"]
    assert 3.0 <= ahead.peak_min <= 8.0 and ahead.peak_deviation > 0 and ahead.maximum == 5


def test_the_threshold_comes_from_the_request_else_the_setting():
    req = SynthesizeCreate.model_validate({"scenario": {"name": "mal03"}, "act_threshold": 0.1})
    assert act_for(req) == 0.1
    assert act_for(SynthesizeCreate.model_validate({"scenario": {"name": "mal03"}})) == 0.02
    assert Settings.model_fields["act_threshold"].default == ACT_THRESHOLD == 0.02
    for bad in (1.5, -0.1, float("nan")):
        with pytest.raises(ValidationError) as info:
            SynthesizeCreate.model_validate({"scenario": {"name": "mal03"}, "act_threshold": bad})
        assert info.value.errors()[0]["loc"] == ("act_threshold",)
