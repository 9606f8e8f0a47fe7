"""Batched ``TwinSat-v0``: N systems stepped in one compiled call.

``gym.make_vec("TwinSat-v0", num_envs=N, vectorization_mode="vector_entry_point", **kwargs)`` or
``TwinSatVectorEnv(N, **kwargs)`` with the keyword arguments of
:class:`~twinsat_gym.envs.twinsat_env.TwinSatEnv`. One ``step`` is one compiled call over all rows
(no Python loop over environments or substeps) of the :class:`~.engine.Engine` that the single
environment runs with one row, so sub-environment i behaves like the single env step for step, bit
for bit (tested); from :data:`~.engine.PARALLEL_MIN_ENVS` rows on the tiles of the step are spread
over the cores.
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

import inspect

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..dynamics.integrators import OK
from .config import make_config, obs_to_state, observation_space, parse_reset_options, schema_signature
from .engine import PARALLEL_MIN_ENVS, Engine, reason_names
from .step_kernels import new_record
from .vector_common import check_num_envs, masked_info, parse_autoreset_mode, render_all, reset_mask, sub_env_seeds

__all__ = ["PARALLEL_MIN_ENVS", "TwinSatVectorEnv", "reason_names"]


class TwinSatVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`~twinsat_gym.envs.twinsat_env.TwinSatEnv` stepped in one compiled call.

    With a domain-randomized scenario each sub-env draws its own parameters at every reset.

    Parameters
    ----------
    num_envs : int
        Number of sub-environments, in [1, 1_000_000].
    autoreset_mode : AutoresetMode or str
        NEXT_STEP (default), SAME_STEP or DISABLED.
    params : SystemParams or dict, optional
        As for :class:`~twinsat_gym.envs.twinsat_env.TwinSatEnv`.
    **kwargs
        The other keyword arguments of ``TwinSatEnv`` (:data:`~.config.ENV_SCHEMA`), below.

    Other Parameters
    ----------------
    scenario, action_mode, steps_per_orbit, max_orbits, rate_range : optional
        As for :class:`~twinsat_gym.envs.twinsat_env.TwinSatEnv`.
    length_range, offset_range, action_scaling, slew_orbits, reward_weights, angle_limit_deg : optional
        As for ``TwinSatEnv``.
    max_strain, min_separation, omega_h, render_mode : optional
        As for ``TwinSatEnv``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, params=None, *, autoreset_mode=AutoresetMode.NEXT_STEP, **kwargs):
        n = check_num_envs(num_envs)
        mode = parse_autoreset_mode(autoreset_mode)
        self._config = c = make_config(params=params, render_modes=self.metadata["render_modes"], **kwargs)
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
        self.engine = Engine(c, n)
        self._scratch_record = new_record(n)  # per-step records nobody reads (step_same_step)
        self._autoreset = np.zeros(n, dtype=bool)
        self._ended = np.zeros(n, dtype=bool)
        self._started = False

    __init__.__signature__ = schema_signature(
        before=[inspect.Parameter("num_envs", inspect.Parameter.POSITIONAL_OR_KEYWORD, default=1)],
        after=[inspect.Parameter("autoreset_mode", inspect.Parameter.KEYWORD_ONLY, default=AutoresetMode.NEXT_STEP)])

    # ------------------------------------------------------------------ properties
    @property
    def config(self):
        """The validated arguments."""
        return self._config

    @property
    def nominal_params(self):
        """The parameters the environment was made with (the centre of any randomization)."""
        return self._config.params

    @property
    def params(self) -> list:
        """Each sub-env's current episode parameters."""
        return [s.params for s in self.engine.setups]

    @property
    def l_e(self) -> np.ndarray:
        """(n,) equilibrium separation of each sub-env's episode, L_ref."""
        return self.engine.systems["l_e"].copy()

    @property
    def state(self) -> np.ndarray:
        """(n, 8) copy of the states."""
        return self.engine.systems["y"].copy()

    @property
    def theta(self) -> np.ndarray:
        """(n,) orbit angle now, rad."""
        return self.engine.theta()

    @property
    def actuator(self) -> dict:
        """Physical actuator geometry now: ``{"offsets": (n, 2, 2), "lengths": (n, 2, 2)}``, L_ref."""
        g = self.engine.systems["g"]
        return {"offsets": g[:, :4].reshape(-1, 2, 2).copy(), "lengths": g[:, 4:].reshape(-1, 2, 2).copy()}

    @property
    def action_scale(self) -> np.ndarray:
        """(n, m) physical deviation per unit action, L_ref."""
        return self.engine.systems["scale"][:, :self.action_dim].copy()

    @property
    def nominal_action_scale(self) -> np.ndarray:
        """(m,) physical deviation per unit action of the nominal parameters (what a controller
        designed on the nominal model uses)."""
        return self.engine.nominal.scale.copy()

    @property
    def nsub(self) -> np.ndarray:
        """(n,) RK4 substeps per control step of each sub-env's episode."""
        return self.engine.systems["nsub"].copy()

    @property
    def np_random_generators(self) -> list:
        """The sub-environments' generators (sub-env i seeded with seed + i)."""
        return list(self.engine.rngs)

    def obs_to_state(self, obs):
        """Invert the observation scaling of a batch with each sub-env's l_e.

        Parameters
        ----------
        obs : numpy.ndarray, shape (n, obs_dim)
            Observations of the sub-envs.

        Returns
        -------
        state : numpy.ndarray, shape (n, 8), float64
            alpha1, alpha2, beta (rad), l (L_ref) and their rates (per rad of theta).
        fractions : numpy.ndarray, shape (n, m)
            Actuator deviations from nominal as fractions of their ranges.
        """
        return obs_to_state(obs, self.obs_scale, self.engine.systems["l_e"], self.action_dim)

    # ------------------------------------------------------------------ Gymnasium VectorEnv API
    def reset(self, *, seed=None, options=None):
        """Reset sub-envs: all, or those in ``options["reset_mask"]``.

        Parameters
        ----------
        seed : int, list of n ints/None, or None
            Int s: sub-env i gets s + i; None: continue each generator.
        options : dict, optional
            ``reset_mask`` (bool (n,)), and ``rates0``, ``angles0``, ``params`` as for ``TwinSatEnv``
            (applied to every reset sub-env).

        Returns
        -------
        obs : numpy.ndarray, shape (n, obs_dim), float32
            The observations (the first of the reset sub-envs).
        info : dict
            The batched info of the Gymnasium vector API.
        """
        n = self.num_envs
        rates0, angles0, params_opt = parse_reset_options(options, allow_reset_mask=True)
        mask = reset_mask(options, n, self._started)
        seeds = sub_env_seeds(seed, n)
        rows = np.flatnonzero(mask)
        e = self.engine
        for i in rows:
            if seeds[i] is not None:
                e.set_rng(i, seeding.np_random(int(seeds[i]))[0])
        obs = e.new_obs()
        e.reset_rows(rows, rates0, angles0, params_opt, new_record(n), obs)
        self._autoreset[rows] = False
        self._ended[rows] = False
        self._started = True
        e.observe(np.arange(n), obs)
        info = {"theta": self.theta, "_theta": mask.copy(), "state": e.systems["y"].copy(), "_state": mask.copy()}
        return obs, info

    def step(self, actions):
        """Step every sub-env by one control step.

        Parameters
        ----------
        actions : (n, m) array
            Finite actions; clipped to [-1, 1].

        Returns
        -------
        obs, rewards, terminated, truncated, info
            ``info`` is a dict of arrays over sub-envs with ``_key`` masks (module docstring); under
            SAME_STEP autoreset with ``final_obs`` / ``final_info`` for the sub-envs that ended.
        """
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

        Parameters
        ----------
        actions : array_like, shape (n, m)
            Normalized commands, one row per sub-env.

        Returns
        -------
        record : numpy.ndarray, shape (n,), dtype STEP
            The step's :data:`~twinsat_gym.envs.step_kernels.STEP` record (fields reward, terminated,
            truncated, status, state, strain, tension, actuator, jacobi, cost_terms).
        obs : numpy.ndarray, shape (n, obs_dim), float32
            The observations.
        final : tuple or None
            None unless sub-envs ended under SAME_STEP autoreset, then ``(done, last_record,
            last_obs, last_step_count)``: the bool mask of the ended rows, a record and observations
            whose ended rows hold the last step's entries, and (n,) episode lengths (``record`` and
            ``obs`` hold the new episodes' first state and observation there).
        """
        mode = self.autoreset_mode
        if mode is AutoresetMode.DISABLED and self._ended.any():
            raise RuntimeError("step() with ended sub-environments and autoreset disabled; reset them with "
                               "reset(options={'reset_mask': mask})")
        e = self.engine
        rec = new_record(self.num_envs)
        obs = e.new_obs()
        ended = self._advance(actions, rec, obs, e.spec)
        final = None
        if mode is AutoresetMode.SAME_STEP:
            if ended:  # these rows start a new episode now; the last observation and record go to final
                done = rec["terminated"] | rec["truncated"]
                final = (done, rec, obs, e.systems["k"].copy())
                rec, obs = rec.copy(), obs.copy()
                e.autoreset(done, rec, obs)
        elif mode is AutoresetMode.NEXT_STEP:
            reset_rows = np.flatnonzero(self._autoreset)
            if len(reset_rows):  # these rows start a new episode; the step just taken there is discarded
                e.autoreset(self._autoreset, rec, obs)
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
        """The SAME_STEP step with the least overhead, for training loops (the SB3 adapter).

        Parameters
        ----------
        actions : array_like, shape (n, m)
            Normalized commands, one row per sub-env.

        Returns
        -------
        obs : numpy.ndarray, shape (n, obs_dim), float32
            The observations (of the new episodes in the ended rows).
        rewards, terminated, truncated : numpy.ndarray, shape (n,)
            Per sub-env.
        final : tuple or None
            None unless sub-envs ended, then ``(done, last_obs, last_step_count, status)``: the bool
            mask of the ended rows, arrays shaped like ``obs`` and (n,) whose ended rows hold the last
            observation and episode length, and the stop codes (read them before the next step).
        """
        if self.autoreset_mode is not AutoresetMode.SAME_STEP:
            raise RuntimeError(f"step_same_step() needs autoreset_mode=SAME_STEP, not {self.autoreset_mode}")
        e = self.engine
        rec = self._scratch_record
        obs = e.new_obs()
        ended = self._advance(actions, rec, obs, e.spec_lean)
        rewards, terminated, truncated = rec["reward"].copy(), rec["terminated"].copy(), rec["truncated"].copy()
        if not ended:
            return obs, rewards, terminated, truncated, None
        done = terminated | truncated
        final = (done, obs, e.systems["k"].copy(), rec["status"])
        obs = obs.copy()
        e.autoreset(done, rec, obs)
        return obs, rewards, terminated, truncated, final

    def _advance(self, actions, rec, obs, spec):
        """Check ``actions`` and step every row by one compiled call (:meth:`.Engine.step`)."""
        if not self._started:
            raise RuntimeError("step() called before reset()")
        e = self.engine
        return e.step(e.actions(actions), rec, obs, spec)

    def _info(self, rec, k=None):
        """:meth:`.Engine.info` with the ``_key`` masks of Gymnasium's vector info."""
        info = self.engine.info(rec, k)
        return masked_info(info, rec["terminated"])

    def render(self):
        """``rgb_array``: a tuple of (480, 480, 3) uint8 frames, one per sub-env (slow for many)."""
        return render_all(self.render_mode, self.engine.render_frame, self.num_envs)

    def close_extras(self, **kwargs):
        """Nothing to release (the Gymnasium hook of ``close``).

        Parameters
        ----------
        **kwargs
            Ignored.
        """
        pass
