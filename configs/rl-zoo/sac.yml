# SAC hyperparameters for TwinSat-v0 in rl-baselines3-zoo's format (keyed by env id).
# stable-baselines3's SAC defaults except the number of parallel envs (4: one gradient step per 4
# transitions), the network (64 x 64, as PPO's) and the warm-up (1000 random steps), with VecNormalize
# on observations: the setting `twinsat rl-benchmark` measures (docs/rl.md).
#
#   python -m rl_zoo3.train --algo sac --env TwinSat-v0 --gym-packages twinsat_gym -conf configs/rl-zoo/sac.yml
#   python -m rl_zoo3.enjoy --algo sac --env TwinSat-v0 --gym-packages twinsat_gym -f logs/ --no-render
TwinSat-v0:
  env_kwargs: {scenario: nominal, action_mode: length}
  n_envs: 4
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  learning_starts: 1000
  policy_kwargs: {net_arch: [64, 64]}
