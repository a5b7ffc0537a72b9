"""A tiny training run saves a whole run folder and reloads; budgets, threshold, progress."""

import json
import tempfile
from pathlib import Path

import numpy as np
import pytest

from opsynth.agent import MAL03_STEP_ID, SpecError, spec_for
from opsynth.agent.config import dump, load
from opsynth.agent.hyperparameters import PPOHyperparams, load_hyperparams
from opsynth.agent.runs import CurvePoint
from opsynth.agent.training import TrainingSpec, eval_starts, load_run, train
from opsynth.agent.vec_env import BatchedProcedureVecEnv

TINY = {
    "n_envs": 8,
    "n_steps": 30,
    "batch_size": 60,
    "n_epochs": 2,
    "policy_kwargs": {"net_arch": [16]},
}


def _spec(tmp_path, **kw):
    args = {"timesteps": 480, "seed": 3, "overrides": TINY, **kw}
    return TrainingSpec(spec_for(MAL03_STEP_ID), str(tmp_path / "run"), **args)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("train")
    # a temp dir of this run's own: SB3 would put its logger's folder there, and no parallel
    # test can put one there instead
    own_tmp = tmp_path_factory.mktemp("tempdir")
    saved, tempfile.tempdir = tempfile.tempdir, str(own_tmp)
    try:
        points = []
        result = train(_spec(tmp), progress=points.append)
    finally:
        tempfile.tempdir = saved
    return result, points, set(own_tmp.glob("SB3-*"))


@pytest.mark.slow
def test_run_folder_holds_model_statistics_config_and_curve(tiny_run):
    result, _, new_sb3_dirs = tiny_run
    root = Path(result.run_dir)
    for name in ("model.zip", "vecnormalize.pkl", "config.json", "curve.csv", "sb3/progress.csv"):
        assert (root / name).is_file(), name
    assert not new_sb3_dirs  # SB3's logger writes into the run folder
    config = json.loads((root / "config.json").read_text())
    assert config["hyperparams"]["net_arch"] == [16]
    assert config["result"]["timesteps"] == result.timesteps == 480
    assert result.stopped == "timesteps"
    json.dumps(dump(result), allow_nan=False)


@pytest.mark.slow
def test_progress_reaches_the_subscriber_every_rollout(tiny_run):
    _, points, _ = tiny_run
    assert [p.timesteps for p in points] == [240, 480]
    assert all(isinstance(p, CurvePoint) for p in points)
    assert points[-1].episodes == 16 and points[-1].eval_reward is not None


@pytest.mark.slow
def test_reloaded_policy_acts_like_the_saved_one(tiny_run):
    result, _, _ = tiny_run
    policy = load_run(result.run_dir)
    assert policy.vecnormalize is not None and policy.vecnormalize.training is False
    starts = eval_starts(policy.spec, 1, 0)
    again = load_run(result.run_dir)
    obs = BatchedProcedureVecEnv(policy.spec, 1, seed=0).reset()
    np.testing.assert_array_equal(policy.act(obs), again.act(obs))
    assert policy.evaluate(starts)[0] == pytest.approx(result.best_eval_reward, rel=1e-6)


@pytest.mark.slow
def test_same_seed_same_training(tmp_path, tiny_run):
    result, _, _ = tiny_run
    again = train(_spec(tmp_path))
    assert again.best_eval_reward == pytest.approx(result.best_eval_reward, abs=1e-9)


@pytest.mark.slow
def test_reward_threshold_and_wall_time_stop_early(tmp_path):
    low = train(_spec(tmp_path / "a", timesteps=5000, reward_threshold=0.0))
    assert low.stopped == "reward_threshold" and low.timesteps < 1000
    quick = train(_spec(tmp_path / "b", timesteps=100_000, wall_time_s=0.01))
    assert quick.stopped == "wall_time" and quick.timesteps < 1000


def test_training_spec_round_trips(tmp_path):
    spec = _spec(tmp_path, reward_threshold=28.0, wall_time_s=30.0)
    assert load(TrainingSpec, json.loads(json.dumps(dump(spec)))) == spec


def test_hyperparameters_come_from_yaml_per_env_id():
    hp = load_hyperparams(MAL03_STEP_ID)
    assert isinstance(hp, PPOHyperparams) and hp.n_envs >= 16
    assert load_hyperparams("no/such-v0") == load_hyperparams("default")
    with pytest.raises(SpecError, match="unknown keys \\['n_env'\\]"):
        load_hyperparams(overrides={"n_env": 4})
    with pytest.raises(SpecError, match="not a multiple of batch_size"):
        load_hyperparams(overrides={"n_envs": 7, "n_steps": 30, "batch_size": 64})


def test_missing_run_files_are_named(tmp_path):
    from opsynth.agent import RunError

    with pytest.raises(RunError, match=r"missing model\.zip"):
        load_run(tmp_path)


@pytest.mark.slow
def test_tensorboard_log_writes_the_run_s_scalars(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    points = []
    spec = _spec(tmp_path, timesteps=240, tensorboard_log=str(tmp_path / "tb"))
    result = train(spec, progress=points.append)
    events = list((tmp_path / "tb" / "run").glob("events.out.tfevents.*"))
    assert len(events) == 1
    acc = EventAccumulator(str(events[0]))
    acc.Reload()
    assert {"rollout/ep_rew_mean", "time/fps"} <= set(acc.Tags()["scalars"])
    (logged,) = acc.Scalars("rollout/ep_rew_mean")
    assert logged.step == result.timesteps == 240
    assert logged.value == pytest.approx(points[-1].episode_reward_mean, rel=1e-5)
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["training"]["tensorboard_log"] == str(tmp_path / "tb")
    assert load_run(result.run_dir).spec == spec_for(MAL03_STEP_ID)


def test_tensorboard_log_without_tensorboard_is_a_clear_error(tmp_path, monkeypatch):
    from stable_baselines3.common import logger as sb3_logger

    monkeypatch.setattr(sb3_logger, "SummaryWriter", None)
    with pytest.raises(SpecError, match=r"needs the tensorboard package.*pip install tensorboard"):
        train(_spec(tmp_path, tensorboard_log=str(tmp_path / "tb")))
    assert not (tmp_path / "tb").exists()
    with pytest.raises(SpecError, match="tensorboard_log must be a folder path"):
        _spec(tmp_path, tensorboard_log="")
