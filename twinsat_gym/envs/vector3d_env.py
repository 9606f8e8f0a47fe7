"""Batched ``TwinSat3D-v0``: N spatial systems stepped in one compiled call.

``gym.make_vec("TwinSat3D-v0", num_envs=N, vectorization_mode="vector_entry_point", **kwargs)`` or
``TwinSat3DVectorEnv(N, **kwargs)`` with the keyword arguments of
:class:`~twinsat_gym.envs.twinsat3d_env.TwinSat3DEnv`. One ``step`` is one compiled call over all
rows of the :class:`~.config3d.Engine3D` that the single environment runs with one row, so
sub-environment i equals the single env step for step, bit for bit (tested); from
:data:`~.config3d.PARALLEL_MIN_ROWS3D` rows on the rows are spread over numba's threads.

Seeding and autoreset follow the planar vector env (:mod:`.vector_env`): ``reset(seed=s)`` seeds
sub-env i with s + i; ``AutoresetMode.NEXT_STEP`` (default), ``SAME_STEP`` (``info["final_obs"]``,
``info["final_info"]``) or ``DISABLED`` (reset ended sub-envs with ``options={"reset_mask": mask}``).
``info`` is a dict of arrays over sub-envs with ``_key`` masks (:meth:`.Engine3D.info`).
"""

from __future__ import annotations

import inspect

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .config3d import Engine3D, make_config3d, observation_space3d, parse_reset_options3d, schema_signature3d
from .step3d import STEP3D
from .twinsat3d_env import obs_to_state3d
from .vector_common import check_num_envs, masked_info, parse_autoreset_mode, render_all, reset_mask, sub_env_seeds

__all__ = ["TwinSat3DVectorEnv"]


