"""Benchmarks of the package (an application; ``twinsat benchmark`` runs it).

- :mod:`.speed`: measured speed of the simulator, the environment and PPO training, as ratios
  against baselines measured in the same run (``benchmark.md``/``.csv``/``.json``).

The RL benchmark (PPO and SAC over seeds) is part of the agents layer: :mod:`agents.rl_benchmark`.
"""
