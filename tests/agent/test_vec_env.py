"""The batched VecEnv: SB3's auto-reset semantics, seeding, and agreement with the env."""

import numpy as np
import pytest

from opsynth.agent import MAL03_RAMP_ID, MAL03_STEP_ID, Element, EnvSpec, ScenarioSpace, spec_for
from opsynth.agent.env import ProcedureEnv
from opsynth.agent.vec_env import BatchedProcedureVecEnv


def test_episodes_end_after_30_steps_with_terminal_observations():
    venv = BatchedProcedureVecEnv(spec_for(MAL03_STEP_ID), 4, seed=0)
    obs = venv.reset()
    first = obs.copy()
    for k in range(30):
        obs, reward, done, infos = venv.step(np.zeros((4, 1)))
        assert reward.shape == (4,)
        if k < 29:
            assert not done.any()
    assert done.all()
    for info in infos:
        assert info["TimeLimit.truncated"] is True
        assert info["terminal_observation"].shape == (7,)
    np.testing.assert_array_equal(obs, first)  # the fixed scenario restarts where it began


def test_same_seed_same_transitions_and_seed_applies_at_reset():
    def run(seed):
        venv = BatchedProcedureVecEnv(spec_for(MAL03_RAMP_ID), 3)
        venv.seed(seed)
        out = [venv.reset()]
        rng = np.random.default_rng(0)
        for _ in range(35):
            out.append(venv.step(rng.uniform(-1, 1, (3, 1)))[0])
        return np.array(out)

    np.testing.assert_array_equal(run(5), run(5))
    assert not np.array_equal(run(5), run(6))


def test_a_slot_matches_the_single_env_on_the_same_scenario():
    spec = EnvSpec(ScenarioSpace("mal03", {"magnitude": 1.1, "ramp_min": 10, "start_min": 20}))
    venv = BatchedProcedureVecEnv(spec, 2, seed=0)
    env = ProcedureEnv(spec)
    o_v = venv.reset()
    o_e, _ = env.reset(seed=0)
    np.testing.assert_allclose(o_v[0], o_e, rtol=1e-5, atol=1e-6)
    actions = np.linspace(-1, 1, 12)
    for a in actions:
        o_v, r_v, _, _ = venv.step(np.array([[a], [a]]))
        o_e, r_e, _, _, _ = env.step(np.array([a], dtype=np.float32))
        np.testing.assert_allclose(o_v[0], o_e, rtol=1e-5, atol=1e-6)
        assert r_v[0] == pytest.approx(r_e, abs=1e-6)


def test_a_tripped_slot_restarts_while_the_others_run_on():
    spec = EnvSpec(
        ScenarioSpace("mal03", {"magnitude": 1.2}),
        elements=(Element("PC130.MV", 0.0, 100.0, 50.0),),
    )
    venv = BatchedProcedureVecEnv(spec, 2, seed=0)
    venv.reset()
    hold = 0.0  # 50 % = the normal opening in [-1, 1]
    tripped_at = None
    for k in range(30):
        obs, _, done, infos = venv.step(np.array([[1.0], [hold]]))
        if done[0]:
            tripped_at = k
            assert infos[0]["tripped"] and not infos[0]["TimeLimit.truncated"]
            assert not done[1]
            break
    assert tripped_at is not None
    # slot 0 is back at its procedure start, slot 1 keeps its age
    assert venv.batch.steps.tolist() == [0, tripped_at + 1]
    ref = ProcedureEnv(spec).reset(seed=0)[0]
    np.testing.assert_allclose(obs[0], ref, rtol=1e-6)
    for _ in range(30 - tripped_at - 1):
        _, _, done, _ = venv.step(np.array([[hold], [hold]]))
    assert done[1] and not done[0]
