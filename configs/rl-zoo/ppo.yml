# PPO hyperparameters for TwinSat-v0 in rl-baselines3-zoo's format (keyed by env id).
# These are stable-baselines3's PPO defaults except the rollout and minibatch sizes, with
# VecNormalize on observations: the setting `twinsat rl-benchmark` measures (docs/rl.md).
#
#   python -m rl_zoo3.train --algo ppo --env TwinSat-v0 --gym-packages twinsat_gym -conf configs/rl-zoo/ppo.yml
#   python -m rl_zoo3.enjoy --algo ppo --env TwinSat-v0 --gym-packages twinsat_gym -f logs/ --no-render
#
# Another scenario: add  --env-kwargs scenario:"'short-tether'" action_mode:"'length'"
TwinSat-v0:
  env_kwargs: {scenario: nominal, action_mode: length}
  n_envs: 16
  n_timesteps: !!float 5e5
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  n_steps: 256
  batch_size: 1024
