"""agent/hyperparams/ppo.yml: RL Zoo loads it as it is, and our typed loader reads the same file."""

import argparse
from importlib import resources

import pytest
import torch.nn as nn
import yaml

from opsynth.agent import ENV_IDS, MAL03_RAMP_ID, MAL03_STEP_ID, SpecError
from opsynth.agent.hyperparameters import (
    load_hyperparams,
    parse_policy_kwargs,
    read_hyperparams_file,
)

PPO_YML = resources.files("opsynth.agent").joinpath("hyperparams", "ppo.yml")


def test_the_file_is_in_rl_zoo_layout():
    data = yaml.safe_load(PPO_YML.read_text("utf-8"))
    for key in ("default", *ENV_IDS):
        section = data[key]
        assert isinstance(section["policy_kwargs"], str)  # the Zoo evaluates a string
        assert isinstance(section["n_timesteps"], int)
        assert "lr_schedule" not in section  # not a PPO argument: the Zoo would pass it on


@pytest.mark.filterwarnings("ignore:You have specified a mini-batch size")  # 2 envs, not 16
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_rl_zoo3_builds_ppo_from_the_file(env_id, tmp_path):
    exp_manager = pytest.importorskip("rl_zoo3.exp_manager")  # in the dev extra
    hp = load_hyperparams(env_id)
    manager = exp_manager.ExperimentManager(
        argparse.Namespace(),
        "ppo",
        env_id,
        str(tmp_path),
        config=str(PPO_YML),
        hyperparams={"n_envs": 2},  # the Zoo's --hyperparams override: 2 envs build quickly
        n_timesteps=1,
        eval_freq=-1,
        device="cpu",
        verbose=0,
    )
    model, saved = manager.setup_experiment()
    assert saved["n_envs"] == model.n_envs == 2
    assert saved["n_timesteps"] == hp.n_timesteps
    assert manager.n_timesteps == 1
    assert (model.n_steps, model.batch_size, model.n_epochs) == (30, 480, 10)
    assert model.gamma == hp.gamma and model.gae_lambda == hp.gae_lambda
    assert model.learning_rate(1.0) == pytest.approx(hp.learning_rate)
    assert model.policy.activation_fn is nn.Tanh
    assert model.policy.net_arch == list(hp.net_arch)
    assert manager.normalize and manager.normalize_kwargs["clip_obs"] == hp.clip_obs
    assert manager.normalize_kwargs["norm_reward"] is hp.norm_reward
    model.get_env().close()


def test_our_loader_reads_the_zoo_strings_with_types():
    hp = load_hyperparams(MAL03_RAMP_ID)
    assert hp.n_envs == 128 and hp.net_arch == (64, 64) and hp.activation_fn == "tanh"
    assert hp.log_std_init == -1.0 and hp.lr_schedule == "constant"
    assert load_hyperparams(MAL03_STEP_ID).n_envs == 64
    # an override in the mapping layout merges into the Zoo string's values
    small = load_hyperparams(MAL03_STEP_ID, overrides={"policy_kwargs": {"net_arch": [16]}})
    assert small.net_arch == (16,) and small.log_std_init == -1.0
    linear = load_hyperparams(overrides={"learning_rate": "lin_3e-4"})
    assert (linear.learning_rate, linear.lr_schedule) == (3e-4, "linear")
    assert linear.ppo_kwargs()["learning_rate"](0.5) == pytest.approx(1.5e-4)


def test_policy_kwargs_strings_are_parsed_not_evaluated():
    assert parse_policy_kwargs("dict(net_arch=[8, 4], activation_fn=nn.ReLU)") == {
        "net_arch": [8, 4],
        "activation_fn": "relu",
    }
    for bad, message in [
        ("__import__('os').system('true')", "not of the form dict"),
        ("dict(net_arch=[8], activation_fn=nn.GELU)", r"activation_fn=nn\.GELU; valid"),
        ("dict(net_arch=make())", "net_arch=make\\(\\) is not a literal"),
        ("dict(**other)", "name each key"),
        ("dict(net_arch=[8]", "not of the form dict"),
    ]:
        with pytest.raises(SpecError, match=message):
            parse_policy_kwargs(bad, "test")


def test_bad_values_name_the_key(tmp_path):
    with pytest.raises(SpecError, match="learning_rate 'cos_1e-3'; use a number or lin_"):
        load_hyperparams(overrides={"learning_rate": "cos_1e-3"})
    with pytest.raises(SpecError, match="n_timesteps must be >= 1"):
        load_hyperparams(overrides={"n_timesteps": 0})
    path = tmp_path / "ppo.yml"
    path.write_text('default:\n  policy_kwargs: "dict(net_arch=[0])"\n')
    with pytest.raises(SpecError, match=r"net_arch \[0\] needs widths >= 1"):
        load_hyperparams(path=path)
    assert "default" in read_hyperparams_file(path)
