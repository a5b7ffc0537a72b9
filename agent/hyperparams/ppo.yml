# PPO hyperparameters per env id (RL Zoo layout). `default` serves any other EnvSpec
# (e.g. a fixed MAL03 case from `opsynth synthesize`). Keys:
#   n_envs          slots of the batched VecEnv (one plant batch; the throughput lever)
#   normalize       VecNormalize arguments, saved with the model
#   lr_schedule     constant | linear (learning_rate decays linearly to 0 over the budget)
#   the rest        stable_baselines3.PPO arguments; policy_kwargs.activation_fn: tanh | relu
# n_steps x n_envs is the rollout size; keep it a multiple of batch_size.

default: &step
  n_envs: 64
  policy: MlpPolicy
  n_steps: 30
  batch_size: 480
  n_epochs: 10
  learning_rate: 1.0e-3
  lr_schedule: constant
  gamma: 0.95
  gae_lambda: 0.9
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [64, 64]
    activation_fn: tanh
    log_std_init: -1.0
  normalize:
    norm_obs: true
    norm_reward: false
    clip_obs: 10.0

opsynth/Mal03Step-v0:
  <<: *step

opsynth/Mal03Ramp-v0:
  <<: *step
  n_envs: 128
