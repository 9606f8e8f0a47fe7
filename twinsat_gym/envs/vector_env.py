"""Batched ``TwinSat-v0``: N systems stepped in one compiled call.

``gym.make_vec("TwinSat-v0", num_envs=N, vectorization_mode="vector_entry_point", **kwargs)`` or
``TwinSatVectorEnv(N, **kwargs)`` with the keyword arguments of
:class:`~twinsat_gym.envs.twinsat_env.TwinSatEnv`. One ``step`` is one compiled call over all rows
(no Python loop over environments or substeps): :func:`~twinsat_gym.envs.step_kernels.step_rows`
cuts the rows into tiles of systems with equal substep counts and runs, per tile, the commands,
the vectorized (SIMD) RK4 of :mod:`twinsat_gym.dynamics.integrators` and the post-processing
(actuators, stops, strains, reward, observation); from :data:`PARALLEL_MIN_ENVS` rows on the tiles
are spread over the cores (``prange``). The single environment is one row of the same kernels, so
sub-environment i behaves like the single env step for step, bit for bit (tested).
:meth:`TwinSatVectorEnv.step_arrays` is ``step`` without the info dicts, and
:meth:`TwinSatVectorEnv.step_same_step` the leanest SAME_STEP step (the SB3 adapter's path).

Seeding follows Gymnasium: ``reset(seed=s)`` seeds sub-environment i with ``s + i`` (each has its
own ``np.random.Generator`` from :func:`gymnasium.utils.seeding.np_random`), so sub-env i equals
``TwinSatEnv(**kwargs).reset(seed=s + i)`` and its later episodes, under the same actions.

Autoreset: ``metadata["autoreset_mode"]`` is ``AutoresetMode.NEXT_STEP`` by default (Gymnasium's
default): the step after a sub-env ends resets it, ignores its action and returns its reset
observation with reward 0 and terminated = truncated = False. With
``autoreset_mode=AutoresetMode.SAME_STEP`` (what the SB3 adapter uses) an ending sub-env is reset
within the same step: the returned observation is the reset one, and ``info["final_obs"]`` /
``info["final_info"]`` (masks ``_final_obs`` / ``_final_info``) hold the last ones.
``AutoresetMode.DISABLED``: ended sub-envs must be reset with ``reset(options={"reset_mask": mask})``.

``info`` is a dict of arrays over sub-envs (with ``_key`` masks): ``theta`` (n,), ``state`` (n, 8),
``strain``/``tension``/``slack`` (n, 2, 2), ``actuator`` {offsets, lengths} (n, 2, 2), ``jacobi``
(n,), ``cost_terms`` (n, 3) and, where terminated, ``termination_reason`` (object array of strings).
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..dynamics.integrators import OK
from . import step_kernels as kern
from .core import (
    DEFAULT_LENGTH_RANGE,
    DEFAULT_MIN_SEPARATION,
    DEFAULT_OFFSET_RANGE,
    TERMINATION_REASONS,
    EpisodeSetup,
    episode_setup,
    initial_state,
    make_config,
    obs_to_state,
    observation_space,
    parse_reset_options,
    randomized,
    start_episodes,
)
from .rendering import FRAME_SIZE, render_frame

#: below this many sub-environments the step runs on one thread: a parallel launch costs more than
#: the work (``docs/performance.md``, "Design measurements"), with bit-identical results either way
PARALLEL_MIN_ENVS = 128

__all__ = ["TwinSatVectorEnv"]

_REASONS = np.array([""] + [TERMINATION_REASONS[k] for k in sorted(TERMINATION_REASONS)], dtype=object)
_REASON_OF_STATUS = np.zeros(max(TERMINATION_REASONS) + 1, dtype=np.int64)  # status code -> index in _REASONS
for _i, _k in enumerate(sorted(TERMINATION_REASONS)):
    _REASON_OF_STATUS[_k] = _i + 1


def reason_names(status) -> np.ndarray:
    """Object array of termination reasons for an int array of stop codes ("" for 0 = running)."""
    return _REASONS[_REASON_OF_STATUS[status]]


class TwinSatVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`~twinsat_gym.envs.twinsat_env.TwinSatEnv` stepped in one compiled call.

    Parameters
    ----------
    num_envs : number of sub-environments, integer in [1, 1_000_000].
    autoreset_mode : ``AutoresetMode`` (or its string value): NEXT_STEP (default), SAME_STEP or DISABLED.
    **kwargs : the keyword arguments of ``TwinSatEnv`` (params, scenario, action_mode, ...). With a
        domain-randomized scenario each sub-env draws its own parameters at every reset.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, params=None, scenario=None, action_mode: str = "length",
                 steps_per_orbit: int = 100, max_orbits: float = 5, rate_range: float = 0.05,
                 length_range: float = DEFAULT_LENGTH_RANGE, offset_range: float = DEFAULT_OFFSET_RANGE,
                 slew_orbits: float = 0.02,
                 reward_weights: dict | None = None, angle_limit_deg: float = 45.0, max_strain: float = 0.03,
                 min_separation: float = DEFAULT_MIN_SEPARATION, omega_h: float = 0.5,
                 render_mode: str | None = None, autoreset_mode=AutoresetMode.NEXT_STEP):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or not 1 <= num_envs <= 10**6:
            raise ValueError(f"num_envs={num_envs!r} must be an integer in [1, 1000000]")
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(f"autoreset_mode={autoreset_mode!r} is not one of "
                             f"{[m.value for m in AutoresetMode]}") from None
        self._config = c = make_config(
            params=params, scenario=scenario, action_mode=action_mode, steps_per_orbit=steps_per_orbit,
            max_orbits=max_orbits, rate_range=rate_range, length_range=length_range, offset_range=offset_range,
            slew_orbits=slew_orbits, reward_weights=reward_weights, angle_limit_deg=angle_limit_deg,
            max_strain=max_strain, min_separation=min_separation, omega_h=omega_h, render_mode=render_mode,
            render_modes=self.metadata["render_modes"])
        n = int(num_envs)
        self.num_envs = n
        self.render_mode = c.render_mode
        self.metadata = dict(self.metadata, autoreset_mode=mode)
        self.autoreset_mode = mode
        self.action_mode = c.action_mode
        self.action_dim = m = c.action_dim
        self.dt = c.dt
        self.max_steps = c.max_steps
        self.single_action_space = spaces.Box(-1.0, 1.0, (m,), np.float32)
        self.single_observation_space = observation_space(c.action_mode, c.phase)
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)
        self.obs_scale = c.obs_scale()
        self._idx = c.action_index
        self._stop = c.stop_array()
        self._spec = c.step_spec()
        self._spec_lean = c.step_spec(full_record=False)  # ... the kernels fill only obs, reward and status
        self._nominal_setup = episode_setup(c.params, c, "params")
        self._setups: list[EpisodeSetup] = [self._nominal_setup] * n
        s = self._nominal_setup
        self._randomized = randomized(c)
        self._rng_ptr = np.zeros((n, 2), dtype=np.int64)
        self._custom: set[int] = set()  # rows whose episode runs a setup other than the nominal one
        self._scratch_record = kern.new_record(n)  # per-step records nobody reads (step_same_step)
        self._sys = np.zeros(n, dtype=kern.SYSTEM)
        kern.install_rows(np.arange(n), np.tile(initial_state(s, np.zeros(3), None, None), (n, 1)), s.kernel,
                          self._sys)
        self._autoreset = np.zeros(n, dtype=bool)
        self._ended = np.zeros(n, dtype=bool)
        self._rngs = [None] * n
        self._started = False
        self._refresh_orbit_kind()

    # ------------------------------------------------------------------ properties
    @property
    def config(self):
        return self._config

    @property
    def nominal_params(self):
        return self._config.params

    @property
    def params(self) -> list:
        """Each sub-env's current episode parameters."""
        return [s.params for s in self._setups]

    @property
    def l_e(self) -> np.ndarray:
        return self._sys["l_e"].copy()

    @property
    def state(self) -> np.ndarray:
        """(n, 8) copy of the states."""
        return self._sys["y"].copy()

    @property
    def theta(self) -> np.ndarray:
        return 2.0 * math.pi * self._sys["k"] / self._config.steps_per_orbit

    @property
    def actuator(self) -> dict:
        g = self._sys["g"]
        return {"offsets": g[:, :4].reshape(-1, 2, 2).copy(), "lengths": g[:, 4:].reshape(-1, 2, 2).copy()}

    @property
    def action_scale(self) -> np.ndarray:
        """(n, m) physical deviation per unit action."""
        return self._sys["scale"][:, :self.action_dim].copy()

    @property
    def nominal_action_scale(self) -> np.ndarray:
        """(m,) physical deviation per unit action of the nominal parameters (what a controller
        designed on the nominal model uses)."""
        return self._nominal_setup.scale.copy()

    @property
    def nsub(self) -> np.ndarray:
        return self._sys["nsub"].copy()

    @property
    def np_random_generators(self) -> list:
        """The sub-environments' generators (sub-env i seeded with seed + i)."""
        return list(self._rngs)

    def obs_to_state(self, obs):
        """Invert the observation scaling of a batch (n, obs_dim) with each sub-env's l_e."""
        return obs_to_state(obs, self.obs_scale, self._sys["l_e"], self.action_dim)

    # ------------------------------------------------------------------ internals
    def _setup_for(self, params, name):
        if params == self._config.params:
            return self._nominal_setup
        return episode_setup(params, self._config, name)

    def _set_rng(self, i, rng):
        """Sub-env i's generator, and the addresses the compiled autoreset draws through."""
        self._rngs[i] = rng
        c = rng.bit_generator.ctypes
        self._rng_ptr[i, 0] = ctypes.cast(c.next_double, ctypes.c_void_p).value
        self._rng_ptr[i, 1] = c.state_address

    def _reset_rows(self, rows, rates0, angles0, params_opt, record, obs):
        """Start a new episode in each of ``rows`` (int64 array), every row drawing from its own
        generator, and write the new episodes' observations into ``obs`` and their
        :func:`~.step_kernels.refresh_row` records into ``record`` (one compiled call per parameter set)."""
        rngs = []
        for i in rows:
            if self._rngs[i] is None:
                self._set_rng(i, seeding.np_random(None)[0])
            rngs.append(self._rngs[i])
        setups, Y0 = start_episodes(rngs, self._config, self._setup_for, rates0, angles0, params_opt, self._stop)
        first = setups[0]
        if all(s is first for s in setups):  # the common case: one parameter set
            groups = [(first, rows, Y0)]
        else:
            members = {}
            for k, s in enumerate(setups):
                members.setdefault(id(s), (s, []))[1].append(k)
            groups = [(s, rows[ks], Y0[ks]) for s, ks in members.values()]
        for s, r, y0 in groups:
            kern.restart_rows(r, y0, s.kernel, self._sys, self._spec, record, obs)
        nominal = self._nominal_setup
        for i, s in zip(rows, setups, strict=True):
            self._setups[i] = s
            if s is nominal:
                self._custom.discard(int(i))
            else:
                self._custom.add(int(i))
        self._refresh_orbit_kind()

    def _restart(self, mask, record, obs):
        """Autoreset of the rows in ``mask`` (bool (n,)): :meth:`_reset_rows` without options. For a
        scenario that is not randomized every new episode has the nominal setup and draws only its
        rates, so the whole reset is one compiled call (:func:`~.step_kernels.autoreset_rows`, which
        draws from each row's own generator what :func:`~.core.draw_rates` draws)."""
        if self._randomized:
            self._reset_rows(np.flatnonzero(mask), None, None, None, record, obs)
            return
        kern.autoreset_rows(mask, self._rng_ptr, self._nominal_setup.kernel, self._sys, self._spec, record, obs)
        if self._custom:  # rows that ran an options['params'] episode are back on the nominal setup
            for i in np.flatnonzero(mask):
                self._setups[i] = self._nominal_setup
                self._custom.discard(int(i))
            self._refresh_orbit_kind()

    def _refresh_orbit_kind(self):
        """Whether a row may be on an elliptic orbit, which selects the step kernel
        (:func:`~.step_kernels.step_function`): after every change of the rows' setups."""
        self._elliptic = self._nominal_setup.params.eccentricity > 0.0 or any(
            self._setups[i].params.eccentricity > 0.0 for i in self._custom)

    def __getstate__(self):
        d = self.__dict__.copy()
        del d["_rng_ptr"]  # addresses into this process's generators: rebuilt for the copy's own
        return d

    def __setstate__(self, d):
        self.__dict__.update(d)
        self._rng_ptr = np.zeros((self.num_envs, 2), dtype=np.int64)
        for i, rng in enumerate(self._rngs):
            if rng is not None:
                self._set_rng(i, rng)

    def _observe_rows(self, rows, obs):
        kern.observe_rows(rows, self._sys, self._spec, obs)

    # ------------------------------------------------------------------ Gymnasium VectorEnv API
    def reset(self, *, seed=None, options=None):
        """Reset sub-envs: all, or those in ``options["reset_mask"]`` (bool (n,)). ``seed``: int s
        (sub-env i gets s + i), a list of n ints/None, or None (continue each generator). Other
        options (rates0, angles0, params) as for ``TwinSatEnv`` and apply to every reset sub-env."""
        n = self.num_envs
        rates0, angles0, params_opt = parse_reset_options(options, allow_reset_mask=True)
        mask = np.ones(n, dtype=bool)
        if options is not None and options.get("reset_mask") is not None:
            mask = np.asarray(options["reset_mask"])
            if mask.shape != (n,) or mask.dtype != bool:
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},), got "
                                 f"{getattr(mask, 'dtype', type(mask))} shape {getattr(mask, 'shape', None)}")
            if not self._started and not mask.all():
                raise ValueError("options['reset_mask']: the first reset must reset every sub-environment")
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            if seed < 0:
                raise ValueError(f"seed={seed!r} must be a non-negative integer")
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed must be an int, None or a list of {n} ints/None, got length {len(seeds)}")
        rows = np.flatnonzero(mask)
        for i in rows:
            if seeds[i] is not None:
                self._set_rng(i, seeding.np_random(int(seeds[i]))[0])
        obs = np.empty((n,) + self.single_observation_space.shape, dtype=np.float32)
        self._reset_rows(rows, rates0, angles0, params_opt, kern.new_record(n), obs)
        self._autoreset[rows] = False
        self._ended[rows] = False
        self._started = True
        self._observe_rows(np.arange(n), obs)
        info = {"theta": self.theta, "_theta": mask.copy(), "state": self._sys["y"].copy(), "_state": mask.copy()}
        return obs, info

    def step(self, actions):
        """Step every sub-env by one control step. ``actions`` (n, m), finite; clipped to [-1, 1]."""
        rec, obs, final = self.step_arrays(actions)
        info = self._info(rec)
        if final is not None:
            done, last, last_obs, last_k = final
            fo = np.empty(self.num_envs, dtype=object)
            for i in np.flatnonzero(done):
                fo[i] = last_obs[i]
            info["final_obs"] = fo
            info["_final_obs"] = done.copy()
            info["final_info"] = self._info(last, last_k)
            info["_final_info"] = done.copy()
        # contiguous copies: the record's fields are strided views
        return obs, rec["reward"].copy(), rec["terminated"].copy(), rec["truncated"].copy(), info

    def step_arrays(self, actions):
        """:meth:`step` without the info dicts, for adapters that build their own.

        Returns ``(record, obs, final)``: ``record`` (n,) is the step's
        :data:`~twinsat_gym.envs.step_kernels.STEP` record (fields reward, terminated, truncated,
        status, state, strain, tension, actuator, jacobi, cost_terms), ``obs`` (n, obs_dim) the
        observations, and ``final`` is None unless sub-envs ended under SAME_STEP autoreset, then
        ``(done, last_record, last_obs, last_step_count)``: the bool mask of the ended rows, a
        record and observations whose ended rows hold the last step's entries, and (n,) episode
        lengths (``record`` and ``obs`` hold the new episodes' first state and observation there).
        """
        mode = self.autoreset_mode
        if mode is AutoresetMode.DISABLED and self._ended.any():
            raise RuntimeError("step() with ended sub-environments and autoreset disabled; reset them with "
                               "reset(options={'reset_mask': mask})")
        rec = kern.new_record(self.num_envs)
        obs = np.empty((self.num_envs,) + self.single_observation_space.shape, dtype=np.float32)
        ended = self._advance(actions, rec, obs, self._spec)
        final = None
        if mode is AutoresetMode.SAME_STEP:
            if ended:  # these rows start a new episode now; the last observation and record go to final
                done = rec["terminated"] | rec["truncated"]
                final = (done, rec, obs, self._sys["k"].copy())
                rec, obs = rec.copy(), obs.copy()
                self._restart(done, rec, obs)
        elif mode is AutoresetMode.NEXT_STEP:
            reset_rows = np.flatnonzero(self._autoreset)
            if len(reset_rows):  # these rows start a new episode; the step just taken there is discarded
                self._restart(self._autoreset, rec, obs)
                rec["reward"][reset_rows] = 0.0
                rec["terminated"][reset_rows] = False
                rec["truncated"][reset_rows] = False
                rec["status"][reset_rows] = OK
            self._autoreset = rec["terminated"] | rec["truncated"]
            self._ended = self._autoreset.copy()
        else:
            self._ended = rec["terminated"] | rec["truncated"]
        return rec, obs, final

    def step_same_step(self, actions):
        """The SAME_STEP step with the least overhead, for training loops (the SB3 adapter): no
        info dicts and no per-step record. Returns ``(obs, rewards, terminated, truncated, final)``
        with ``final`` None unless sub-envs ended, then ``(done, last_obs, last_step_count,
        status)``: the bool mask of the ended rows, arrays shaped like ``obs`` and (n,) whose ended
        rows hold the last observation and episode length, and the stop codes (read them before the
        next step)."""
        if self.autoreset_mode is not AutoresetMode.SAME_STEP:
            raise RuntimeError(f"step_same_step() needs autoreset_mode=SAME_STEP, not {self.autoreset_mode}")
        rec = self._scratch_record
        obs = np.empty((self.num_envs,) + self.single_observation_space.shape, dtype=np.float32)
        ended = self._advance(actions, rec, obs, self._spec_lean)
        rewards, terminated, truncated = rec["reward"].copy(), rec["terminated"].copy(), rec["truncated"].copy()
        if not ended:
            return obs, rewards, terminated, truncated, None
        done = terminated | truncated
        final = (done, obs, self._sys["k"].copy(), rec["status"])
        obs = obs.copy()
        self._restart(done, rec, obs)
        return obs, rewards, terminated, truncated, final

    def _advance(self, actions, rec, obs, spec):
        """Check ``actions`` and step every row by one compiled call into the record ``rec`` and the
        observations ``obs`` under the step configuration ``spec``. Returns the number of rows that
        ended."""
        if not self._started:
            raise RuntimeError("step() called before reset()")
        n, m = self.num_envs, self.action_dim
        A = actions
        # float32 (what SB3 and most policies emit) goes to the kernels as it is: widening to
        # float64 there is exact, so the results equal those of float64 actions bit for bit
        if type(A) is not np.ndarray or (A.dtype != np.float64 and A.dtype != np.float32):
            try:
                A = np.asarray(actions, dtype=np.float64)
            except (TypeError, ValueError):
                raise ValueError(f"actions must be an array of shape ({n}, {m}) of real numbers") from None
        if A.shape != (n, m):
            if n == 1 and A.shape == (m,):
                A = A[None, :]
            else:
                raise ValueError(f"actions must have shape ({n}, {m}), got shape {A.shape}")
        if not A.flags.c_contiguous:
            A = np.ascontiguousarray(A)
        step = kern.step_function(self._elliptic, parallel=n >= PARALLEL_MIN_ENVS)
        ended = step(A, self._sys, spec, rec, obs)
        if ended < 0:  # checked before anything moved: nothing has changed
            bad = -1 - ended
            raise ValueError(f"actions[{bad}]={A[bad]!r} holds NaN or inf; allowed are finite values "
                             "(clipped to [-1, 1])")
        return ended

    def _info(self, rec, k=None):
        n = self.num_envs
        k = self._sys["k"] if k is None else k
        strain = rec["strain"].reshape(n, 2, 2)
        act = rec["actuator"]
        true = np.ones(n, dtype=bool)
        info = {"theta": 2.0 * math.pi * k / self._config.steps_per_orbit, "_theta": true,
                "state": rec["state"], "_state": true,
                "strain": strain, "_strain": true,
                "tension": rec["tension"].reshape(n, 2, 2), "_tension": true,
                "slack": strain <= 0.0, "_slack": true,
                "actuator": {"offsets": act[:, :4].reshape(n, 2, 2), "lengths": act[:, 4:].reshape(n, 2, 2)},
                "_actuator": true,
                "jacobi": rec["jacobi"], "_jacobi": true,
                "cost_terms": rec["cost_terms"], "_cost_terms": true}
        terminated = rec["terminated"]
        if terminated.any():
            codes = np.where(terminated, rec["status"], 0)
            info["termination_reason"] = reason_names(codes)
            info["_termination_reason"] = terminated.copy()
        return info

    def render(self):
        """``rgb_array``: a tuple of (480, 480, 3) uint8 frames, one per sub-env (slow for many)."""
        if self.render_mode is None:
            from gymnasium import logger

            logger.warn("render() called without a render_mode; use render_mode='rgb_array'")
            return None
        from ..dynamics.kernel import tether_geometry

        frames = []
        lij, eps, lam = np.empty(4), np.empty(4), np.empty(4)
        for i in range(self.num_envs):
            y, p, g = self._sys["y"][i], self._sys["p"][i], self._sys["g"][i]
            pw = p.copy()
            pw[5:13] = g
            tether_geometry(y, pw, lij, eps, lam)
            yq = np.zeros(8)
            yq[:4] = self._setups[i].q_eq
            lam_eq = np.empty(4)
            tether_geometry(yq, p, np.empty(4), np.empty(4), lam_eq)
            frames.append(render_frame(y, g, lam, eps, float(self.theta[i]),
                                       2.0 * float(np.mean(lam_eq)), size=FRAME_SIZE))
        return tuple(frames)

    def close_extras(self, **kwargs):
        pass
