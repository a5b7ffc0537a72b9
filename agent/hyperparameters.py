"""PPO hyperparameters: one YAML section per env id (``agent/hyperparams/ppo.yml``).

The file is in RL Zoo's layout, so ``rl_zoo3`` trains from it as it is (``python -m
rl_zoo3.train --algo ppo --env opsynth/Mal03Step-v0 --gym-packages opsynth --conf-file
agent/hyperparams/ppo.yml``): ``n_timesteps``, ``normalize`` as VecNormalize's arguments,
``learning_rate`` a number or ``"lin_<initial>"`` (linear decay to 0), and ``policy_kwargs``
as the Zoo's ``"dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-1.0)"`` string.
This loader reads that string with :mod:`ast` (literals and ``nn.Tanh`` / ``nn.ReLU`` only,
never ``eval``) and validates every value into :class:`PPOHyperparams`; it also accepts
``policy_kwargs`` as a YAML mapping with ``activation_fn: tanh | relu`` and
``lr_schedule: constant | linear`` (the layout of ``config.json`` and of ``overrides``).
"""

from __future__ import annotations

import ast
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from opsynth.agent.config import load
from opsynth.agent.errors import SpecError

DEFAULT_KEY = "default"
ACTIVATIONS = ("tanh", "relu")
SCHEDULES = ("constant", "linear")
ZOO_ACTIVATIONS = {"nn.Tanh": "tanh", "nn.ReLU": "relu"}
ZOO_LINEAR_PREFIX = "lin_"


