# PPO hyperparameters per env id, in RL Zoo's layout: rl_zoo3 trains from this file as it is
#   python -m rl_zoo3.train --algo ppo --env opsynth/Mal03Step-v0 --gym-packages opsynth \
#       --conf-file agent/hyperparams/ppo.yml
# and opsynth reads it with typed validation (agent/hyperparameters.py). `default` serves any
# other EnvSpec (e.g. a fixed MAL03 case from `opsynth synthesize`). Keys:
#   n_envs          slots of the batched VecEnv (one plant batch; the throughput lever)
#   n_timesteps     RL Zoo's budget (env steps); opsynth's jobs take TrainingSpec.timesteps
#   normalize       VecNormalize arguments, saved with the model
#   learning_rate   a number (constant) or "lin_<initial>" (linear decay to 0 over the budget)
#   policy_kwargs   RL Zoo's dict(...) string: net_arch, activation_fn nn.Tanh | nn.ReLU,
#                   log_std_init (read with ast by opsynth, never evaluated)
#   the rest        stable_baselines3.PPO arguments
# n_steps x n_envs is the rollout size; keep it a multiple of batch_size.

default: &step
  n_envs: 64
  n_timesteps: 200000
  policy: MlpPolicy
  n_steps: 30
  batch_size: 480
  n_epochs: 10
  learning_rate: 1.0e-3
  gamma: 0.95
  gae_lambda: 0.9
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-1.0)"
  normalize:
    norm_obs: true
    norm_reward: false
    clip_obs: 10.0

opsynth/Mal03Step-v0:
  <<: *step

opsynth/Mal03Ramp-v0:
  <<: *step
  n_envs: 128
