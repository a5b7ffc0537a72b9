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
# process: the other tests keep gymnasium as it is. One child builds every id in turn (one
# interpreter and torch start-up instead of one per id).
ZOO_SCRIPT = """
import argparse, json, sys, warnings
warnings.simplefilter("ignore")
import torch.nn as nn
from rl_zoo3.exp_manager import ExperimentManager
import opsynth

config, folder, env_ids = sys.argv[1], sys.argv[2], sys.argv[3:]
for env_id in env_ids:
  manager = ExperimentManager(
    argparse.Namespace(), "ppo", env_id, f"{folder}/{env_id.replace('/', '_')}", config=config,
    hyperparams={"n_envs": 2},  # the Zoo's --hyperparams override: 2 envs build quickly
    n_timesteps=1, eval_freq=-1, device="cpu", verbose=0,
  )
  model, saved = manager.setup_experiment()
  print(json.dumps({
    "env_id": env_id,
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
def test_rl_zoo3_builds_ppo_from_the_file(tmp_path):
    if importlib.util.find_spec("rl_zoo3") is None:  # not imported here: see ZOO_SCRIPT
        pytest.skip("rl_zoo3 is not installed (it is in the dev extra)")
    out = subprocess.run(
        [sys.executable, "-c", ZOO_SCRIPT, str(PPO_YML), str(tmp_path), *ENV_IDS],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    lines = [json.loads(line) for line in out.stdout.splitlines() if line.startswith('{"env_id"')]
    assert [b["env_id"] for b in lines] == list(ENV_IDS)
    for built in lines:
        _check_built(built, load_hyperparams(built["env_id"]))


def _check_built(built, hp):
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
