"""PID alone and the oracle on known cases."""

import os

import numpy as np
import pytest

from opsynth.agent import MAL03_STEP_ID, EnvSpec, ScenarioSpace, spec_for
from opsynth.agent.baselines import OracleCache, oracle, pid_baseline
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


def test_oracle_is_deterministic_and_its_cache_replays_it(step_oracle, tmp_path):
    spec, result = step_oracle
    cache = OracleCache(tmp_path)
    again = oracle(spec, warm_up("mal03", [spec.scenario.fixed_values()]), max_iter=10, cache=cache)
    np.testing.assert_array_equal(again.values, result.values)
    assert not again.cached and again.evaluations > 0
    assert len(list(tmp_path.glob("*.npy"))) == 1
    # the same problem again (start states built anew): the stored values, replayed
    hit = oracle(spec, warm_up("mal03", [spec.scenario.fixed_values()]), max_iter=10, cache=cache)
    assert hit.cached and hit.evaluations == 0
    np.testing.assert_array_equal(hit.values, result.values)
    assert hit.total_reward[0] == result.total_reward[0]
    np.testing.assert_array_equal(
        hit.rollout.signals["PC130.PV"], result.rollout.signals["PC130.PV"]
    )


def test_the_oracle_cache_keys_the_exact_problem_and_survives_bad_files(tmp_path):
    spec = spec_for(MAL03_STEP_ID)
    starts = warm_up("mal03", [spec.scenario.fixed_values()])
    key = OracleCache.key(spec, starts, 10, 1e-6)
    other_start = warm_up("mal03", [{**spec.scenario.fixed_values(), "magnitude": 1.1}])
    assert OracleCache.key(spec, other_start, 10, 1e-6) != key
    assert OracleCache.key(spec, starts, 20, 1e-6) != key
    wider = EnvSpec(spec.scenario, episode_minutes=20)
    assert OracleCache.key(wider, starts, 10, 1e-6) != key
    cache = OracleCache(tmp_path)
    shape = (1, 30, 1)
    cache.path(key).write_bytes(b"not an array")  # a torn or foreign file: a miss, not an error
    assert cache.get(key, shape) is None
    cache.put(key, np.zeros((1, 20, 1)))  # stored under the wrong shape: a miss
    assert cache.get(key, shape) is None
    small = OracleCache(tmp_path / "small", keep=2)
    for i, name in enumerate(("a", "b", "c")):
        small.put(name, np.full(shape, float(i)))
        os.utime(small.path(name), (i + 1e9, i + 1e9))  # distinct ages, oldest first
    assert sorted(f.stem for f in small.root.glob("*")) == ["b", "c"]  # the oldest pruned
    stored = small.get("c", shape)
    assert stored is not None and stored[0, 0, 0] == 2.0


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
