# PPO hyperparameters for TwinSat-v0 at real stiffness (C >= 1e8), in rl-baselines3-zoo's format.
# configs/rl-zoo/ppo.yml with the minibatch of configs/ppo/stiff-short-tether.yaml (256 instead of
# 1024: 160 gradient steps per rollout instead of 40), the setting that learns stiff-short-tether in
# 300k steps; `twinsat rl-benchmark --design real` measures it (docs/rl.md).
#
#   python -m rl_zoo3.train --algo ppo --env TwinSat-v0 --gym-packages twinsat_gym -conf configs/rl-zoo/ppo-real.yml
TwinSat-v0:
  env_kwargs: {scenario: stiff-short-tether, action_mode: length}
  n_envs: 16
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  n_steps: 256
  batch_size: 256