class TwinSat3DVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`~twinsat_gym.envs.twinsat3d_env.TwinSat3DEnv` stepped in one compiled call.

    Parameters
    ----------
    num_envs : int
        Number of sub-environments, in [1, 1_000_000].
    params : SpatialParams, SystemParams or dict, optional
        As for ``TwinSat3DEnv``.
    autoreset_mode : AutoresetMode or str
        NEXT_STEP (default), SAME_STEP or DISABLED.
    **kwargs
        The other keyword arguments of ``TwinSat3DEnv`` (:data:`~.config3d.ENV3D_SCHEMA`), below.

    Other Parameters
    ----------------
    action_mode, offset_axis, steps_per_orbit, max_orbits, rate_range, out_of_plane_rate_range : optional
        As for ``TwinSat3DEnv``.
    length_range, offset_range, slew_orbits, reward_weights, angle_limit_deg : optional
        As for ``TwinSat3DEnv``.
    max_strain, min_separation, omega_h, render_mode : optional
        As for ``TwinSat3DEnv``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, params=None, *, autoreset_mode=AutoresetMode.NEXT_STEP, **kwargs):
        n = check_num_envs(num_envs)
        mode = parse_autoreset_mode(autoreset_mode)
        self._config = c = make_config3d(params=params, render_modes=self.metadata["render_modes"], **kwargs)
        self.num_envs = n
        self.render_mode = c.render_mode
        self.metadata = dict(self.metadata, autoreset_mode=mode)
        self.autoreset_mode = mode
        self.action_mode = c.action_mode
        self.action_dim = m = c.action_dim
        self.dt = c.dt
        self.max_steps = c.max_steps
        self.single_action_space = spaces.Box(-1.0, 1.0, (m,), np.float32)
        self.single_observation_space = observation_space3d(c.action_mode)
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)
        self.obs_scale = c.obs_scale()
        self.engine = Engine3D(c, n)
        self._autoreset = np.zeros(n, dtype=bool)
        self._ended = np.zeros(n, dtype=bool)
        self._started = False

    __init__.__signature__ = schema_signature3d(
        before=[inspect.Parameter("num_envs", inspect.Parameter.POSITIONAL_OR_KEYWORD, default=1)],
        after=[inspect.Parameter("autoreset_mode", inspect.Parameter.KEYWORD_ONLY, default=AutoresetMode.NEXT_STEP)])

    @property
    def config(self):
        """The validated arguments."""
        return self._config

    @property
    def params(self):
        """The system (:class:`~twinsat_gym.spatial.SpatialParams`)."""
        return self._config.params

    @property
    def state(self) -> np.ndarray:
        """(n, 18) copy of the states."""
        return self.engine.systems["y"].copy()

    @property
    def theta(self) -> np.ndarray:
        """(n,) orbit angle now, rad."""
        return self.engine.theta()

    @property
    def action_scale(self) -> np.ndarray:
        """(m,) signed physical deviation per unit action, L_ref (the same for every sub-env)."""
        return self.engine.setup.scale.copy()

    @property
    def nsub(self) -> int:
        """RK4 substeps per control step."""
        return int(self.engine.setup.nsub)

    def obs_to_state(self, obs):
        """Invert the observation scaling of a batch.

        Parameters
        ----------
        obs : numpy.ndarray, shape (n, 18 + m)
            Observations.

        Returns
        -------
        state : numpy.ndarray, shape (n, 18)
            The coordinates then their rates (rad, L_ref, per rad of theta).
        fractions : numpy.ndarray, shape (n, m)
            Actuator deviations as fractions of their ranges.
        """
        return obs_to_state3d(obs, self.obs_scale, self.engine.setup.q_eq, self.action_dim)

    def reset(self, *, seed=None, options=None):
        """Reset sub-envs: all, or those in ``options["reset_mask"]``.

        Parameters
        ----------
        seed : int, list of n ints/None, or None
            Int s: sub-env i gets s + i; None: continue each generator.
        options : dict, optional
            ``reset_mask`` (bool (n,)), and ``rates0``, ``angles0`` as for ``TwinSat3DEnv``.

        Returns
        -------
        obs : numpy.ndarray, shape (n, 18 + m), float32
            The observations.
        info : dict
            ``theta`` and ``state`` with their masks.
        """
        n = self.num_envs
        rates0, angles0 = parse_reset_options3d(options, allow_reset_mask=True)
        mask = reset_mask(options, n, self._started)
        seeds = sub_env_seeds(seed, n)
        rows = np.flatnonzero(mask)
        e = self.engine
        for i in rows:
            if seeds[i] is not None:
                e.rngs[i] = seeding.np_random(int(seeds[i]))[0]
        obs = e.new_obs()
        e.reset_rows(rows, rates0, angles0, np.empty(n, dtype=STEP3D), obs)
        self._autoreset[rows] = False
        self._ended[rows] = False
        self._started = True
        e.observe(np.arange(n), obs)
        return obs, {"theta": self.theta, "_theta": mask.copy(), "state": self.state, "_state": mask.copy()}

    def step(self, actions):
        """Step every sub-env by one control step.

        Parameters
        ----------
        actions : (n, m) array
            Finite actions; clipped to [-1, 1].

        Returns
        -------
        obs, rewards, terminated, truncated, info
            ``info`` is a dict of arrays over sub-envs with ``_key`` masks; under SAME_STEP
            autoreset with ``final_obs`` / ``final_info`` for the sub-envs that ended.
        """
        mode = self.autoreset_mode
        if mode is AutoresetMode.DISABLED and self._ended.any():
            raise RuntimeError("step() with ended sub-environments and autoreset disabled; reset them with "
                               "reset(options={'reset_mask': mask})")
        e = self.engine
        n = self.num_envs
        rec = np.empty(n, dtype=STEP3D)
        obs = e.new_obs()
        e.step(actions, rec, obs)
        info = self._info(rec)
        done = rec["terminated"] | rec["truncated"]
        if mode is AutoresetMode.SAME_STEP:
            if done.any():
                fo = np.empty(n, dtype=object)
                for i in np.flatnonzero(done):
                    fo[i] = obs[i].copy()
                final_info = info
                rows = np.flatnonzero(done)
                new = rec.copy()  # the new episodes' first records in the ended rows, the step's flags kept
                e.reset_rows(rows, None, None, new, obs)
                for key in ("reward", "terminated", "truncated", "status"):
                    new[key] = rec[key]
                info = self._info(new)
                info["final_obs"], info["_final_obs"] = fo, done.copy()
                info["final_info"], info["_final_info"] = final_info, done.copy()
        elif mode is AutoresetMode.NEXT_STEP:
            rows = np.flatnonzero(self._autoreset)
            if len(rows):  # these rows start a new episode; the step just taken there is discarded
                e.reset_rows(rows, None, None, rec, obs)
                rec["reward"][rows] = 0.0
                rec["terminated"][rows] = False
                rec["truncated"][rows] = False
                info = self._info(rec)
            self._autoreset = rec["terminated"] | rec["truncated"]
            self._ended = self._autoreset.copy()
        else:
            self._ended = done
        return obs, rec["reward"].copy(), rec["terminated"].copy(), rec["truncated"].copy(), info

    def _info(self, rec):
        """:meth:`.Engine3D.info` with the ``_key`` masks of Gymnasium's vector info."""
        info = self.engine.info(rec)
        return masked_info(info, rec["terminated"])

    def render(self):
        """``rgb_array``: a tuple of (360, 720, 3) uint8 frames, one per sub-env."""
        return render_all(self.render_mode, self.engine.render_frame, self.num_envs)
