# PPO for TwinSat-v0, scenario small-offset, action mode offset (rl-baselines3-zoo layout, see agents/config.py).
# twinsat train --config configs/ppo/small-offset.yaml --seed 0 --ship-as agents/models/small-offset-offset
# The policy is first behaviour-cloned from the discrete LQR (pretrain block, DART-style noisy
# rollouts), then fine-tuned by PPO on the env's reward: the warm-started alternative to learning from
# scratch (the shipped models learn from scratch: twinsat rl-benchmark, configs/rl-zoo/ppo.yml, docs/rl.md).
TwinSat-v0:
  env_kwargs: {scenario: small-offset, action_mode: offset}
  n_envs: 32
  n_timesteps: 600000
  policy: MlpPolicy
  normalize: true
  eval_freq: 50000
  eval_episodes: 32
  torch_threads: 1
  pretrain: {expert: lqr, episodes: 32, noisy_passes: 3, noise: 0.5, epochs: 100, learning_rate: 0.001, explore_std: 0.5}
  n_steps: 128
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.00001
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.1
  ent_coef: 0.0
  max_grad_norm: 0.5
  target_kl: 0.02
  policy_kwargs: {net_arch: [64, 64], activation_fn: tanh}