@dataclass(frozen=True)
class PPOHyperparams:
    """PPO's arguments plus the batched VecEnv size and the VecNormalize settings.

    ``n_timesteps`` is RL Zoo's training budget (env steps), read by ``rl_zoo3``; opsynth's
    jobs take theirs from ``TrainingSpec.timesteps``.
    """

    n_envs: int = 64
    n_timesteps: int = 200_000
    policy: str = "MlpPolicy"
    n_steps: int = 30
    batch_size: int = 480
    n_epochs: int = 10
    learning_rate: float = 1e-3
    lr_schedule: str = "constant"
    gamma: float = 0.95
    gae_lambda: float = 0.9
    clip_range: float = 0.2
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    net_arch: tuple[int, ...] = (64, 64)
    activation_fn: str = "tanh"
    log_std_init: float = -1.0
    norm_obs: bool = True
    norm_reward: bool = False
    clip_obs: float = 10.0

    def __post_init__(self) -> None:
        if self.n_envs < 1 or self.n_steps < 1 or self.batch_size < 2 or self.n_epochs < 1:
            raise SpecError(
                f"hyperparameters: n_envs ({self.n_envs}), n_steps ({self.n_steps}), "
                f"n_epochs ({self.n_epochs}) must be >= 1 and batch_size ({self.batch_size}) >= 2"
            )
        if (self.n_envs * self.n_steps) % self.batch_size:
            raise SpecError(
                f"hyperparameters: the rollout n_steps x n_envs = {self.n_steps} x {self.n_envs} "
                f"= {self.n_steps * self.n_envs} is not a multiple of batch_size "
                f"{self.batch_size}; pick batch_size dividing it"
            )
        if self.activation_fn not in ACTIVATIONS:
            raise SpecError(
                f"hyperparameters: activation_fn {self.activation_fn!r}; valid: "
                f"{', '.join(ACTIVATIONS)}"
            )
        if self.lr_schedule not in SCHEDULES:
            raise SpecError(
                f"hyperparameters: lr_schedule {self.lr_schedule!r}; valid: {', '.join(SCHEDULES)}"
            )
        if not (0 < self.gamma <= 1 and 0 < self.gae_lambda <= 1 and self.learning_rate > 0):
            raise SpecError(
                "hyperparameters: need 0 < gamma, gae_lambda <= 1 and learning_rate > 0"
            )
        if self.n_timesteps < 1:
            raise SpecError(f"hyperparameters: n_timesteps must be >= 1, got {self.n_timesteps}")
        if not self.net_arch or any(w < 1 for w in self.net_arch):
            raise SpecError(f"hyperparameters: net_arch {list(self.net_arch)} needs widths >= 1")

    def ppo_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``stable_baselines3.PPO`` (without env, seed, logger)."""
        import torch.nn as nn

        activation: type[nn.Module] = nn.Tanh if self.activation_fn == "tanh" else nn.ReLU
        lr0 = self.learning_rate
        lr: float | Callable[[float], float] = lr0
        if self.lr_schedule == "linear":

            def lr_linear(progress_remaining: float) -> float:
                return lr0 * progress_remaining

            lr = lr_linear
        return {
            "policy": self.policy,
            "n_steps": self.n_steps,
            "batch_size": self.batch_size,
            "n_epochs": self.n_epochs,
            "learning_rate": lr,
            "gamma": self.gamma,
            "gae_lambda": self.gae_lambda,
            "clip_range": self.clip_range,
            "ent_coef": self.ent_coef,
            "vf_coef": self.vf_coef,
            "max_grad_norm": self.max_grad_norm,
            "policy_kwargs": {
                "net_arch": list(self.net_arch),
                "activation_fn": activation,
                "log_std_init": self.log_std_init,
            },
        }


def from_yaml_section(d: Mapping[str, Any], where: str = "hyperparameters") -> PPOHyperparams:
    """A section of the YAML file (RL Zoo's layout or the mapping form: nested
    ``policy_kwargs`` and ``normalize``) as typed hyperparameters; a SpecError names an
    unknown key or a bad value."""
    flat: dict[str, Any] = {}
    for key, value in from_zoo(d, where).items():
        if key in ("policy_kwargs", "normalize"):
            if not isinstance(value, Mapping):
                raise SpecError(f"{where}: {key} must be a mapping, got {value!r}")
            flat.update(value)
        else:
            flat[key] = value
    names = [f.name for f in fields(PPOHyperparams)]
    unknown = sorted(set(flat) - set(names))
    if unknown:
        raise SpecError(f"{where}: unknown keys {unknown}; valid: {', '.join(names)}")
    return load(PPOHyperparams, flat, where)


def parse_policy_kwargs(text: str, where: str = "hyperparameters") -> dict[str, Any]:
    """RL Zoo's ``policy_kwargs`` string as a mapping, e.g. ``"dict(net_arch=[64, 64],
    activation_fn=nn.Tanh, log_std_init=-1.0)"`` -> ``{"net_arch": [64, 64], "activation_fn":
    "tanh", "log_std_init": -1.0}``. Parsed with :mod:`ast`: literal values, and
    ``nn.Tanh`` / ``nn.ReLU`` for ``activation_fn``; anything else raises SpecError."""
    shape = "dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-1.0)"
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError:
        raise SpecError(f"{where}: policy_kwargs {text!r} is not of the form {shape}") from None
    call = tree.body
    if not (
        isinstance(call, ast.Call)
        and isinstance(call.func, ast.Name)
        and call.func.id == "dict"
        and not call.args
    ):
        raise SpecError(f"{where}: policy_kwargs {text!r} is not of the form {shape}")
    out: dict[str, Any] = {}
    for kw in call.keywords:
        source = ast.unparse(kw.value)
        if kw.arg is None:
            raise SpecError(f"{where}: policy_kwargs: **{source} is not supported; name each key")
        if kw.arg == "activation_fn":
            if source not in ZOO_ACTIVATIONS:
                raise SpecError(
                    f"{where}: policy_kwargs activation_fn={source}; valid: "
                    f"{', '.join(ZOO_ACTIVATIONS)}"
                )
            out[kw.arg] = ZOO_ACTIVATIONS[source]
            continue
        try:
            out[kw.arg] = ast.literal_eval(kw.value)
        except ValueError:
            raise SpecError(
                f"{where}: policy_kwargs {kw.arg}={source} is not a literal (number, list, ...)"
            ) from None
    return out


def from_zoo(section: Mapping[str, Any], where: str = "hyperparameters") -> dict[str, Any]:
    """A section in RL Zoo's layout rewritten into the mapping layout (other keys unchanged):
    ``policy_kwargs`` string -> mapping, ``learning_rate: "lin_<x>"`` -> ``learning_rate: x``
    with ``lr_schedule: linear``."""
    out = dict(section)
    kwargs = out.get("policy_kwargs")
    if isinstance(kwargs, str):
        out["policy_kwargs"] = parse_policy_kwargs(kwargs, where)
    lr = out.get("learning_rate")
    if isinstance(lr, str):
        if not lr.startswith(ZOO_LINEAR_PREFIX):
            raise SpecError(
                f"{where}: learning_rate {lr!r}; use a number or {ZOO_LINEAR_PREFIX}<initial> "
                "(RL Zoo's linear schedule, e.g. lin_1e-3)"
            )
        try:
            out["learning_rate"] = float(lr[len(ZOO_LINEAR_PREFIX) :])
        except ValueError:
            raise SpecError(
                f"{where}: learning_rate {lr!r}: {lr[len(ZOO_LINEAR_PREFIX) :]!r} is not a number"
            ) from None
        if out.get("lr_schedule", "linear") != "linear":
            raise SpecError(f"{where}: learning_rate {lr!r} is linear but lr_schedule is not")
        out["lr_schedule"] = "linear"
    return out


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def read_hyperparams_file(path: str | Path | None = None) -> dict[str, Any]:
    """All sections of a hyperparameter YAML file (default: the packaged ppo.yml)."""
    if path is None:
        text = (
            resources.files("opsynth.agent").joinpath("hyperparams", "ppo.yml").read_text("utf-8")
        )
        where = "agent/hyperparams/ppo.yml"
    else:
        try:
            text = Path(path).read_text("utf-8")
        except OSError as exc:
            raise SpecError(f"hyperparameter file {path}: {exc.strerror}") from None
        where = str(path)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise SpecError(f"hyperparameter file {where}: {exc}") from None
    if not isinstance(data, dict):
        raise SpecError(f"hyperparameter file {where}: expected a mapping of env ids")
    return data


def load_hyperparams(
    key: str = DEFAULT_KEY,
    path: str | Path | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> PPOHyperparams:
    """The section ``key`` (falling back to ``default``), with ``overrides`` merged in."""
    data = read_hyperparams_file(path)
    section = data.get(key, data.get(DEFAULT_KEY))
    if section is None:
        raise SpecError(
            f"no hyperparameters for {key!r} and no {DEFAULT_KEY!r} section; "
            f"sections: {', '.join(map(str, data))}"
        )
    where = f"hyperparams[{key}]"
    merged = _merge(from_zoo(section, where), from_zoo(overrides or {}, f"{where} overrides"))
    return from_yaml_section(merged, where=where)
