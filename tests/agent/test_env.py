"""The gymnasium env contract: check_env on every id, determinism, actions, trips, time limit."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from hypothesis import given, settings
from hypothesis import strategies as st
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from opsynth.agent import (
    ENV_IDS,
    MAL03_STEP_ID,
    Element,
    EnvSpec,
    ScenarioSpace,
    register_envs,
    spec_for,
)
from opsynth.agent.env import ProcedureEnv
from opsynth.agent.episodes import EpisodeBatch, warm_up
from opsynth.simulator import simulate


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_check_env_passes_on_every_registered_id(env_id):
    env = gym.make(env_id)
    sb3_check_env(env.unwrapped, warn=True)
    gym_check_env(env.unwrapped, skip_render_check=True)
    assert env.spec is not None
    assert env.spec.max_episode_steps == spec_for(env_id).episode_minutes == 30


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_module_prefixed_ids_make_the_env_and_registration_is_idempotent(env_id):
    before = gym.spec(env_id)
    register_envs()
    assert gym.spec(env_id) is before
    env = gym.make(f"opsynth:{env_id}")
    assert isinstance(env.unwrapped, ProcedureEnv)
    assert env.unwrapped.task == spec_for(env_id)
    assert before.vector_entry_point == "opsynth.agent.env:ProcedureVectorEnv"


def test_importing_opsynth_registers_the_ids_without_torch():
    code = (
        "import sys, gymnasium as gym\n"
        "env = gym.make('opsynth:opsynth/Mal03Step-v0')\n"
        "print(env.spec.id, 'torch' in sys.modules, 'stable_baselines3' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["opsynth/Mal03Step-v0", "False", "False"]


def _rollout(env_id, seed, steps=40):
    env = gym.make(env_id)
    env.action_space.seed(seed)
    obs, info = env.reset(seed=seed)
    out = [obs]
    rewards, flags = [], []
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        out.append(obs)
        rewards.append(r)
        flags.append((term, trunc))
        if term or trunc:
            break
    return np.array(out), np.array(rewards), flags, info["params"]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_same_rollout(env_id):
    a = _rollout(env_id, 7)
    b = _rollout(env_id, 7)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert a[3] == b[3]
    c = _rollout(env_id, 8)
    if env_id != MAL03_STEP_ID:  # a randomized scenario draws other parameters
        assert c[3] != a[3]


def test_time_limit_truncates_after_30_steps():
    _, rewards, flags, _ = _rollout(MAL03_STEP_ID, 0, steps=40)
    assert len(rewards) == 30
    assert flags[-1] == (False, True)
    assert not any(t for t, _ in flags)


@pytest.mark.parametrize("minutes", [1, 7])
def test_the_env_truncates_at_its_own_spec_episode_length(minutes):
    env = ProcedureEnv(EnvSpec(episode_minutes=minutes))  # no TimeLimit wrapper
    env.reset(seed=0)
    flags = [env.step(np.zeros(1, dtype=np.float32))[2:4] for _ in range(minutes)]
    assert flags[-1] == (False, True)
    assert all(f == (False, False) for f in flags[:-1])


def test_holding_the_set_value_is_pid_alone():
    env = gym.make(MAL03_STEP_ID)
    env.reset(seed=0)
    hold = np.array([2 * (0.784 - 0.5) / 0.36 - 1], dtype=np.float32)
    total = sum(env.step(hold)[1] for _ in range(30))
    assert total == pytest.approx(simulate("mal03", {"magnitude": 1.2}).total_reward, rel=1e-4)


def test_a_trip_terminates_the_episode():
    spec = EnvSpec(
        ScenarioSpace("mal03", {"magnitude": 1.2}),
        elements=(Element("PC130.MV", 0.0, 100.0, 50.0),),
    )
    env = ProcedureEnv(spec)
    env.reset(seed=0)
    steps = 0
    terminated = False
    while not terminated and steps < 30:
        _, _, terminated, _, info = env.step(np.array([1.0], dtype=np.float32))
        steps += 1
    assert terminated and info["tripped"] and steps < 30


def test_reset_options_fix_the_parameters():
    env = ProcedureEnv(EnvSpec(ScenarioSpace("mal03", ranges={"magnitude": (0.9, 1.2)})))
    _, info = env.reset(seed=1, options={"params": {"magnitude": 1.1, "start_min": 5}})
    assert info["params"] == {"magnitude": 1.1, "ramp_min": 0.0, "start_min": 5.0}


@settings(max_examples=30, deadline=None)
@given(
    actions=st.lists(st.floats(-1.5, 1.5), min_size=3, max_size=3),
    lo=st.floats(0.5, 0.7),
    width=st.floats(0.05, 0.16),
    step=st.floats(0.001, 0.2),
)
def test_actions_map_to_the_range_and_respect_the_rate_limit(actions, lo, width, step):
    spec = EnvSpec(elements=(Element("PC130.SV", lo, lo + width, step),))
    batch = EpisodeBatch(spec)
    batch.begin(warm_up("mal03", [{"magnitude": 1.2, "ramp_min": 0.0, "start_min": 0.0}]))
    prev = batch.values.copy()
    for a in actions:
        v = batch.apply(np.array([[a]]))
        target = lo + 0.5 * (np.clip(a, -1, 1) + 1) * width
        assert lo - 1e-12 <= v[0, 0] <= lo + width + 1e-12
        if lo <= prev[0, 0] <= lo + width:  # inside the range the rate limit holds
            assert abs(v[0, 0] - prev[0, 0]) <= step + 1e-12
        if abs(target - prev[0, 0]) <= step:
            assert v[0, 0] == pytest.approx(target)
        batch.advance()
        prev = v.copy()


def test_manual_output_elements_switch_their_controller_to_man():
    spec = EnvSpec(elements=(Element.for_tag("PC130.MV"), Element.for_tag("HV130.MV")))
    env = ProcedureEnv(spec)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.0, 0.0], dtype=np.float32))
    assert info["values"] == {"PC130.MV": pytest.approx(50.0), "HV130.MV": pytest.approx(50.0)}
