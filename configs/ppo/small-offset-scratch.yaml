# PPO from scratch (no LQR pretraining) on small-offset, offset mode, with twinsat train's own
# hyperparameters (the benchmark's are configs/rl-zoo/ppo.yml). Not shipped.
# twinsat train --config configs/ppo/small-offset-scratch.yaml --seed 0 --out runs/small-offset-scratch-s0
TwinSat-v0:
  env_kwargs: {scenario: small-offset, action_mode: offset}
  n_envs: 32
  n_timesteps: 1000000
  policy: MlpPolicy
  normalize: true
  eval_freq: 100000
  eval_episodes: 32
  torch_threads: 1
  n_steps: 128
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: {net_arch: [64, 64], activation_fn: tanh, log_std_init: -1.5}
