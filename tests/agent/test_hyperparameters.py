"""agent/hyperparams/ppo.yml: RL Zoo loads it as it is, and our typed loader reads the same file."""

import importlib.util
import json
import subprocess
import sys
from importlib import resources

import pytest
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


# rl_zoo3 patches gymnasium's TimeLimit process-wide when imported, so it runs in a child
# process: the other tests keep gymnasium as it is.
ZOO_SCRIPT = """
import argparse, json, sys, warnings
warnings.simplefilter("ignore")
import torch.nn as nn
from rl_zoo3.exp_manager import ExperimentManager
import opsynth

env_id, config, folder = sys.argv[1:4]
manager = ExperimentManager(
    argparse.Namespace(), "ppo", env_id, folder, config=config,
    hyperparams={"n_envs": 2},  # the Zoo's --hyperparams override: 2 envs build quickly
    n_timesteps=1, eval_freq=-1, device="cpu", verbose=0,
)
model, saved = manager.setup_experiment()
print(json.dumps({
    "saved": {k: v for k, v in saved.items() if isinstance(v, (int, float, str))},
    "n_envs": model.n_envs, "n_steps": model.n_steps, "batch_size": model.batch_size,
    "n_epochs": model.n_epochs, "gamma": model.gamma, "gae_lambda": model.gae_lambda,
    "learning_rate": model.learning_rate(1.0),
    "tanh": model.policy.activation_fn is nn.Tanh, "net_arch": model.policy.net_arch,
    "log_std": float(model.policy.log_std.detach()[0]),
    "normalize": manager.normalize, "normalize_kwargs": manager.normalize_kwargs,
    "env": type(model.get_env()).__name__,
}))
"""


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_rl_zoo3_builds_ppo_from_the_file(env_id, tmp_path):
    if importlib.util.find_spec("rl_zoo3") is None:  # not imported here: see ZOO_SCRIPT
        pytest.skip("rl_zoo3 is not installed (it is in the dev extra)")
    hp = load_hyperparams(env_id)
    out = subprocess.run(
        [sys.executable, "-c", ZOO_SCRIPT, env_id, str(PPO_YML), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    built = json.loads(out.stdout.strip().splitlines()[-1])
    assert built["saved"]["n_envs"] == built["n_envs"] == 2
    assert built["saved"]["n_timesteps"] == hp.n_timesteps
    assert (built["n_steps"], built["batch_size"], built["n_epochs"]) == (30, 480, 10)
    assert built["gamma"] == hp.gamma and built["gae_lambda"] == hp.gae_lambda
    assert built["learning_rate"] == pytest.approx(hp.learning_rate)
    assert built["tanh"] and built["net_arch"] == list(hp.net_arch)
    assert built["log_std"] == pytest.approx(hp.log_std_init)
    assert built["normalize"] and built["env"] == "VecNormalize"
    assert built["normalize_kwargs"] == {
        "norm_obs": hp.norm_obs,
        "norm_reward": hp.norm_reward,
        "clip_obs": hp.clip_obs,
        "gamma": hp.gamma,
    }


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
