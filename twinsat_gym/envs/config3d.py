"""Configuration, validation, observation layout, episode setup and the row engine of the
three-axis environment ``TwinSat3D-v0`` (:class:`Engine3D`, which both
:mod:`.twinsat3d_env` and :mod:`.vector3d_env` wrap).

The keyword interface is :data:`ENV3D_SCHEMA` (the planar environment's :class:`~.config.EnvArg`
entries); :func:`make_config3d` validates it. Nothing here integrates: the compiled step is
:mod:`.step3d`.
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding

from ..dynamics import rk4_substeps
from ..dynamics.integrators import COLLISION, NONFINITE, OK, TETHER_BREAK, TUMBLING
from ..spatial.model import COORDINATES, NQ, NSTATE, equilibrium, jacobian
from ..spatial.params import P_D, P_L0, SpatialParams, as_spatial
from ..validation import check_real, check_vector
from .config import (
    DEFAULT_LENGTH_RANGE,
    DEFAULT_MIN_SEPARATION,
    DEFAULT_OFFSET_RANGE,
    MAX_INITIAL_RATE,
    OBS_ANGLE_SCALE,
    OBS_LENGTH_RATE_SCALE,
    OBS_LENGTH_SCALE,
    OBS_RATE_SCALE,
    EnvArg,
)
from .engine import refuse_nonfinite_action
from .registration import ENV3D_ID
from .step3d import SPEC3D, SYSTEM3D, check_state3d, observe_rows3d, start_rows3d, step_rows3d, step_rows3d_parallel

ACTION_MODES3D = ("length", "offset", "length+offset")
#: the body axis an offset command moves the attachment points along: its index in the body frame
#: (x pitch axis = orbit normal, y yaw axis = local vertical, z roll axis = along track)
OFFSET_AXES = {"pitch": 0, "yaw": 1, "roll": 2}
#: sign of a positive offset command per attachment point (order 11, 12, 21, 22) and axis: on the roll
#: axis the offset a_ij grows (as in TwinSat-v0: d_1j,z = sigma_j a_1j, d_2j,z = -sigma_j a_2j with
#: sigma = (-1, +1)); on the yaw axis the point moves toward the other satellite; on the pitch axis
#: along +x of its satellite
OFFSET_SIGNS = {"roll": (-1.0, 1.0, 1.0, -1.0), "yaw": (1.0, 1.0, -1.0, -1.0), "pitch": (1.0, 1.0, 1.0, 1.0)}
TETHERS = ("11", "12", "21", "22")
#: status code -> ``info["termination_reason"]``
TERMINATION_REASONS3D = {TUMBLING: "tumbling", TETHER_BREAK: "tether_break", COLLISION: "collision",
                         NONFINITE: "nonfinite"}
#: reward defaults (the planar env's form, its angle weight split between pitch and roll/yaw)
DEFAULT_REWARD_WEIGHTS3D = {"survival": 1.0, "pitch": 0.4, "roll_yaw": 0.4, "effort": 0.1, "slew": 0.1,
                            "termination_penalty": 0.0, "angle_scale_deg": 3.0}
#: allowed range of each reward weight: (low, high, low_open)
REWARD_WEIGHT_RANGES3D = {"survival": (0.0, 100.0, False), "pitch": (0.0, 100.0, False),
                          "roll_yaw": (0.0, 100.0, False), "effort": (0.0, 100.0, False),
                          "slew": (0.0, 100.0, False), "termination_penalty": (0.0, 1e4, False),
                          "angle_scale_deg": (0.0, 180.0, True)}
#: the largest angle limit: roll_i and gamma are singular at 90 deg
MAX_ANGLE_LIMIT_DEG = 85.0
#: rows from which the vector env's step runs over numba's threads
PARALLEL_MIN_ROWS3D = 16

#: the arguments of TwinSat3DEnv and TwinSat3DVectorEnv, in their order
ENV3D_SCHEMA: tuple[EnvArg, ...] = (
    EnvArg("params", None, None, "dimensionless", "system",
           allowed="`SpatialParams`, `SystemParams` or dict of its fields", shown_default="nominal class 1"),
    EnvArg("action_mode", "length", "choice", "", "what the action drives", choices=ACTION_MODES3D),
    EnvArg("offset_axis", "roll", "choice", "", "body axis along which an offset command moves the attachment points",
           choices=tuple(OFFSET_AXES)),
    EnvArg("steps_per_orbit", 100, "int", "1/orbit", "control steps per orbit", lo=4, hi=100_000),
    EnvArg("max_orbits", 5, "real", "orbits", "episode length", lo=0.0, hi=1e4, note="whole number of steps"),
    EnvArg("rate_range", 0.05, "real", "rad/rad", "initial alpha1', alpha2', beta' ~ U(-r, r)",
           lo=0.0, hi=MAX_INITIAL_RATE, lo_open=False),
    EnvArg("out_of_plane_rate_range", 0.05, "real", "rad/rad",
           "initial roll1', yaw1', roll2', yaw2', gamma' ~ U(-r, r)", lo=0.0, hi=MAX_INITIAL_RATE, lo_open=False),
    EnvArg("length_range", DEFAULT_LENGTH_RANGE, "real", "fraction of l_ij0", "length deviation per unit action",
           lo=0.0, hi=0.5, hi_open=True),
    EnvArg("offset_range", DEFAULT_OFFSET_RANGE, "real", "L_ref", "attachment displacement per unit action",
           lo=0.0, hi=1.0),
    EnvArg("slew_orbits", 0.02, "real", "orbits", "orbits an actuator needs to cross its full range", lo=0.0, hi=100.0),
    EnvArg("reward_weights", None, None, "", "weights of the reward terms",
           allowed="dict: keys survival, pitch, roll_yaw, effort, slew in [0, 100], termination_penalty in [0, 1e4], "
                   "angle_scale_deg in (0, 180]", shown_default="see Rewards"),
    EnvArg("angle_limit_deg", 45.0, "real", "deg", "tumbling limit on every attitude angle",
           lo=0.0, hi=MAX_ANGLE_LIMIT_DEG),
    EnvArg("max_strain", 0.03, "real", "", "tether breaking strain", lo=0.0, hi=10.0),
    EnvArg("min_separation", DEFAULT_MIN_SEPARATION, "real", "L_ref", "collision distance l", lo=0.0, hi=1e6,
           lo_open=False),
    EnvArg("omega_h", 0.5, "real", "", "RK4 accuracy omega_max * h", lo=0.0, hi=2.8, hi_open=True),
    EnvArg("render_mode", None, None, "", "rendering", allowed='`None`, `"rgb_array"`'),
)
_ARGS = {a.name: a for a in ENV3D_SCHEMA}


def observation_layout3d(action_mode: str = "length") -> list:
    """The layout of the observation vector of ``TwinSat3D-v0``.

    Parameters
    ----------
    action_mode : str
        One of :data:`ACTION_MODES3D`.

    Returns
    -------
    list of (name, scale, description)
        Entry = quantity / scale: the nine coordinates' deviations from the equilibrium (rad;
        the separation as (l - l_e)/l_e), their rates (rad per rad of orbit; l'/l_e), then the
        actuator deviations as fractions of their ranges, in [-1, 1].
    """
    _ARGS["action_mode"].check(action_mode)
    rows = []
    for name in COORDINATES:
        if name == "l":
            rows.append(("dl_rel", OBS_LENGTH_SCALE, "(l - l_e)/l_e, relative separation deviation"))
        else:
            rows.append((name, OBS_ANGLE_SCALE, f"{name} - its equilibrium value, rad"))
    for name in COORDINATES:
        if name == "l":
            rows.append(("dl_rate_rel", OBS_LENGTH_RATE_SCALE, "l'/l_e, relative separation rate per rad of orbit"))
        else:
            rows.append(("d" + name, OBS_RATE_SCALE, f"{name}' = d {name}/d theta, rad per rad of orbit"))
    for kind, what in (("length", "unstretched length l{}0"), ("offset", "attachment point d_{}")):
        if kind in action_mode:
            rows += [(f"{kind}{t}_frac", 1.0, f"{what.format(t)} deviation from nominal / its range") for t in TETHERS]
    return rows


def check_reward_weights3d(weights) -> dict:
    """Validated reward weights.

    Parameters
    ----------
    weights : dict or None
        Keys of :data:`DEFAULT_REWARD_WEIGHTS3D` (``angle_scale_deg`` in deg, the others in reward
        units), each in its :data:`REWARD_WEIGHT_RANGES3D`; None: all defaults.

    Returns
    -------
    dict
        Every key, the missing ones at their default.
    """
    out = dict(DEFAULT_REWARD_WEIGHTS3D)
    if weights is None:
        return out
    if not isinstance(weights, dict):
        raise ValueError(f"reward_weights must be a dict with keys {sorted(out)}, got {type(weights).__name__}")
    for k, v in weights.items():
        if k not in out:
            raise ValueError(f"reward_weights: unknown key {k!r}; allowed keys are {sorted(out)}")
        lo, hi, lo_open = REWARD_WEIGHT_RANGES3D[k]
        out[k] = check_real(f"reward_weights[{k!r}]", v, lo=lo, hi=hi, lo_open=lo_open, hi_open=False)
    if out["pitch"] + out["roll_yaw"] + out["effort"] + out["slew"] <= 0.0:
        raise ValueError(f"reward_weights: pitch + roll_yaw + effort + slew must be > 0, got {weights!r}")
    return out


@dataclass(frozen=True)
class Env3DConfig:
    """Validated arguments of ``TwinSat3D-v0`` (meanings: :class:`~.twinsat3d_env.TwinSat3DEnv`).

    Attributes
    ----------
    params : SpatialParams
        The system.
    action_mode, offset_axis : str
        What the action drives; the body axis of the offset commands.
    steps_per_orbit : int
        Control steps per orbit.
    max_orbits : float
        Episode length, orbits.
    rate_range, out_of_plane_rate_range : float
        Initial-rate ranges, rad per rad of theta.
    length_range : float
        Length deviation per unit action, fraction of l_ij0.
    offset_range : float
        Attachment displacement per unit action, L_ref.
    slew_orbits : float
        Orbits an actuator needs to cross its full range.
    reward_weights : dict
        All reward weights.
    angle_limit_deg : float
        Tumbling limit, deg.
    max_strain : float
        Breaking strain.
    min_separation : float
        Collision distance, L_ref.
    omega_h : float
        RK4 accuracy omega_max h.
    render_mode : str or None
        ``"rgb_array"`` or None.
    """

    params: SpatialParams
    action_mode: str
    offset_axis: str
    steps_per_orbit: int
    max_orbits: float
    rate_range: float
    out_of_plane_rate_range: float
    length_range: float
    offset_range: float
    slew_orbits: float
    reward_weights: dict
    angle_limit_deg: float
    max_strain: float
    min_separation: float
    omega_h: float
    render_mode: str | None

    @property
    def dt(self) -> float:
        """Control step, rad of theta."""
        return 2.0 * math.pi / self.steps_per_orbit

    @property
    def max_steps(self) -> int:
        """Steps per episode (truncation)."""
        return int(round(self.max_orbits * self.steps_per_orbit))

    @property
    def action_index(self) -> np.ndarray:
        """(m,) int64: the entries of the spatial parameter vector the actions drive."""
        idx = []
        if "length" in self.action_mode:
            idx += [P_L0 + k for k in range(4)]
        if "offset" in self.action_mode:
            idx += [P_D + 3 * k + OFFSET_AXES[self.offset_axis] for k in range(4)]
        return np.array(idx, dtype=np.int64)

    @property
    def action_dim(self) -> int:
        """The number of actions m (4 or 8)."""
        return 8 if self.action_mode == "length+offset" else 4

    def stop_array(self) -> np.ndarray:
        """(3,) angle limit (rad), max strain, min separation (L_ref)."""
        return np.array([math.radians(self.angle_limit_deg), self.max_strain, self.min_separation])

    def slew_limit(self, scale: float) -> float:
        """The slew limit of an actuator of range ``scale`` (its full range 2 scale in ``slew_orbits``).

        Parameters
        ----------
        scale : float
            Deviation per unit action (L_ref, or 1.0 for normalized action units).

        Returns
        -------
        float
            Units of ``scale`` per rad of theta.
        """
        return 2.0 * abs(scale) / (self.slew_orbits * 2.0 * math.pi)

    def obs_scale(self) -> np.ndarray:
        """(18 + m,) scales of the observation entries (:func:`observation_layout3d`)."""
        return np.array([r[1] for r in observation_layout3d(self.action_mode)])

    def step_spec(self) -> np.ndarray:
        """The compiled step's constant configuration, a one-element :data:`~.step3d.SPEC3D` array."""
        w = self.reward_weights
        tot = w["pitch"] + w["roll_yaw"] + w["effort"] + w["slew"]
        spec = np.zeros(1, dtype=SPEC3D)
        idx = self.action_index
        spec["m"] = len(idx)
        spec["idx"][0, :len(idx)] = idx
        spec["dt"] = self.dt
        spec["max_steps"] = self.max_steps
        spec["limits"] = self.stop_array()
        spec["weights"] = (w["pitch"] / tot, w["roll_yaw"] / tot, w["effort"] / tot, w["slew"] / tot)
        spec["angle_scale"] = math.radians(w["angle_scale_deg"])
        spec["survival"] = w["survival"]
        spec["termination_penalty"] = w["termination_penalty"]
        spec["obs_scale"] = self.obs_scale()[:NSTATE]
        return spec


def make_config3d(params=None, render_modes=("rgb_array",), **kwargs) -> Env3DConfig:
    """Validate the arguments of :data:`ENV3D_SCHEMA`.

    Parameters
    ----------
    params : SpatialParams, SystemParams, dict or None
        The system (a planar one takes the defaults of :class:`~twinsat_gym.spatial.SpatialParams`);
        circular orbits only.
    render_modes : tuple of str
        The render modes the environment supports.
    **kwargs
        The other arguments of :data:`ENV3D_SCHEMA`.

    Returns
    -------
    Env3DConfig

    Raises
    ------
    ValueError
        Naming the argument, its value and the allowed range.
    """
    unknown = sorted(set(kwargs) - set(_ARGS))
    if unknown:
        raise ValueError(f"unknown environment argument(s) {unknown}; allowed are {list(_ARGS)}")
    sp = as_spatial(params)
    if sp.planar.eccentricity != 0.0:
        raise ValueError(f"params: eccentricity={sp.planar.eccentricity!r}: TwinSat3D-v0 runs on the circular orbit "
                         "only (allowed range [0, 0])")
    values = {a.name: kwargs.get(a.name, a.default) for a in ENV3D_SCHEMA if a.name != "params"}
    for a in ENV3D_SCHEMA:
        if a.kind is not None:
            values[a.name] = a.check(values[a.name])
    n = values["max_orbits"] * values["steps_per_orbit"]
    if abs(n - round(n)) > 1e-9 * max(1.0, n) or round(n) < 1:
        raise ValueError(f"max_orbits={values['max_orbits']!r} times steps_per_orbit={values['steps_per_orbit']} "
                         "must be a whole number of steps >= 1")
    values["reward_weights"] = check_reward_weights3d(values["reward_weights"])
    rm = values["render_mode"]
    if rm is not None and rm not in render_modes:
        raise ValueError(f"render_mode={rm!r} is not one of {tuple(render_modes)} or None")
    return Env3DConfig(params=sp, **values)


def schema_signature3d(before=(), after=()) -> inspect.Signature:
    """The constructor signature: ``self``, ``before``, the arguments of :data:`ENV3D_SCHEMA`, ``after``.

    Parameters
    ----------
    before, after : sequence of inspect.Parameter
        The environment's own arguments.

    Returns
    -------
    inspect.Signature
    """
    P = inspect.Parameter
    params = [P("self", P.POSITIONAL_OR_KEYWORD), *before]
    for a in ENV3D_SCHEMA:
        kind = P.POSITIONAL_OR_KEYWORD if a.name == "params" else P.KEYWORD_ONLY
        params.append(P(a.name, kind, default=a.default))
    return inspect.Signature([*params, *after])


def observation_space3d(action_mode: str) -> spaces.Box:
    """The observation space: (18 + m,) float32, state entries unbounded, actuator fractions in [-1, 1].

    Parameters
    ----------
    action_mode : str
        One of :data:`ACTION_MODES3D`.

    Returns
    -------
    gymnasium.spaces.Box
    """
    m = 8 if action_mode == "length+offset" else 4
    big = np.finfo(np.float32).max
    low = np.concatenate([np.full(NSTATE, -big), -np.ones(m)]).astype(np.float32)
    return spaces.Box(low=low, high=-low, dtype=np.float32)


def fastest_mode3d(params: SpatialParams) -> float:
    """Largest linear frequency of the spatial equilibrium, rad per rad of orbit.

    Parameters
    ----------
    params : SpatialParams
        The system.

    Returns
    -------
    float
        max |eigenvalue| of :func:`~twinsat_gym.spatial.model.jacobian` (the tether-stretch mode).
    """
    return float(np.max(np.abs(np.linalg.eigvals(jacobian(params)))))


@dataclass(frozen=True)
class Setup3D:
    """What the compiled step needs of one parameter set (:func:`setup3d`).

    Attributes
    ----------
    q_eq : (9,) float64
        Equilibrium coordinates (rad, L_ref).
    l_e : float
        Equilibrium separation, L_ref.
    pnom : (N_PARAMS,) float64
        Nominal parameter vector.
    scale : (m,) float64
        Signed physical deviation of each actuated entry per unit action, L_ref.
    rate : (m,) float64
        Slew limits, L_ref per rad of theta.
    omega_max : float
        Fastest linear mode, rad per rad of theta.
    nsub : int
        RK4 substeps per control step.
    """

    q_eq: np.ndarray
    l_e: float
    pnom: np.ndarray
    scale: np.ndarray
    rate: np.ndarray
    omega_max: float
    nsub: int


def setup3d(cfg: Env3DConfig) -> Setup3D:
    """Equilibrium, action scales and slew limits, and RK4 substeps of a configuration.

    Parameters
    ----------
    cfg : Env3DConfig
        The configuration.

    Returns
    -------
    Setup3D

    Raises
    ------
    ValueError
        When the actuator ranges are unusable with the geometry or the equilibrium violates a stop.
    """
    sp = cfg.params
    q = equilibrium(sp)
    l_e = float(q[3])
    if l_e <= cfg.min_separation:
        raise ValueError(f"min_separation={cfg.min_separation!r} must be below the equilibrium separation "
                         f"l_e={l_e:.6g} (allowed range [0, {l_e:.6g}))")
    pnom = sp.as_array()
    d = sp.d
    scale = []
    if "length" in cfg.action_mode:
        for k in range(4):
            l0 = pnom[P_L0 + k]
            s = cfg.length_range * l0
            reach = np.linalg.norm(d[k]) + (cfg.offset_range if "offset" in cfg.action_mode else 0.0)
            if l0 - s <= reach:
                raise ValueError(f"length_range={cfg.length_range!r}: the shortest commanded length of tether "
                                 f"{TETHERS[k]} ({l0 - s:.4g}) would not exceed its attachment's reach {reach:.4g}; "
                                 f"allowed range (0, {1.0 - reach / l0:.4g})")
            scale.append(s)
    if "offset" in cfg.action_mode:
        signs = OFFSET_SIGNS[cfg.offset_axis]
        l0 = pnom[P_L0:P_L0 + 4]
        for k in range(4):
            if np.linalg.norm(d[k]) + cfg.offset_range >= l0[k] * (1.0 - (cfg.length_range if "length" in
                                                                         cfg.action_mode else 0.0)):
                raise ValueError(f"offset_range={cfg.offset_range!r}: attachment {TETHERS[k]} could reach its "
                                 f"tether's rest length; allowed range [0, {l0[k] - np.linalg.norm(d[k]):.4g})")
            scale.append(signs[k] * cfg.offset_range)
    scale = np.array(scale)
    y = np.zeros(NSTATE)
    y[:NQ] = q
    st = check_state3d(y, pnom, cfg.stop_array())
    if st != OK:
        raise ValueError(f"params: the equilibrium already violates a stop ({TERMINATION_REASONS3D[st]}); check "
                         f"max_strain={cfg.max_strain!r} (equilibrium strains must be below it) and "
                         f"angle_limit_deg={cfg.angle_limit_deg!r}")
    w = fastest_mode3d(sp)
    w_sub = w / math.sqrt(1.0 - cfg.length_range) if "length" in cfg.action_mode else w
    nsub = rk4_substeps(w_sub, cfg.dt, cfg.omega_h)
    rate = np.array([cfg.slew_limit(s) for s in scale])
    return Setup3D(q_eq=q, l_e=l_e, pnom=pnom, scale=scale, rate=rate, omega_max=w, nsub=nsub)


def parse_reset_options3d(options, allow_reset_mask: bool = False):
    """Validate reset options.

    Parameters
    ----------
    options : dict or None
        Keys ``rates0`` (9 rates in the order of the coordinates, per rad of theta, each |x| <= 10)
        and ``angles0`` (8 angles alpha1, alpha2, beta, roll1, yaw1, roll2, yaw2, gamma in rad,
        added to the equilibrium, each |x| <= pi/2); ``reset_mask`` when ``allow_reset_mask``.
    allow_reset_mask : bool
        Whether ``reset_mask`` is accepted (the vector env checks it).

    Returns
    -------
    (rates0 or None, angles0 or None)
    """
    if options is None:
        return None, None
    if not isinstance(options, dict):
        raise ValueError(f"options must be a dict with keys rates0, angles0; got {type(options).__name__}")
    allowed = ["angles0", "rates0"] + (["reset_mask"] if allow_reset_mask else [])
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ValueError(f"options: unknown key(s) {unknown}; allowed keys are {allowed}")
    rates0 = options.get("rates0")
    angles0 = options.get("angles0")
    if rates0 is not None:
        rates0 = check_vector("options['rates0']", rates0, NQ, MAX_INITIAL_RATE)
    if angles0 is not None:
        angles0 = check_vector("options['angles0']", angles0, 8, math.pi / 2)
    return rates0, angles0


def draw_rates3d(rng: np.random.Generator, cfg: Env3DConfig) -> np.ndarray:
    """The random kick of a reset: the nine initial rates.

    Three draws ``-r + 2 r u`` for alpha1', alpha2', beta' (r = ``rate_range``; the draws of
    TwinSat-v0's reset, in its order), then five for roll1', yaw1', roll2', yaw2', gamma' (r =
    ``out_of_plane_rate_range``); l' = 0.

    Parameters
    ----------
    rng : numpy.random.Generator
        The episode's generator.
    cfg : Env3DConfig
        The configuration.

    Returns
    -------
    (9,) float64
        The rates in the order of the coordinates, per rad of theta.
    """
    r, ro = cfg.rate_range, cfg.out_of_plane_rate_range
    pitch = -r + (r - (-r)) * rng.random(3)
    oop = -ro + (ro - (-ro)) * rng.random(5)
    return np.concatenate([pitch, [0.0], oop])


class Engine3D:
    """``n`` rows of spatial twin-satellite systems stepped by one compiled call.

    Parameters
    ----------
    config : Env3DConfig
        The validated arguments.
    n : int
        Number of rows (>= 1).
    single : bool
        Whether a single environment drives it (its errors name ``action``, else ``actions``).

    Attributes
    ----------
    systems : (n,) SYSTEM3D
        The rows.
    setup : Setup3D
        The parameter set's setup.
    rngs : list of numpy.random.Generator or None
        Each row's generator.
    spec : (1,) SPEC3D
        The compiled step's configuration.
    """

    def __init__(self, config: Env3DConfig, n: int, single: bool = False):
        self.config = config
        self.n = n
        self.single = single
        self.action_dim = config.action_dim
        self.obs_dim = NSTATE + config.action_dim
        self.spec = config.step_spec()
        self.setup = s = setup3d(config)
        self.rngs: list = [None] * n
        self.systems = np.zeros(n, dtype=SYSTEM3D)
        m = len(s.scale)
        self.systems["pnom"] = s.pnom
        self.systems["p"] = s.pnom
        self.systems["scale"][:, :m] = s.scale
        self.systems["rate"][:, :m] = s.rate
        self.systems["nsub"] = s.nsub
        self.systems["q_eq"] = s.q_eq
        self.systems["l_e"] = s.l_e
        self.systems["y"][:, :NQ] = s.q_eq
        self._kernel = step_rows3d_parallel if n >= PARALLEL_MIN_ROWS3D else step_rows3d

    def new_obs(self) -> np.ndarray:
        """An uninitialized (n, obs_dim) float32 observation array."""
        return np.empty((self.n, self.obs_dim), dtype=np.float32)

    def theta(self) -> np.ndarray:
        """(n,) orbit angle of each row now, rad."""
        return self.systems["k"] * self.config.dt

    def reset_rows(self, rows: np.ndarray, rates0, angles0, record: np.ndarray, obs: np.ndarray) -> None:
        """Start a new episode in each of ``rows``, each drawing its kick from its own generator.

        Parameters
        ----------
        rows : (k,) int64
            The rows.
        rates0, angles0 : arrays or None
            The validated reset options (:func:`parse_reset_options3d`).
        record : (n,) STEP3D
            Out: the rows' records.
        obs : (n, obs_dim) float32
            Out: their observations.
        """
        rows = np.asarray(rows, dtype=np.int64)
        Y0 = np.zeros((len(rows), NSTATE))
        Y0[:, :NQ] = self.setup.q_eq
        for k, i in enumerate(rows):
            if self.rngs[i] is None:
                self.rngs[i] = seeding.np_random(None)[0]
            Y0[k, NQ:] = draw_rates3d(self.rngs[i], self.config)  # drawn whatever the options
        if rates0 is not None:
            Y0[:, NQ:] = rates0
        if angles0 is not None:
            Y0[:, [0, 1, 2, 4, 5, 6, 7, 8]] += angles0
            st = check_state3d(Y0[0], self.setup.pnom, self.config.stop_array())
            if st != OK:
                raise ValueError(f"options: the initial state already violates a stop ({TERMINATION_REASONS3D[st]}); "
                                 f"options['angles0'] must be inside angle_limit_deg={self.config.angle_limit_deg!r}")
        start_rows3d(rows, Y0, self.systems, self.spec, record, obs)

    def observe(self, rows: np.ndarray, obs: np.ndarray) -> None:
        """Observe rows.

        Parameters
        ----------
        rows : (k,) int64
            The rows.
        obs : (n, obs_dim) float32
            Out: their observations.
        """
        observe_rows3d(np.asarray(rows, dtype=np.int64), self.systems, self.spec, obs)

    def actions(self, actions) -> np.ndarray:
        """Check actions and put them in the form the compiled step takes.

        Parameters
        ----------
        actions : array-like
            (m,) for a single env; (n, m) for a batch.

        Returns
        -------
        (n, m) float64, C-contiguous
        """
        n, m = self.n, self.action_dim
        name, want = ("action", f"({m},)") if self.single else ("actions", f"({n}, {m})")
        try:
            A = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be an array of shape {want} of real numbers, got {actions!r}") from None
        if A.shape == (n, m) and not self.single:
            return np.ascontiguousarray(A)
        if A.shape == (m,) and n == 1:
            return A.reshape(1, m)
        raise ValueError(f"{name} must have shape {want}, got shape {A.shape}")

    def step(self, actions, record: np.ndarray, obs: np.ndarray) -> int:
        """Step every row by one compiled call.

        Parameters
        ----------
        actions : array-like
            Actions (:meth:`actions`); NaN or inf raise ``ValueError`` (nothing changes then).
        record : (n,) STEP3D
            Out: the step's record.
        obs : (n, obs_dim) float32
            Out: the observations.

        Returns
        -------
        int
            The number of rows that ended.
        """
        A = self.actions(actions)
        ended = self._kernel(A, self.systems, self.spec, record, obs)
        if ended < 0:
            refuse_nonfinite_action(A, -1 - ended, self.single)
        return ended

    def info(self, record: np.ndarray, k=None) -> dict:
        """The ``info`` of a step, as arrays over the rows.

        Parameters
        ----------
        record : (n,) STEP3D
            The step's record.
        k : (n,) int, optional
            The rows' step counts after the step (default: now).

        Returns
        -------
        dict
            ``theta`` (n,), ``state`` (n, 18), ``strain``, ``tension`` (n, 4), ``slack`` (n, 4),
            ``actuator`` (n, m), ``jacobi`` (n,), ``reward_info`` (dict of (n,) arrays: ``pitch``,
            ``roll_yaw``, ``effort``, ``slew`` cost terms in [0, 1], and ``cost``, their weighted
            mean) and, where a row terminated, ``termination_reason`` (object array of str).
        """
        k = self.systems["k"] if k is None else k
        m = self.action_dim
        ct = record["cost_terms"]
        w = self.spec["weights"][0]
        info = {"theta": k * self.config.dt, "state": record["state"].copy(), "strain": record["strain"].copy(),
                "tension": record["tension"].copy(), "slack": record["strain"] <= 0.0,
                "actuator": record["actuator"][:, :m].copy(), "jacobi": record["jacobi"].copy(),
                "reward_info": {"pitch": ct[:, 0].copy(), "roll_yaw": ct[:, 1].copy(), "effort": ct[:, 2].copy(),
                                "slew": ct[:, 3].copy(), "cost": ct @ w}}
        term = record["terminated"]
        if term.any():
            info["termination_reason"] = np.array([TERMINATION_REASONS3D.get(int(c), "") if t else ""
                                                   for c, t in zip(record["status"], term, strict=True)], dtype=object)
        return info

    def render_frame(self, i: int) -> np.ndarray:
        """Draw row ``i`` (:func:`~.rendering3d.render_frame3d`).

        Parameters
        ----------
        i : int
            The row.

        Returns
        -------
        (360, 720, 3) uint8
        """
        from .rendering3d import render_frame3d

        s = self.systems[i]
        return render_frame3d(s["y"], s["p"], float(self.theta()[i]), title=ENV3D_ID)


__all__ = ["ACTION_MODES3D", "DEFAULT_REWARD_WEIGHTS3D", "ENV3D_ID", "ENV3D_SCHEMA", "Engine3D", "Env3DConfig",
           "OFFSET_AXES", "OFFSET_SIGNS", "PARALLEL_MIN_ROWS3D", "Setup3D", "TERMINATION_REASONS3D",
           "check_reward_weights3d", "draw_rates3d", "fastest_mode3d", "make_config3d", "observation_layout3d",
           "observation_space3d", "parse_reset_options3d", "schema_signature3d", "setup3d"]
