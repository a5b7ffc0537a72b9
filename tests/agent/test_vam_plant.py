"""The agent on the whole VAM plant (``vam-plant``): env, PID and oracle, a tiny PPO training
and the procedure it gives, with elements of the whole plant.

The whole plant is about 100 times slower per step than the feed section, and every set-value
change refreshes its Jacobian, so the episodes here are 2 minutes of MAL03 on one to four
plants.
"""

import json

import numpy as np
import pytest

from opsynth.agent import Element, EnvSpec, Objective, ScenarioSpace, SpecError
from opsynth.agent.baselines import oracle, pid_baseline
from opsynth.agent.config import dump, load
from opsynth.agent.env import ProcedureEnv
from opsynth.agent.episodes import warm_up
from opsynth.agent.procedure import synthesize_procedure
from opsynth.agent.training import TrainingSpec, load_run, train
from opsynth.simulator import simulate
from opsynth.simulator.plants import get_plant

PLANT = "vam-plant"
PARAMS = {"magnitude": 1.2, "ramp_min": 0.0, "start_min": 0.0}
# the gas-loop pressure set value (the seed's tag) and the reactor exit temperature's, which
# the feed section does not have
ELEMENTS = ("PC130.SV", "TC140.SV")
MINUTES = 2
TINY = {
    "n_envs": 2,
    "n_steps": 4,
    "batch_size": 8,
    "n_epochs": 1,
    "policy_kwargs": {"net_arch": [8]},
}


@pytest.fixture(scope="module")
def spec():
    return EnvSpec.for_plant(PLANT, "mal03", PARAMS, elements=ELEMENTS, episode_minutes=MINUTES)


@pytest.fixture(scope="module")
def starts():
    return warm_up("mal03", [PARAMS], PLANT)


@pytest.fixture(scope="module")
def step_oracle(spec, starts):
    return oracle(spec, starts, max_iter=1)


def test_the_spec_takes_the_whole_plants_table_and_keeps_it_in_json(spec):
    vam = get_plant(PLANT)
    assert spec.plant == PLANT and spec.definition() is vam
    for e in spec.elements:
        sig = vam.signal(e.tag)
        assert (e.lo, e.hi, e.max_step, e.plant) == (sig.set_lo, sig.set_hi, sig.max_step, PLANT)
    assert spec.objective.target == vam.reward_tag == "PC130.PV"
    assert spec.objective.normal == vam.signal("PC130.PV").normal != 0.784
    assert spec.objective.scale == 50.0  # the seed's 50 /MPa, as on the feed section
    assert {"TC140.PV", "TC140.SV", "TC140.MV", "PC130.PV"} <= set(spec.observations)
    data = json.loads(json.dumps(dump(spec)))
    assert data["scenario"]["plant"] == PLANT and data["elements"][1]["plant"] == PLANT
    assert load(EnvSpec, data) == spec
    # the feed section's JSON form has no plant key (stored specs read as before)
    assert "plant" not in dump(EnvSpec())["scenario"]


def test_parts_of_another_plant_are_refused_with_the_fix():
    with pytest.raises(SpecError, match=r"not a settable tag; settable: PC130\.SV"):
        Element.for_tag("TC140.SV")  # the feed section's table
    with pytest.raises(SpecError, match="unknown scenario 'catalyst_decay'"):
        ScenarioSpace("catalyst_decay")
    assert ScenarioSpace("catalyst_decay", plant=PLANT).plant == PLANT
    with pytest.raises(SpecError, match=r"for plant vam-feed-section .* EnvSpec.for_plant"):
        EnvSpec(ScenarioSpace("mal03", plant=PLANT))
    with pytest.raises(SpecError, match=r"unknown tag 'TC999\.PV' of plant vam-plant"):
        Objective.for_plant(PLANT, target="TC999.PV")
    with pytest.raises(SpecError, match="unknown plant 'nope'"):
        Element.for_tag("PC130.SV", plant="nope")


def test_the_env_steps_the_whole_plant_with_its_elements(spec):
    env = ProcedureEnv(spec)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs) and env.action_space.shape == (2,)
    start = info["values"]
    tc140 = get_plant(PLANT).signal("TC140.SV")
    assert start["TC140.SV"] == pytest.approx(tc140.normal)
    obs, reward, terminated, truncated, info = env.step(np.array([1.0, -1.0], dtype=np.float32))
    # the top of PC130.SV's range is closer than one rate-limited step; TC140.SV moves one step
    assert info["values"]["PC130.SV"] == pytest.approx(spec.elements[0].hi)
    assert info["values"]["TC140.SV"] == pytest.approx(start["TC140.SV"] - tc140.max_step)
    assert env.observation_space.contains(obs) and not terminated and not truncated
    assert reward == pytest.approx(max(0.0, 1 - 50 * abs(info["target"] - spec.objective.normal)))
    assert env._batch.readings["TC140.SV"][0] == pytest.approx(info["values"]["TC140.SV"])
    *_, truncated, info = env.step(np.zeros(2, dtype=np.float32))
    assert truncated and info["t_min"] == MINUTES


def test_pid_alone_is_the_simulators_pid_run_on_the_whole_plant(spec, starts):
    rollout = pid_baseline(spec, starts)
    sim = simulate("mal03", PARAMS, minutes=MINUTES, plant=PLANT)
    for tag in ("PC130.PV", "FI101.PV", "TC140.PV"):
        np.testing.assert_allclose(rollout.signals[tag][0], sim.signals[tag], rtol=1e-12)
    assert rollout.total_reward[0] == pytest.approx(sim.total_reward, rel=1e-12)
    normal = get_plant(PLANT).signal("FI101.PV").normal
    assert sim.signals["FI101.PV"][0] > 1.2 * normal  # MAL03: FI101 jumps at the onset


def test_the_oracle_beats_pid_alone_within_the_rate_limits(spec, starts, step_oracle):
    pid = pid_baseline(spec, starts)
    assert step_oracle.total_reward[0] > pid.total_reward[0]
    first = np.array([pid.signals[e.tag][0, 0] for e in spec.elements])
    moves = np.abs(np.diff(np.vstack([first, step_oracle.values[0]]), axis=0))
    assert np.all(moves <= np.array([e.max_step for e in spec.elements]) + 1e-9)
    assert np.all(step_oracle.values[0] <= np.array([e.hi for e in spec.elements]))


@pytest.mark.slow
def test_a_tiny_ppo_run_gives_a_procedure_on_whole_plant_tags(tmp_path, spec, step_oracle):
    run = TrainingSpec(
        spec, str(tmp_path / "run"), timesteps=16, seed=0, overrides=TINY, eval_every=10
    )
    result = train(run)
    assert result.timesteps == 16
    policy = load_run(result.run_dir)
    assert policy.spec == spec
    procedure = synthesize_procedure(spec, PARAMS, policy.act, oracle_result=step_oracle)
    assert procedure.plant == PLANT and procedure.steps
    units = {e.tag: e.unit for e in spec.elements}
    assert {s.element for s in procedure.steps} <= set(ELEMENTS)
    assert all(s.unit == units[s.element] for s in procedure.steps)
    assert set(procedure.kpis) == {"proposed", "pid", "oracle"}
    assert "TC140.PV" in procedure.trajectories["proposed"].signals
    vam_limited = {s.tag for s in get_plant(PLANT).signals if s.alarm_lo or s.alarm_hi}
    assert {v.tag for v in procedure.limit_check.violations} <= vam_limited
