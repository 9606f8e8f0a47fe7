"""The Gymnasium environment ``TwinSat-v0`` (single and batched), its scenarios, rendering and the
stable-baselines3 adapter (imported lazily from :mod:`.sb3`, the only module that imports SB3);
beside it the three-axis ``TwinSat3D-v0`` (:mod:`.twinsat3d_env`, :mod:`.vector3d_env`).

    import gymnasium as gym, twinsat_gym
    env = gym.make("TwinSat-v0", scenario="short-tether", action_mode="length")
    venv = gym.make_vec("TwinSat-v0", num_envs=64, vectorization_mode="vector_entry_point")
    env3d = gym.make("TwinSat3D-v0", action_mode="length+offset", offset_axis="pitch")
"""

from __future__ import annotations

from .config import observation_layout
from .registration import ENV3D_ID, ENV_ID, register_envs
from .rendering import save_episode_gif
from .scenarios import SCENARIOS, Scenario, get_scenario

__all__ = ["ENV3D_ID", "ENV_ID", "SCENARIOS", "Scenario", "TwinSat3DEnv", "TwinSat3DVectorEnv", "TwinSatEnv",
           "TwinSatSB3VecEnv", "TwinSatVectorEnv", "get_scenario",
           "observation_layout", "register_envs", "save_episode_gif"]


def __getattr__(name):  # lazy: gymnasium classes and SB3 only when asked for
    if name == "TwinSatEnv":
        from .twinsat_env import TwinSatEnv

        return TwinSatEnv
    if name == "TwinSatVectorEnv":
        from .vector_env import TwinSatVectorEnv

        return TwinSatVectorEnv
    if name == "TwinSat3DEnv":
        from .twinsat3d_env import TwinSat3DEnv

        return TwinSat3DEnv
    if name == "TwinSat3DVectorEnv":
        from .vector3d_env import TwinSat3DVectorEnv

        return TwinSat3DVectorEnv
    if name == "TwinSatSB3VecEnv":
        from .sb3 import TwinSatSB3VecEnv

        return TwinSatSB3VecEnv
    raise AttributeError(f"module 'twinsat_gym.envs' has no attribute {name!r}")
