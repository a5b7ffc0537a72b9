"""The gymnasium vector env: make_vec's vector entry point against sync, autoreset, seeding."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from opsynth.agent import (
    ENV_IDS,
    MAL03_RAMP_ID,
    MAL03_STEP_ID,
    Element,
    EnvSpec,
    ScenarioSpace,
    SpecError,
    spec_for,
)
from opsynth.agent.env import ProcedureEnv, ProcedureVectorEnv
from opsynth.agent.vec_env import BatchedProcedureVecEnv, SB3VecEnv

TRIPPING = EnvSpec(
    ScenarioSpace("mal03", {"magnitude": 1.2}),
    elements=(Element("PC130.MV", 0.0, 100.0, 50.0),),
    episode_minutes=12,
)


def assert_info_close(a, b, where="info"):
    assert sorted(a) == sorted(b), where
    for key in a:
        x, y = a[key], b[key]
        if isinstance(x, dict):
            assert_info_close(x, y, f"{where}[{key}]")
        elif x.dtype == object:
            assert len(x) == len(y)
            for u, v in zip(x, y, strict=True):
                assert (u is None) == (v is None), f"{where}[{key}]"
                if u is not None:
                    np.testing.assert_allclose(u, v, rtol=1e-5, atol=1e-6, err_msg=where)
        elif x.dtype == bool or np.issubdtype(x.dtype, np.integer):
            np.testing.assert_array_equal(x, y, err_msg=f"{where}[{key}]")
        else:
            np.testing.assert_allclose(x, y, rtol=1e-5, atol=1e-6, err_msg=f"{where}[{key}]")


def _rollout(env, actions, seed):
    obs, info = env.reset(seed=seed)
    out = [(obs, None, None, None, info)]
    for a in actions:
        out.append(env.step(a))
    env.close()
    return out


def assert_same_rollout(a, b):
    for k, (x, y) in enumerate(zip(a, b, strict=True)):
        np.testing.assert_allclose(x[0], y[0], rtol=1e-5, atol=1e-6, err_msg=f"obs at {k}")
        if k:
            np.testing.assert_allclose(x[1], y[1], atol=1e-6, err_msg=f"reward at {k}")
            np.testing.assert_array_equal(x[2], y[2], err_msg=f"terminated at {k}")
            np.testing.assert_array_equal(x[3], y[3], err_msg=f"truncated at {k}")
        assert_info_close(x[4], y[4], f"info at {k}")


def _actions(n, steps, k=1, seed=0):
    return np.random.default_rng(seed).uniform(-1, 1, (steps, n, k)).astype(np.float32)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_make_vec_vector_entry_point_is_the_batched_vector_env(env_id):
    venv = gym.make_vec(env_id, num_envs=5, vectorization_mode="vector_entry_point")
    assert isinstance(venv, gym.vector.VectorEnv)
    assert isinstance(venv.unwrapped, ProcedureVectorEnv)
    assert venv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    single = gym.make(env_id)
    assert venv.single_observation_space == single.observation_space
    assert venv.single_action_space == single.action_space
    assert venv.observation_space.shape == (5, *single.observation_space.shape)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == venv.observation_space.shape and obs.dtype == np.float32
    assert venv.observation_space.contains(obs)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_make_vec_equals_the_single_envs_for_the_same_seeds(env_id, mode):
    n, steps = 3, 64  # crosses two episode ends (30 steps each)
    ours = gym.make_vec(
        env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=mode
    )
    sync = gym.make_vec(
        env_id, num_envs=n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}
    )
    actions = _actions(n, steps)
    a, b = _rollout(ours, actions, 11), _rollout(sync, actions, 11)
    assert_same_rollout(a, b)
    truncations = np.array([step[3] for step in a[1:]])
    assert truncations.any(axis=0).all()  # every sub-env's episode did end
    if env_id == MAL03_RAMP_ID:  # sub-env i is seeded 11 + i: the draws differ
        params = a[0][4]["params"]["magnitude"]
        assert len(set(params.tolist())) == n


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_a_trip_terminates_one_sub_env_and_autoresets_it_like_sync(mode):
    hold_and_trip = np.array([[1.0], [0.0]], dtype=np.float32)  # open fully / hold 50 %
    actions = np.repeat(hold_and_trip[None], 26, axis=0)
    ours = ProcedureVectorEnv(2, TRIPPING, autoreset_mode=mode)
    sync = SyncVectorEnv([lambda: ProcedureEnv(TRIPPING)] * 2, autoreset_mode=mode)
    a, b = _rollout(ours, actions, 0), _rollout(sync, actions, 0)
    assert_same_rollout(a, b)
    terminated = np.array([step[2] for step in a[1:]])
    truncated = np.array([step[3] for step in a[1:]])
    assert terminated[:, 0].any() and not terminated[:, 1].any()
    assert truncated[:, 1].sum() == 2  # 12-minute episodes: ends at steps 12 and 24 (or 25)


def test_next_step_autoreset_returns_the_first_observation_with_zero_reward():
    venv = gym.make_vec(MAL03_STEP_ID, num_envs=2, vectorization_mode="vector_entry_point")
    first, _ = venv.reset(seed=0)
    zero = np.zeros((2, 1), dtype=np.float32)
    for _ in range(30):
        obs, reward, terminated, truncated, info = venv.step(zero)
    assert truncated.all() and not terminated.any() and (info["t_min"] == 30).all()
    obs, reward, terminated, truncated, info = venv.step(zero)
    np.testing.assert_array_equal(obs, first)
    assert (reward == 0).all() and not (terminated | truncated).any()
    assert (info["t_min"] == 0).all() and (info["total_reward"] == 0).all()


def test_same_step_autoreset_puts_the_last_observation_in_the_info():
    venv = ProcedureVectorEnv(2, MAL03_STEP_ID, autoreset_mode=AutoresetMode.SAME_STEP)
    first, _ = venv.reset(seed=0)
    zero = np.zeros((2, 1), dtype=np.float32)
    for _ in range(29):
        venv.step(zero)
    obs, _, _, truncated, info = venv.step(zero)
    assert truncated.all() and info["_final_obs"].all()
    np.testing.assert_array_equal(obs, first)
    assert not np.array_equal(info["final_obs"][0], first[0])
    assert (info["final_info"]["t_min"] == 30).all()
    assert info["final_info"]["total_reward"] == pytest.approx(
        np.full(2, info["final_info"]["total_reward"][0])
    )
    assert venv.episodes == 2


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_same_vector_rollout(env_id):
    def run(seed):
        venv = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point")
        return _rollout(venv, _actions(3, 35), seed)

    assert_same_rollout(run(4), run(4))
    if env_id == MAL03_RAMP_ID:
        assert not np.array_equal(run(4)[0][0], run(5)[0][0])


def test_reset_options_fix_the_parameters_of_every_sub_env():
    venv = ProcedureVectorEnv(2, MAL03_RAMP_ID)
    _, info = venv.reset(seed=0, options={"params": {"magnitude": 1.1, "start_min": 5}})
    assert info["params"]["magnitude"].tolist() == [1.1, 1.1]
    assert info["params"]["start_min"].tolist() == [5.0, 5.0]


def test_bad_arguments_are_clear_errors():
    with pytest.raises(SpecError, match=r"max_episode_steps=40 differs .* episode_minutes=30"):
        gym.make_vec(
            MAL03_STEP_ID, num_envs=2, vectorization_mode="vector_entry_point",
            max_episode_steps=40,
        )  # fmt: skip
    with pytest.raises(SpecError, match=r"num_envs must be an integer >= 1"):
        ProcedureVectorEnv(0, MAL03_STEP_ID)
    with pytest.raises(SpecError, match=r"autoreset_mode .* not supported"):
        ProcedureVectorEnv(2, MAL03_STEP_ID, autoreset_mode=AutoresetMode.DISABLED)
    with pytest.raises(SpecError, match="unknown env id 'opsynth/Nope-v0'"):
        ProcedureVectorEnv(2, "opsynth/Nope-v0")
    venv = ProcedureVectorEnv(2, MAL03_STEP_ID)
    with pytest.raises(SpecError, match="3 seeds for num_envs=2"):
        venv.reset(seed=[1, 2, 3])
    venv.reset(seed=0)
    with pytest.raises(SpecError, match=r"actions of shape \(3, 1\); expected \(2, 1\)"):
        venv.step(np.zeros((3, 1)))
    with pytest.raises(SpecError, match=r"needs AutoresetMode.SAME_STEP"):
        SB3VecEnv(gym.make_vec(MAL03_STEP_ID, num_envs=2, vectorization_mode="vector_entry_point"))


def test_the_sb3_adapter_works_over_any_same_step_vector_env():
    n = 2
    sync = gym.make_vec(
        MAL03_RAMP_ID, num_envs=n, vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP},
    )  # fmt: skip
    adapters = [SB3VecEnv(sync), BatchedProcedureVecEnv(spec_for(MAL03_RAMP_ID), n)]
    runs = []
    for venv in adapters:
        venv.seed(3)
        out = [(venv.reset(), None, None, None)]
        out += [venv.step(a) for a in _actions(n, 31)]
        runs.append(out)
    for k, (x, y) in enumerate(zip(*runs, strict=True)):
        np.testing.assert_allclose(x[0], y[0], rtol=1e-5, atol=1e-6, err_msg=f"obs at {k}")
        if k:
            np.testing.assert_allclose(x[1], y[1], atol=1e-6)
            np.testing.assert_array_equal(x[2], y[2])
            for u, v in zip(x[3], y[3], strict=True):
                assert sorted(u) == sorted(v)
                if "terminal_observation" in u:
                    assert u["TimeLimit.truncated"] is v["TimeLimit.truncated"] is True
                    np.testing.assert_allclose(
                        u["terminal_observation"], v["terminal_observation"], rtol=1e-5, atol=1e-6
                    )
                    assert u["params"] == pytest.approx(v["params"])
    assert runs[0][30][2].all()  # both episodes ended at step 30
