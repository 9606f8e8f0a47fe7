"""``TwinSat-v0``: the tethered twin-satellite pitch dynamics as a Gymnasium environment."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..params import SystemParams
from ..validation import check_vector
from . import step_kernels as kern
from .core import (
    DEFAULT_LENGTH_RANGE,
    DEFAULT_MIN_SEPARATION,
    DEFAULT_OFFSET_RANGE,
    GEOMETRY_NAMES,
    MAX_INITIAL_RATE,
    TERMINATION_REASONS,
    EnvConfig,
    EpisodeSetup,
    episode_setup,
    initial_state,
    make_config,
    obs_to_state,
    observation_layout,
    observation_space,
    parse_reset_options,
    start_episode,
)
from .rendering import FRAME_SIZE, HumanWindow, render_frame

__all__ = ["TwinSatEnv", "observation_layout"]


class TwinSatEnv(gym.Env):
    r"""Pitch attitude of two satellites joined by four very short elastic tethers, on a circular orbit.

    ## Description

    The passive system of Kumar & Kumar, *Auto-attitude stabilization of a twin-satellite system
    through very short tethers* (J. Spacecraft and Rockets): two rigid satellites whose pitch
    angles alpha1, alpha2 and whose separation line (swing beta, length l) move under the gravity
    gradient and the tensions of four tethers, each running from an offset point on one satellite's
    roll axis to the other's mass centre. The full nonlinear model (``EQUATIONS.md``) is integrated
    by compiled classical RK4 (the vectorized tile kernels of
    :mod:`twinsat_gym.dynamics.integrators`, through :func:`twinsat_gym.envs.step_kernels.step_rows`,
    or ``step_rows_orbit`` on an elliptic orbit) with ``nsub`` substeps per control step, chosen from
    the fastest linear mode (the tether-stretch mode) so that omega_max h <= ``omega_h``. Time is the
    orbit angle theta (rad).

    Optionally the agent modulates the unstretched tether lengths l_ij0 and/or the offsets a_ij
    (the feedback schemes the paper contrasts with passive stabilization). Each actuator tracks its
    command under a slew-rate limit, and the ramp is integrated inside the step. The zero action
    keeps the nominal geometry, so a zero-action episode *is* the passive system and equals
    :func:`twinsat_gym.simulate` for the same parameters and initial state.

    ## Action Space

    ``Box(-1, 1, (m,), float32)``: the commanded deviation of each actuated quantity as a fraction
    of its range, tethers in the order 11, 12, 21, 22. Finite values outside [-1, 1] are clipped;
    NaN/inf or a wrong shape raise ``ValueError``.

    | action_mode     | m | entries                   | commanded value                                     |
    |-----------------|---|---------------------------|-----------------------------------------------------|
    | "length"        | 4 | l110, l120, l210, l220    | l_ij0 = nominal l_ij0 * (1 + length_range * a_k)     |
    | "offset"        | 4 | a11, a12, a21, a22        | a_ij = nominal a_ij + offset_range * a_k             |
    | "length+offset" | 8 | the 4 lengths, 4 offsets  | both of the above                                    |

    An offset slides the attachment point along the roll axis; the model holds for signed offsets,
    so a commanded offset may cross zero (e.g. ``small-offset``: a_hat = 0.02 with the default range
    0.05 spans [-0.03, 0.07]). Slew limit: each actuator moves at most its full range (2 x range)
    in ``slew_orbits`` orbits, i.e. at ``2 range / (2 pi slew_orbits)`` per rad of theta
    (``action_scale`` holds the range per unit action).

    ## Observation Space

    ``Box(float32, (8 + m,))``, on an elliptic orbit ``(8 + m + 2,)``; entries are quantity / scale
    (see :func:`observation_layout` and :meth:`obs_to_state`, which inverts it):

    | index | name        | quantity                                   | scale  |
    |-------|-------------|--------------------------------------------|--------|
    | 0     | alpha1      | pitch angle of satellite 1, rad            | 0.05   |
    | 1     | alpha2      | pitch angle of satellite 2, rad            | 0.05   |
    | 2     | beta        | swing of S1-S2 from the local vertical, rad| 0.05   |
    | 3     | dl_rel      | (l - l_e)/l_e                              | 1e-3   |
    | 4     | dalpha1     | alpha1', rad per rad of orbit              | 0.1    |
    | 5     | dalpha2     | alpha2'                                    | 0.1    |
    | 6     | dbeta       | beta'                                      | 0.1    |
    | 7     | dl_rate_rel | l'/l_e per rad of orbit                    | 5e-2   |
    | 8...  | <x>_frac    | actuator deviation from nominal / its range, in [-1, 1] | 1 |
    | 8+m, 9+m | cos_nu, sin_nu | orbit phase (only when ``params.eccentricity > 0``) | 1 |

    On an elliptic orbit (``eccentricity > 0`` in ``params``; beyond the paper) the system is
    time-varying: theta is the true anomaly nu from perigee (each episode starts at perigee, nu =
    k dt after k steps), rates are d/dnu, and the observation ends with the orbit phase.

    The scales make passive motion from initial rates up to 0.05 order one (amplitudes reach
    ~0.05 rad, rates ~0.15, |l - l_e|/l_e ~ 3e-4, |l'|/l_e ~ 0.016 in the nominal and short-tether
    cases); entries 0-7 are unbounded (bounds +-float32 max: any finite value; a tumbling system leaves order
    one before it terminates).

    ## Rewards

    A survival reward minus a bounded cost, the convention of Gymnasium's MuJoCo tasks; the reward
    depends only on the step's start, action and end (it is Markovian: nothing depends on the
    elapsed time, which the agent does not observe)::

        r = w_survival - cost                        on a step that does not terminate
        r = -cost - w_termination_penalty            on the terminating step (then the episode ends)
        cost = (w_angle A + w_effort E + w_slew S) / (w_angle + w_effort + w_slew),  in [0, 1]
        A = mean over (alpha1, alpha2, beta) of 1 - exp(-(x / x0)^2),  x0 = angle_scale_deg
        E = mean_k a_k^2 (clipped action),  S = mean_k (actuator move this step / its slew limit)^2

    Why: with ``w_survival`` >= 1 every surviving step is worth at least 0 and at most
    ``w_survival``, so living longer always pays and the return of a step is O(1) (an episode's
    return is at most ``w_survival * max_steps``; the value at gamma = 0.99 at most 100
    ``w_survival``), which value learning copes with. The saturating angle term is quadratic near
    zero (an LQR-like cost that rewards fine pointing) but bounded; the effort and slew terms keep
    the actuators quiet when nothing needs doing. Termination simply ends the episode; a one-off
    ``termination_penalty`` (default 0) is available. Every agent, the passive one included, is
    scored on this same reward. Defaults: survival 1.0, angle 0.8, effort 0.1, slew 0.1,
    termination_penalty 0.0, angle_scale_deg 3.0 (``reward_weights`` overrides any of them; the
    allowed ranges are in :data:`twinsat_gym.envs.core.REWARD_WEIGHT_RANGES`). ``info["cost_terms"]``
    holds (A, E, S). The passive nominal system at the default rate range costs ~0.1-0.3 per step.

    ## Starting State

    Angles at the exact equilibrium (zero for the symmetric geometry), l = l_e, l' = 0, and
    alpha1', alpha2', beta' drawn uniformly in +-``rate_range`` from ``self.np_random`` (the
    paper's Fig. 6 range by default). Domain-randomized scenarios first draw the episode's
    parameters (sorted fields, one draw each), then the rates. ``reset(options=...)`` accepts
    ``rates0`` (alpha1', alpha2', beta', l'; each |x| <= 10), ``angles0`` (alpha1, alpha2, beta in rad
    added to the equilibrium; must be inside the angle limit) and ``params`` (``SystemParams`` or dict,
    this episode only). The draws happen whatever the options, so the random stream of later
    episodes does not depend on them.

    ## Episode End

    Termination (``info["termination_reason"]``): ``"tumbling"`` (|alpha1|, |alpha2| or |beta| >
    ``angle_limit_deg``), ``"tether_break"`` (a strain > ``max_strain``), ``"collision"`` (l <=
    ``min_separation``), ``"nonfinite"`` (the integration produced NaN/inf, which must never
    happen in practice; the step is then undone and the last finite state returned).
    Truncation exactly when theta reaches ``2 pi max_orbits`` (step ``max_orbits * steps_per_orbit``),
    unless the same step terminates. Stepping an ended episode raises ``RuntimeError``.

    ## Arguments

    * ``params``: ``SystemParams`` or dict of its fields (default: the paper's nominal class-1 system
      C = 1e4, f = g = 1, Ir = 1, lt0 = 5, a_hat = 0.1). Exclusive with ``scenario``.
    * ``scenario``: a name of :data:`twinsat_gym.envs.scenarios.SCENARIOS` (``nominal``,
      ``short-tether``, ``soft-tether``, ``small-offset``, ``class2``, ``shuttle`` and each with
      ``-dr``), a ``Scenario`` or a scenario YAML path. Its ``env_kwargs`` apply to arguments left
      at their defaults.
    * ``action_mode``: ``"length"`` (default), ``"offset"``, ``"length+offset"``.
    * ``steps_per_orbit``: control steps per orbit, integer in [4, 100000] (default 100; dt = 2 pi / it).
    * ``max_orbits``: episode length in orbits, (0, 1e4], a whole number of steps (default 5).
    * ``rate_range``: initial rates U(+-rate_range), [0, 10] (default 0.05).
    * ``length_range``: length deviation as a fraction of nominal, (0, 0.5) (default 3e-3: 0.3 % of each
      tether's length, sized to the control authority -- the tethers' equilibrium stretch is only
      ~7e-5 to 3e-3 of their length, and the discrete LQR's largest command on the unstable
      length-mode scenarios is 64-99 % of this box; wider ranges stay available).
    * ``offset_range``: offset deviation, dimensionless like a_hat, (0, 1] (default 0.05; the LQR's
      largest offset command on small-offset is ~1.2 of it).
    * ``slew_orbits``: orbits to cross an actuator's full range, (0, 100] (default 0.02 = 1/50 orbit).
    * ``reward_weights``: dict, keys survival, angle, effort, slew, termination_penalty (>= 0) and
      angle_scale_deg (> 0); see Rewards.
    * ``angle_limit_deg``: tumbling limit, (0, 180] (default 45).
    * ``max_strain``: breaking strain, (0, 10] (default 0.03).
    * ``min_separation``: collision distance in L_ref, [0, l_e) (default 0.5).
    * ``omega_h``: substep accuracy omega_max h, (0, 2.8) (default 0.5; RK4 phase error ~3e-4 rad per
      substep on the stretch mode, far less on the pitch modes).
    * ``render_mode``: ``None``, ``"rgb_array"`` (480 x 480 x 3 uint8, no display needed) or
      ``"human"`` (a matplotlib window; needs an interactive backend).

    ## Version History

    * v0 (unreleased; changed in place): the reward is a survival reward minus a bounded cost (it was
      a cost in [-1, 0] plus a penalty of one per remaining step on termination, which depended on
      the unobserved elapsed time and was ~450 step costs large); the ``reward_weights`` key
      ``termination`` became the one-off ``termination_penalty`` and ``survival`` was added; the
      default ``length_range`` is 3e-3 (was 0.1, ~500 times the tethers' equilibrium stretch, so
      that useful commands were ~1 % of the action box).
    * v0 (unreleased; changed in place): ``params`` may set ``eccentricity`` (elliptic orbits; the
      scenario ``eccentric`` has e = 0.04); the observation then ends with (cos nu, sin nu), and
      ``info["jacobi"]`` is the energy function of the elliptic model (the Jacobi integral at e = 0).
    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 25}

    def __init__(self, params: SystemParams | dict | None = None, scenario=None, action_mode: str = "length",
                 steps_per_orbit: int = 100, max_orbits: float = 5, rate_range: float = 0.05,
                 length_range: float = DEFAULT_LENGTH_RANGE, offset_range: float = DEFAULT_OFFSET_RANGE,
                 slew_orbits: float = 0.02,
                 reward_weights: dict | None = None, angle_limit_deg: float = 45.0, max_strain: float = 0.03,
                 min_separation: float = DEFAULT_MIN_SEPARATION, omega_h: float = 0.5,
                 render_mode: str | None = None):
        self._config: EnvConfig = make_config(
            params=params, scenario=scenario, action_mode=action_mode, steps_per_orbit=steps_per_orbit,
            max_orbits=max_orbits, rate_range=rate_range, length_range=length_range, offset_range=offset_range,
            slew_orbits=slew_orbits, reward_weights=reward_weights, angle_limit_deg=angle_limit_deg,
            max_strain=max_strain, min_separation=min_separation, omega_h=omega_h, render_mode=render_mode,
            render_modes=self.metadata["render_modes"])
        c = self._config
        self.render_mode = c.render_mode
        self.action_mode = c.action_mode
        self.action_dim = c.action_dim
        self.dt = c.dt
        self.max_steps = c.max_steps
        self.action_space = spaces.Box(-1.0, 1.0, (self.action_dim,), np.float32)
        self.observation_space = observation_space(self.action_mode, c.phase)
        self.obs_scale = c.obs_scale()
        self._idx = c.action_index
        self._stop = c.stop_array()
        self._spec = c.step_spec()
        self._nominal_setup = episode_setup(c.params, c, "params")
        self._setup: EpisodeSetup = self._nominal_setup
        self._alloc_rows()
        self._install(self._nominal_setup, initial_state(self._nominal_setup, np.zeros(3), None, None))
        self._started = False
        self._done = False
        self._window = None

    # ------------------------------------------------------------------ properties of the contract
    @property
    def nominal_params(self) -> SystemParams:
        """The parameters the environment was made with (the centre of any randomization)."""
        return self._config.params

    @property
    def params(self) -> SystemParams:
        """The current episode's parameters."""
        return self._setup.params

    @property
    def config(self) -> EnvConfig:
        """The validated arguments."""
        return self._config

    @property
    def l_e(self) -> float:
        """Equilibrium separation l_e of the current episode (units of L_ref)."""
        return self._setup.l_e

    @property
    def nsub(self) -> int:
        """RK4 substeps per control step of the current episode."""
        return self._nsub

    @property
    def integrator(self) -> str:
        """The integration path of every step: ``"rk4"`` (classical RK4 with :attr:`nsub` substeps
        resolving the fastest mode; the stiff ETDRK4 path of ``simulate`` needs a fixed geometry
        and taut tethers, which an actuated episode does not guarantee). Also in the reset info."""
        return "rk4"

    @property
    def theta(self) -> float:
        """Orbit angle now, rad."""
        return 2.0 * math.pi * self._k / self._config.steps_per_orbit

    @property
    def state(self) -> np.ndarray:
        """Copy of the state ``[alpha1, alpha2, beta, l, alpha1', alpha2', beta', l']`` (float64)."""
        return self._y.copy()

    @property
    def actuator(self) -> dict:
        """Physical actuator geometry now: ``{"offsets": (2, 2) a_ij, "lengths": (2, 2) l_ij0}``."""
        return {"offsets": self._g[:4].reshape(2, 2).copy(), "lengths": self._g[4:].reshape(2, 2).copy()}

    @property
    def action_scale(self) -> np.ndarray:
        """(m,) physical deviation per unit action (l_ij0 * length_range or offset_range)."""
        return self._scale.copy()

    @property
    def nominal_action_scale(self) -> np.ndarray:
        """(m,) physical deviation per unit action of the nominal parameters (a randomized
        episode's :attr:`action_scale` follows its own tether lengths)."""
        return self._nominal_setup.scale.copy()

    @property
    def geometry_names(self) -> tuple:
        """Names of the actuated geometry entries, in action order."""
        return tuple(GEOMETRY_NAMES[j] for j in self._idx)

    def obs_to_state(self, obs):
        """Invert the observation scaling: ``(state (..., 8) float64 absolute, actuator_fraction (..., m))``.
        Uses the current episode's l_e."""
        return obs_to_state(obs, self.obs_scale, self._setup.l_e, self.action_dim)

    def kick(self, d_rates) -> np.ndarray:
        """An impulsive disturbance torque now: add ``d_rates`` = (d alpha1', d alpha2', d beta') (rad
        per rad of theta; each at most :data:`~.core.MAX_INITIAL_RATE` in size) to the state's rates
        and return the new observation. Used by :class:`twinsat_gym.wrappers.DisturbanceTorque`."""
        d = check_vector("d_rates", d_rates, 3, bound=MAX_INITIAL_RATE)
        self._sys["y"][0, 4:7] += d
        return self._observe()

    # ------------------------------------------------------------------ internals
    def _alloc_rows(self):
        """The system as one row of the batched kernels' :data:`~.step_kernels.SYSTEM` array."""
        self._sys = np.zeros(1, dtype=kern.SYSTEM)

    def _install(self, setup: EpisodeSetup, y0: np.ndarray):
        self._setup = setup
        self._elliptic = setup.params.eccentricity > 0.0  # selects the step kernel (one per orbit kind)
        kern.install_rows(np.zeros(1, dtype=np.int64), y0[None, :], setup.kernel, self._sys)

    # 1-D views of the row (properties, not attributes: a copied or unpickled env must not hold
    # views of arrays it no longer owns)
    @property
    def _y(self) -> np.ndarray:
        return self._sys["y"][0]

    @property
    def _p(self) -> np.ndarray:
        return self._sys["p"][0]

    @property
    def _g(self) -> np.ndarray:
        return self._sys["g"][0]

    @property
    def _scale(self) -> np.ndarray:
        return self._sys["scale"][0, :self.action_dim]

    @property
    def _nsub(self) -> int:
        return int(self._sys["nsub"][0])

    @property
    def _k(self) -> int:
        return self._sys["k"].item(0)

    def _setup_for(self, params: SystemParams, name: str) -> EpisodeSetup:
        if params == self._config.params:
            return self._nominal_setup
        if params == self._setup.params:
            return self._setup
        return episode_setup(params, self._config, name)

    def _observe(self) -> np.ndarray:
        obs = np.empty((1,) + self.observation_space.shape, dtype=np.float32)
        kern.observe_rows(np.zeros(1, dtype=np.int64), self._sys, self._spec, obs)
        return obs[0]

    # ------------------------------------------------------------------ Gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode (see Starting State). Returns ``(obs, info)`` with info ``theta``, ``state``,
        ``integrator`` and ``substeps`` (RK4 substeps per control step for this episode)."""
        super().reset(seed=seed)
        rates0, angles0, params_opt = parse_reset_options(options)
        setup, y0 = start_episode(self.np_random, self._config, self._setup_for, rates0, angles0, params_opt,
                                  self._stop)
        self._install(setup, y0)
        self._started = True
        self._done = False
        if self.render_mode == "human":
            self.render()
        return self._observe(), {"theta": 0.0, "state": y0.copy(), "integrator": self.integrator,
                                 "substeps": self._nsub}

    def step(self, action):
        """Advance one control step (``dt`` = 2 pi / steps_per_orbit rad of theta)."""
        if self._done:
            raise RuntimeError("step() called on an ended episode (terminated or truncated); call reset() first")
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action must be {self.action_dim} real numbers, got {action!r}") from None
        if a.shape != (self.action_dim,):
            raise ValueError(f"action must have shape ({self.action_dim},), got shape {a.shape}")
        rec = np.empty(1, dtype=kern.STEP)
        obs = np.empty((1,) + self.observation_space.shape, dtype=np.float32)
        step = kern.step_function(self._elliptic)
        if step(np.ascontiguousarray(a[None, :]), self._sys, self._spec, rec, obs) < 0:
            raise ValueError(f"action={action!r} holds NaN or inf; allowed are finite values (clipped to [-1, 1])")
        # the record's fields by name (STEP's order), as Python scalars and arrays of their own
        reward, terminated, truncated, st, state, strain, tension, act, jacobi, cost_terms = rec.item(0)
        strain = strain.reshape(2, 2)
        info = {"theta": 2.0 * math.pi * self._k / self._config.steps_per_orbit, "state": state,
                "strain": strain, "tension": tension.reshape(2, 2), "slack": strain <= 0.0,
                "actuator": {"offsets": act[:4].reshape(2, 2), "lengths": act[4:].reshape(2, 2)},
                "jacobi": jacobi, "cost_terms": cost_terms}
        obs = obs[0]
        if terminated:
            info["termination_reason"] = TERMINATION_REASONS[st]
        self._done = terminated or truncated
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, info

    def render(self):
        """``rgb_array``: a (480, 480, 3) uint8 frame (see :mod:`.rendering`); ``human``: show it."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; make the env with render_mode='rgb_array' "
                            "or 'human'")
            return None
        frame = self.render_frame()
        if self.render_mode == "human":
            if self._window is None:
                self._window = HumanWindow(self.metadata["render_fps"])
            self._window.show(frame)
            return None
        return frame

    def render_frame(self, angle_gain: float = 1.0) -> np.ndarray:
        """The current frame as an RGB array (480, 480, 3), whatever the render mode;
        ``angle_gain`` magnifies the drawn angles (> 0)."""
        if not (math.isfinite(angle_gain) and angle_gain > 0):
            raise ValueError(f"angle_gain={angle_gain!r} is outside the allowed range (0, inf)")
        from ..dynamics.kernel import tether_geometry

        pw = self._p.copy()
        pw[5:13] = self._g
        lij, eps, lam = np.empty(4), np.empty(4), np.empty(4)
        tether_geometry(self._y, pw, lij, eps, lam)
        yq = np.zeros(8)
        yq[:4] = self._setup.q_eq
        lam_eq = np.empty(4)
        tether_geometry(yq, self._p, np.empty(4), np.empty(4), lam_eq)
        tref = 2.0 * float(np.mean(lam_eq))  # red = twice the mean equilibrium tension
        return render_frame(self._y, self._g, lam, eps, self.theta, tref, angle_gain=angle_gain, size=FRAME_SIZE,
                            title=f"TwinSat-v0 {self._config.scenario.name if self._config.scenario else ''}")

    def close(self):
        if self._window is not None:
            self._window.close()
            self._window = None

    def __getstate__(self):
        d = self.__dict__.copy()
        d["_window"] = None  # a matplotlib window is not picklable
        return d

