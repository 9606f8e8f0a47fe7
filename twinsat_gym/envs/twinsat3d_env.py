"""``TwinSat3D-v0``: the three-axis (spatial) twin-satellite attitude dynamics as a Gymnasium
environment (one row of the :class:`~.config3d.Engine3D`)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..spatial.params import SpatialParams
from .config3d import (
    Engine3D,
    Env3DConfig,
    make_config3d,
    observation_layout3d,
    observation_space3d,
    parse_reset_options3d,
    schema_signature3d,
)
from .step3d import STEP3D

__all__ = ["TwinSat3DEnv", "observation_layout3d"]

_ROW0 = np.zeros(1, dtype=np.int64)


def _row(info: dict) -> dict:
    """Row 0 of an :meth:`Engine3D.info` dict, as Python scalars and arrays."""
    out = {}
    for k, v in info.items():
        if isinstance(v, dict):
            out[k] = {kk: float(vv[0]) for kk, vv in v.items()}
        elif k in ("theta", "jacobi"):
            out[k] = float(v[0])
        elif k == "termination_reason":
            out[k] = str(v[0])
        else:
            out[k] = v[0]
    return out


class TwinSat3DEnv(gym.Env):
    r"""Three-axis attitude of two satellites joined by four very short elastic tethers, on a
    circular orbit (beyond the paper: its pitch-only model extended to roll, yaw and the
    out-of-plane libration of the line S1-S2).

    ## Description

    The spatial model of :mod:`twinsat_gym.spatial` (``docs/equations.md``, "Beyond the paper:
    three axes"): nine coordinates, each satellite's pitch alpha_i, roll_i and yaw_i relative to
    the orbital frame, the line S1-S2's in-plane angle beta, out-of-plane angle gamma and length
    l, and four tethers from body-fixed attachment points d_ij (the paper's geometry, on the roll
    axes, by default) to the other satellite's mass centre. Time is the orbit angle theta (rad);
    one step is 2 pi / ``steps_per_orbit`` of it, integrated by compiled RK4
    (:func:`twinsat_gym.spatial.rk4.rk4_ramp`) with substeps that resolve the fastest linear mode.
    The zero action keeps the nominal geometry, so a zero-action episode *is* the passive system.

    ## Action Space

    ``Box(-1, 1, (m,), float32)``, tethers in the order 11, 12, 21, 22. Finite values outside
    [-1, 1] are clipped; NaN/inf or a wrong shape raise ``ValueError``.

    | action_mode     | m | commanded value                                                  |
    |-----------------|---|------------------------------------------------------------------|
    | "length"        | 4 | l_ij0 = nominal l_ij0 (1 + length_range a_k)                      |
    | "offset"        | 4 | attachment point d_ij moved by offset_range a_k along one body axis |
    | "length+offset" | 8 | the 4 lengths, then the 4 offsets                                 |

    ``offset_axis`` names the body axis of the offset commands (body axes: x the pitch axis, along
    the orbit normal at rest; y the yaw axis, the local vertical; z the roll axis, along track):
    ``"roll"`` (default, the paper's offsets a_ij, which grow for a_k > 0, as in TwinSat-v0),
    ``"yaw"`` (radial, toward the other satellite for a_k > 0) or ``"pitch"`` (cross-track, along
    +x). Commands on the roll or yaw axis are symmetric about the orbit plane, so they act on the
    pitch motion only, never at first order on roll, yaw or gamma; cross-track (``"pitch"``)
    offsets give the out-of-plane authority. Each actuator crosses its full range (2 x range) in
    ``slew_orbits`` orbits at most; :attr:`action_scale` holds the signed physical deviation per
    unit action (L_ref).

    ## Observation Space

    ``Box(float32, (18 + m,))``, entries quantity / scale (:func:`~.config3d.observation_layout3d`):

    | index  | quantity                                                                  | scale |
    |--------|---------------------------------------------------------------------------|-------|
    | 0-2    | alpha1, alpha2, beta minus their equilibrium values, rad                   | 0.05  |
    | 3      | (l - l_e)/l_e                                                              | 1e-3  |
    | 4-8    | roll1, yaw1, roll2, yaw2, gamma minus their equilibrium values, rad        | 0.05  |
    | 9-11   | alpha1', alpha2', beta', rad per rad of orbit                              | 0.1   |
    | 12     | l'/l_e per rad of orbit                                                    | 5e-2  |
    | 13-17  | roll1', yaw1', roll2', yaw2', gamma', rad per rad of orbit                 | 0.1   |
    | 18...  | actuator deviation from nominal / its range, in [-1, 1]                    | 1     |

    Entries 0-17 are unbounded.

    ## Rewards

    The form of TwinSat-v0's, with its angle term split into pitch and roll/yaw::

        r = w_survival - cost                  on a step that does not terminate
        r = -cost - w_termination_penalty      on the terminating step
        cost = (w_pitch P + w_roll_yaw O + w_effort E + w_slew S) / (w_pitch + w_roll_yaw + w_effort + w_slew)
        P = mean over (alpha1, alpha2, beta) of 1 - exp(-(x / x0)^2),  x0 = angle_scale_deg
        O = the same mean over (roll1, yaw1, roll2, yaw2, gamma)
        E = mean_k a_k^2 (clipped action),  S = mean_k (actuator move this step / its slew limit)^2

    Defaults: survival 1.0, pitch 0.4, roll_yaw 0.4, effort 0.1, slew 0.1, termination_penalty
    0.0, angle_scale_deg 3.0 (``reward_weights`` overrides any of them). ``info["reward_info"]``
    holds P, O, E, S (keys ``pitch``, ``roll_yaw``, ``effort``, ``slew``) and ``cost``.

    ## Starting State

    The equilibrium (:func:`twinsat_gym.spatial.equilibrium`) with a random kick in every axis from
    ``self.np_random``: alpha1', alpha2', beta' ~ U(-``rate_range``, ``rate_range``) (TwinSat-v0's
    draws, in its order), then roll1', yaw1', roll2', yaw2', gamma' ~
    U(-``out_of_plane_rate_range``, ``out_of_plane_rate_range``); l' = 0. ``reset(options=...)``
    accepts ``rates0`` (the 9 rates) and ``angles0`` (8 angles alpha1, alpha2, beta, roll1, yaw1,
    roll2, yaw2, gamma, rad, added to the equilibrium); the draws happen whatever the options.

    ## Episode End

    Termination (``info["termination_reason"]``): ``"tumbling"`` (any of the eight attitude
    angles beyond ``angle_limit_deg``), ``"tether_break"`` (a strain above ``max_strain``),
    ``"collision"`` (l <= ``min_separation``) or ``"nonfinite"`` (the integration produced NaN/inf,
    e.g. at the coordinates' singularity; the step is undone and the last finite state returned).
    Truncation exactly when theta reaches 2 pi ``max_orbits``. Stepping an ended episode raises
    ``RuntimeError``.

    ## Version History

    * v0: initial version (circular orbits).

    Parameters
    ----------
    params : SpatialParams, SystemParams or dict, optional
        The system (default the paper's nominal class-1 system with the default inertias and
        attachments of :class:`~twinsat_gym.spatial.SpatialParams`); circular orbit.
    **kwargs
        The other keyword arguments of :data:`~.config3d.ENV3D_SCHEMA`, below.

    Other Parameters
    ----------------
    action_mode : str
        ``"length"``, ``"offset"`` or ``"length+offset"`` (see Action Space).
    offset_axis : str
        ``"roll"``, ``"yaw"`` or ``"pitch"``: the body axis of the offset commands.
    steps_per_orbit : int
        Control steps per orbit (1/orbit), in [4, 100000].
    max_orbits : float
        Episode length, orbits (a whole number of steps).
    rate_range : float
        Initial pitch-plane rates drawn from U(-r, r), rad/rad, in [0, 10].
    out_of_plane_rate_range : float
        Initial roll, yaw and gamma rates drawn from U(-r, r), rad/rad, in [0, 10].
    length_range : float
        Range of a length command, a fraction of the nominal l_ij0, in (0, 0.5).
    offset_range : float
        Range of an offset command, L_ref, in (0, 1].
    slew_orbits : float
        Orbits an actuator needs to cross its full range, in (0, 100].
    reward_weights : dict, optional
        Overrides of the reward weights (see Rewards).
    angle_limit_deg : float
        Tumbling limit on every attitude angle, deg, in (0, 85].
    max_strain : float
        Tether breaking strain (dimensionless), in (0, 10].
    min_separation : float
        Collision distance l, L_ref, in [0, l_e).
    omega_h : float
        RK4 accuracy omega_max h (dimensionless), in (0, 2.8).
    render_mode : str, optional
        ``None`` or ``"rgb_array"`` (a (360, 720, 3) uint8 frame: the orbit plane and the
        cross-track plane side by side).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(self, params: SpatialParams | dict | None = None, **kwargs):
        self._config: Env3DConfig = make_config3d(params=params, render_modes=self.metadata["render_modes"], **kwargs)
        c = self._config
        self.render_mode = c.render_mode
        self.action_mode = c.action_mode
        self.action_dim = c.action_dim
        self.dt = c.dt
        self.max_steps = c.max_steps
        self.action_space = spaces.Box(-1.0, 1.0, (self.action_dim,), np.float32)
        self.observation_space = observation_space3d(self.action_mode)
        self.obs_scale = c.obs_scale()
        self.engine = Engine3D(c, 1, single=True)
        self._done = False

    __init__.__signature__ = schema_signature3d()

    @property
    def config(self) -> Env3DConfig:
        """The validated arguments."""
        return self._config

    @property
    def params(self) -> SpatialParams:
        """The system."""
        return self._config.params

    @property
    def l_e(self) -> float:
        """Equilibrium separation l_e, L_ref."""
        return self.engine.setup.l_e

    @property
    def q_eq(self) -> np.ndarray:
        """(9,) equilibrium coordinates (rad; l in L_ref)."""
        return self.engine.setup.q_eq.copy()

    @property
    def nsub(self) -> int:
        """RK4 substeps per control step."""
        return int(self.engine.setup.nsub)

    @property
    def theta(self) -> float:
        """Orbit angle now, rad."""
        return float(self.engine.theta()[0])

    @property
    def state(self) -> np.ndarray:
        """(18,) copy of the state: the coordinates then their rates (rad, L_ref, per rad of theta)."""
        return self.engine.systems["y"][0].copy()

    @property
    def action_scale(self) -> np.ndarray:
        """(m,) signed physical deviation of each actuated quantity per unit action, L_ref."""
        return self.engine.setup.scale.copy()

    @property
    def parameter_index(self) -> np.ndarray:
        """(m,) the entries of the spatial parameter vector (:meth:`SpatialParams.as_array
        <twinsat_gym.spatial.SpatialParams.as_array>`) the actions drive."""
        return self._config.action_index.copy()

    def obs_to_state(self, obs):
        """Invert the observation scaling.

        Parameters
        ----------
        obs : numpy.ndarray, shape (..., 18 + m)
            Observations of this env.

        Returns
        -------
        state : numpy.ndarray, shape (..., 18), float64
            The coordinates (rad, L_ref) then their rates (per rad of theta).
        fractions : numpy.ndarray, shape (..., m)
            Actuator deviations from nominal as fractions of their ranges.
        """
        return obs_to_state3d(obs, self.obs_scale, self.engine.setup.q_eq, self.action_dim)

    def _observe(self) -> np.ndarray:
        obs = self.engine.new_obs()
        self.engine.observe(_ROW0, obs)
        return obs[0]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode (see Starting State).

        Parameters
        ----------
        seed : int, optional
            Seeds ``self.np_random`` (None: continue its stream).
        options : dict, optional
            ``rates0`` and ``angles0`` (see Starting State).

        Returns
        -------
        obs : numpy.ndarray, shape (18 + m,), float32
            The first observation.
        info : dict
            ``theta`` (0.0), ``state`` (18,), ``substeps``.
        """
        super().reset(seed=seed)
        rates0, angles0 = parse_reset_options3d(options)
        e = self.engine
        e.rngs[0] = self.np_random
        obs = e.new_obs()
        e.reset_rows(_ROW0, rates0, angles0, np.empty(1, dtype=STEP3D), obs)
        self._done = False
        return obs[0], {"theta": 0.0, "state": self.state, "substeps": self.nsub}

    def step(self, action):
        """Advance one control step (``dt`` = 2 pi / steps_per_orbit rad of theta).

        Parameters
        ----------
        action : array_like, shape (m,)
            Normalized commands (see Action Space).

        Returns
        -------
        obs : numpy.ndarray, float32
            The observation at the step's end.
        reward : float
            See Rewards.
        terminated, truncated : bool
            See Episode End.
        info : dict
            ``theta``, ``state``, ``strain``, ``tension``, ``slack``, ``actuator``, ``jacobi``,
            ``reward_info`` and, when terminated, ``termination_reason``.
        """
        if self._done:
            raise RuntimeError("step() called on an ended episode (terminated or truncated); call reset() first")
        e = self.engine
        record = np.empty(1, dtype=STEP3D)
        obs = e.new_obs()
        e.step(action, record, obs)
        f = record[0]
        terminated, truncated = bool(f["terminated"]), bool(f["truncated"])
        self._done = terminated or truncated
        return obs[0], float(f["reward"]), terminated, truncated, _row(e.info(record))

    def render(self):
        """``rgb_array``: a (360, 720, 3) uint8 frame (:func:`~.rendering3d.render_frame3d`)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; make the env with render_mode='rgb_array'")
            return None
        return self.engine.render_frame(0)


def obs_to_state3d(obs, obs_scale, q_eq, m):
    """Invert the observation scaling of ``TwinSat3D-v0``.

    Parameters
    ----------
    obs : (..., 18 + m) array
        Observations.
    obs_scale : (18 + m,) float
        The scales.
    q_eq : (9,) float
        Equilibrium coordinates (rad, L_ref).
    m : int
        Number of actions.

    Returns
    -------
    state : (..., 18) float64
        Absolute state (rad, L_ref, per rad of theta).
    fractions : (..., m) float64
        Actuator deviations as fractions of their ranges.
    """
    try:
        o = np.asarray(obs, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"obs must be an array of observations, got {obs!r}") from None
    if o.ndim < 1 or o.shape[-1] != 18 + m:
        raise ValueError(f"obs must have last dimension {18 + m}, got shape {o.shape}")
    state = o[..., :18] * obs_scale[:18]
    l_e = q_eq[3]
    state[..., 3] *= l_e  # (l - l_e)/l_e and l'/l_e
    state[..., 12] *= l_e
    state[..., :9] += q_eq
    return state, o[..., 18:18 + m].copy()

