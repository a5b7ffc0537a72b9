"""PID alone and the oracle on known cases."""

import numpy as np
import pytest

from opsynth.agent import MAL03_STEP_ID, EnvSpec, ScenarioSpace, spec_for
from opsynth.agent.baselines import oracle, pid_baseline
from opsynth.agent.episodes import warm_up
from opsynth.simulator import simulate


@pytest.fixture(scope="module")
def step_oracle():
    spec = spec_for(MAL03_STEP_ID)
    return spec, oracle(spec, warm_up("mal03", [spec.scenario.fixed_values()]), max_iter=10)


@pytest.mark.parametrize(
    "params",
    [{"magnitude": 1.2}, {"magnitude": 1.1, "ramp_min": 20, "start_min": 10}, {"magnitude": 0.9}],
)
def test_pid_baseline_is_the_simulators_pid_run(params):
    spec = EnvSpec(ScenarioSpace("mal03", params))
    rollout = pid_baseline(spec, warm_up("mal03", [spec.scenario.fixed_values()]))
    ref = simulate("mal03", params)
    assert rollout.total_reward[0] == pytest.approx(ref.total_reward, abs=1e-9)
    np.testing.assert_allclose(rollout.signals["PC130.PV"][0], ref.signals["PC130.PV"])


def test_pid_alone_on_the_step_totals_0_91_of_30():
    spec = spec_for(MAL03_STEP_ID)
    rollout = pid_baseline(spec, warm_up("mal03", [spec.scenario.fixed_values()]))
    assert rollout.total_reward[0] == pytest.approx(0.91, abs=0.01)


def test_oracle_beats_the_proportional_rule_on_the_step(step_oracle):
    _, result = step_oracle
    assert result.total_reward[0] >= 28.5  # the P-rule reaches 23.7, PID alone 0.91
    v = result.values[0, :, 0]
    assert np.all(np.abs(np.diff(np.r_[0.784, v])) <= 0.1 + 1e-9)  # rate limit held
    assert v.min() >= 0.5 - 1e-12 and v.max() <= 0.86 + 1e-12
    assert not result.rollout.tripped[0]


def test_oracle_is_deterministic(step_oracle):
    spec, result = step_oracle
    again = oracle(spec, warm_up("mal03", [spec.scenario.fixed_values()]), max_iter=10)
    np.testing.assert_array_equal(again.values, result.values)


def test_oracle_handles_several_scenarios_in_one_batch():
    spec = EnvSpec(ScenarioSpace("mal03", ranges={"magnitude": (0.9, 1.2)}))
    params = [
        {"magnitude": 1.2, "ramp_min": 0.0, "start_min": 0.0},
        {"magnitude": 1.1, "ramp_min": 15.0, "start_min": 20.0},
    ]
    result = oracle(spec, warm_up("mal03", params), max_iter=6)
    pid = pid_baseline(spec, warm_up("mal03", params))
    assert result.values.shape == (2, 30, 1)
    assert (result.total_reward > pid.total_reward + 10).all()
