"""Agents for ``TwinSat-v0`` with one interface (stable-baselines3's ``predict``), training,
evaluation and the ``twinsat compare`` main job.

    import agents
    from twinsat_gym.envs.twinsat_env import TwinSatEnv
    env = TwinSatEnv(scenario="short-tether")
    policy = agents.make("lqr", env)            # or "passive", "pd", "mpc", "robust", "hold", "ppo" (path=...)
    obs, _ = env.reset(seed=0)
    action, _ = policy.predict(obs)             # one observation or a batch

* ``passive`` (:mod:`.passive`) -- the zero action.
* ``pd`` (:mod:`.pd`) -- differential/common tether PD law on relative pitch and separation.
* ``lqr`` (:mod:`.lqr`) -- discrete-time LQR on the ZOH model of the env's loop, from
  :func:`twinsat_gym.linearize`, with the slew-limited actuator in the state.
* ``mpc`` (:mod:`.mpc`) -- linear MPC on the same model with the actuator range, the slew rate and
  the tethers' slack constraint (OSQP; the extra ``twinsat_gym[control]``).
* ``gated`` (:mod:`.gated`) -- gated tilt PD on the whole-system pitch for stiff (real) tethers:
  consistent tether-length tilts, moved only toward each satellite's own relative angle.
* ``hold`` (:mod:`.hold`) -- attitude hold through the tether pairs, for tethers of any stiffness:
  each pair tilts its satellite toward the local vertical, with a rate damper.
* ``robust`` (:mod:`.robust_lqr`) -- multi-model LQR: one gain for the parameter ranges of the ``-dr``
  scenarios (mean LQ cost over vertex, midpoint and random models).
* ``lqr3d`` (:mod:`.lqr3d`) -- discrete LQR for the three-axis ``TwinSat3D-v0`` from central differences
  of the spatial model; refuses, naming the modes, a loop that is not stabilizable.
* ``ppo`` (:mod:`.ppo`) -- a trained SB3 model (PPO; SAC too when its record says so).
* ``sac`` -- the same for a model saved by SB3's SAC (``path=...``).

CLI modules: :mod:`.train` (``twinsat train``), :mod:`.evaluate` (``twinsat evaluate``),
:mod:`.compare` (``twinsat compare``).
"""

from __future__ import annotations

from pathlib import Path

AGENTS = ("passive", "pd", "lqr", "mpc", "robust", "gated", "hold", "ppo", "sac", "lqr3d")

__all__ = ["AGENTS", "make", "models_dir"]


def models_dir() -> Path:
    """The directory of the shipped PPO models, ``agents/models/`` (package data: ``<name>.zip``,
    ``<name>.json``, ``<name>.vecnormalize.pkl``), in a checkout and in an installed wheel alike.

    Returns
    -------
    pathlib.Path
        An existing directory (``FileNotFoundError`` for a zipped installation, which is not supported).
    """
    path = Path(__file__).parent / "models"
    if not path.is_dir():
        raise FileNotFoundError(f"{path} is not a directory (zipped installs are not supported: install "
                                "twinsat_gym unzipped, as pip does)")
    return path


def make(name: str, env, **kwargs):
    """A policy by name for ``env``.

    Parameters
    ----------
    name : str
        One of :data:`AGENTS`, or ``"ppo:PATH"`` / ``"sac:PATH"`` for ``make("ppo", env, path=PATH)``.
    env : TwinSatEnv, TwinSatVectorEnv, TwinSatSB3VecEnv, TwinSat3DEnv or TwinSat3DVectorEnv
        The env the policy acts in (its action mode, control step and nominal parameters).
    **kwargs
        The agent's options: ``pd``: ``gains``; ``lqr``: ``q``, ``r``, ``discrete``, ``actuator``,
        ``typical_command``, ``rate_weight``; ``mpc``: ``horizon``, ``strain_margin``, ``slack_weight``
        and the LQR's; ``robust``: ``ranges``, ``n_random``, ``seed`` (or ``design``) and the LQR's;
        ``gated``: ``omega``, ``zeta``, ``reach``, ``creep``, ``release``, ``hold_deg``,
        ``tilt_limit_deg``, ``gate``, ``allow_stable``, ``max_tilt_rate``;
        ``hold``: ``line_gain``, ``rate_gain``, ``hold_deg``;
        ``lqr3d``: ``r``, ``typical_command``;
        ``ppo``, ``sac``: ``path`` (required; a file or a shipped model's name) or ``model``.

    Returns
    -------
    agents.base.Policy
        ``policy.predict(obs) -> (action, state)``, actions in [-1, 1].
    """
    for algo in ("ppo", "sac"):
        if isinstance(name, str) and name.startswith(algo + ":"):
            name, kwargs = algo, {**kwargs, "path": name[len(algo) + 1:]}
    if name == "sac":
        from .ppo import PPOPolicy

        return PPOPolicy(env, **{"algo": "sac", **kwargs})
    if name == "passive":
        from .passive import PassivePolicy

        return PassivePolicy(env, **kwargs)
    if name == "pd":
        from .pd import PDPolicy

        return PDPolicy(env, **kwargs)
    if name == "lqr":
        from .lqr import LQRPolicy

        return LQRPolicy(env, **kwargs)
    if name == "mpc":
        from .mpc import MPCPolicy

        return MPCPolicy(env, **kwargs)
    if name == "robust":
        from .robust_lqr import RobustLQRPolicy

        return RobustLQRPolicy(env, **kwargs)
    if name == "gated":
        from .gated import GatedTiltPolicy

        return GatedTiltPolicy(env, **kwargs)
    if name == "hold":
        from .hold import AttitudeHoldPolicy

        return AttitudeHoldPolicy(env, **kwargs)
    if name == "lqr3d":
        from .lqr3d import LQR3DPolicy

        return LQR3DPolicy(env, **kwargs)
    if name == "ppo":
        from .ppo import PPOPolicy

        return PPOPolicy(env, **kwargs)
    raise ValueError(f"agent name={name!r} is not one of {AGENTS} (or 'ppo:PATH', 'sac:PATH')")
