"""Registers ``TwinSat-v0`` and ``TwinSat3D-v0`` (single and ``vector_entry_point``) with Gymnasium."""

from __future__ import annotations

ENV_ID = "TwinSat-v0"
#: the three-axis environment (:class:`~twinsat_gym.envs.twinsat3d_env.TwinSat3DEnv`)
ENV3D_ID = "TwinSat3D-v0"


def register_envs() -> None:
    """Register ``TwinSat-v0`` and ``TwinSat3D-v0`` (single and vector entry points) with Gymnasium, once."""
    import gymnasium as gym

    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="twinsat_gym.envs.twinsat_env:TwinSatEnv",
            vector_entry_point="twinsat_gym.envs.vector_env:TwinSatVectorEnv",
            max_episode_steps=None,
        )
    if ENV3D_ID not in gym.registry:
        gym.register(
            id=ENV3D_ID,
            entry_point="twinsat_gym.envs.twinsat3d_env:TwinSat3DEnv",
            vector_entry_point="twinsat_gym.envs.vector3d_env:TwinSat3DVectorEnv",
            max_episode_steps=None,
        )
