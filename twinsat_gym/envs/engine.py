"""The engine behind both environments: rows of systems, their episode setups and generators, the
compiled step, the ``info`` contents and the rendering, written once.

:class:`~twinsat_gym.envs.twinsat_env.TwinSatEnv` is an :class:`Engine` of one row and
:class:`~twinsat_gym.envs.vector_env.TwinSatVectorEnv` one of ``num_envs`` rows; both are thin
Gymnasium adapters over it (the Gymnasium API, seeding and autoreset modes), so sub-environment i of
a batch and a single environment run the same code on the same data.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
from gymnasium.utils import seeding

from ..dynamics.integrators import tile_order
from ..dynamics.kernel import tether_geometry
from ..params import GEOMETRY
from .config import (
    TERMINATION_REASONS,
    EnvConfig,
    EpisodeSetup,
    episode_setup,
    initial_state,
    randomized,
    start_episodes,
)
from .rendering import FRAME_SIZE, render_frame
from .step_kernels import (
    STEP,
    SYSTEM,
    autoreset_rows,
    new_record,
    observe_rows,
    start_rows,
    step_rows,
    step_rows_parallel,
)

#: from this many rows on, the step distributes its tiles over threads (:func:`step_rows_parallel`);
#: below, a parallel launch costs more than the work. Results are bit-identical either way.
PARALLEL_MIN_ENVS = 128

_REASONS = np.array([""] + [TERMINATION_REASONS[k] for k in sorted(TERMINATION_REASONS)], dtype=object)
_REASON_OF_STATUS = np.zeros(max(TERMINATION_REASONS) + 1, dtype=np.int64)  # status code -> index in _REASONS
for _i, _k in enumerate(sorted(TERMINATION_REASONS)):
    _REASON_OF_STATUS[_k] = _i + 1


def reason_names(status) -> np.ndarray:
    """Termination reasons of stop codes.

    Parameters
    ----------
    status : int array
        Stop codes (:data:`~twinsat_gym.dynamics.integrators.STATUS_MESSAGES`).

    Returns
    -------
    object array of str
        ``info["termination_reason"]`` of each ("" for 0 = running).
    """
    return _REASONS[_REASON_OF_STATUS[status]]


#: the position of each :data:`~.step_kernels.STEP` field in ``record.item(r)`` and in
#: ``[record[name] for name in STEP.names]``: how :func:`step_info` reads the record by name
FIELD = {name: i for i, name in enumerate(STEP.names)}
_REWARD, _TERMINATED, _TRUNCATED, _STATUS = (FIELD[n] for n in ("reward", "terminated", "truncated", "status"))
_STATE, _STRAIN, _TENSION, _ACTUATOR, _JACOBI, _COST = (FIELD[n] for n in ("state", "strain", "tension", "actuator",
                                                                         "jacobi", "cost_terms"))


def step_info(fields, theta, shape: tuple) -> dict:
    """The ``info`` dict of a step, read by field name from its :data:`~.step_kernels.STEP` record.

    Parameters
    ----------
    fields : sequence
        The record's fields in the order of ``STEP.names`` (:data:`FIELD`): of one row
        (``record.item(r)``) or of all rows (``[record[name] for name in STEP.names]``).
    theta : float or (n,) float
        Orbit angle after the step, rad.
    shape : tuple
        The shape of a per-tether entry: (2, 2) for one row, (n, 2, 2) for all rows.

    Returns
    -------
    dict
        ``theta``, ``state`` (..., 8), ``strain``/``tension``/``slack`` (..., 2, 2), ``actuator``
        {``offsets``, ``lengths``} (..., 2, 2), ``jacobi``, ``cost_terms`` (..., 3).
    """
    strain = fields[_STRAIN].reshape(shape)
    act = fields[_ACTUATOR]
    return {"theta": theta, "state": fields[_STATE], "strain": strain, "tension": fields[_TENSION].reshape(shape),
            "slack": strain <= 0.0,
            "actuator": {"offsets": act[..., :4].reshape(shape), "lengths": act[..., 4:].reshape(shape)},
            "jacobi": fields[_JACOBI], "cost_terms": fields[_COST]}



def refuse_nonfinite_action(A, bad: int, single: bool):
    """Raise the ``ValueError`` for row ``bad`` of the actions ``A`` holding NaN or inf (both engines).

    Parameters
    ----------
    A : (n, m) array
        The actions as the kernel received them.
    bad : int
        The row the kernel refused.
    single : bool
        The single env (the message says ``action``, not ``actions[bad]``).
    """
    where = "action" if single else f"actions[{bad}]"
    raise ValueError(f"{where}={A[bad]!r} holds NaN or inf; allowed are finite values (clipped to [-1, 1])")

class Engine:
    """``n`` rows of twin-satellite systems stepped by one compiled call.

    Parameters
    ----------
    config : EnvConfig
        The validated environment arguments (:func:`~.config.make_config`).
    n : int
        Number of rows (>= 1).
    single : bool
        Whether a single environment drives it (its error messages name ``action``, else
        ``actions[i]``).

    Attributes
    ----------
    systems : (n,) SYSTEM
        The rows (state, episode setup, step count); the step cuts them into tiles in the order
        of their substep counts (:func:`~twinsat_gym.dynamics.integrators.tile_order`, kept up to
        date by the resets; any order gives the same results).
    setups : list of EpisodeSetup
        Each row's current episode setup; ``nominal`` is that of the configured parameters.
    rngs : list of numpy.random.Generator or None
        Each row's generator (a single env's is its ``np_random``).
    spec, spec_lean : (1,) SPEC
        The compiled step's configuration, with the full record or only reward, flags and status.
    """

    def __init__(self, config: EnvConfig, n: int, single: bool = False):
        self.config = config
        self.n = n
        self.single = single
        self.action_dim = config.action_dim
        self.obs_dim = 8 + config.action_dim + (2 if config.phase else 0)
        self.stop = config.stop_array()
        self.spec = config.step_spec()
        self.spec_lean = config.step_spec(full_record=False)
        self.nominal: EpisodeSetup = episode_setup(config.params, config, "params")
        self.setups: list[EpisodeSetup] = [self.nominal] * n
        self.custom: set[int] = set()  # rows whose episode runs a setup other than the nominal one
        self.randomized = randomized(config)
        self.rngs: list = [None] * n
        self._rng_ptr = np.zeros((n, 2), dtype=np.int64)
        self._last_custom: EpisodeSetup | None = None
        self._kernel = step_rows_parallel if n >= PARALLEL_MIN_ENVS else step_rows
        self.systems = np.zeros(n, dtype=SYSTEM)
        y0 = initial_state(self.nominal, np.zeros(3), None, None)
        start_rows(np.arange(n), np.tile(y0, (n, 1)), self.nominal.kernel, self.systems, self.spec, new_record(n),
                   self.new_obs())
        self._order = tile_order(self.systems["nsub"])
        self._k = self.systems["k"]  # a view, for the single env's step

    # ------------------------------------------------------------------ rows
    def new_obs(self) -> np.ndarray:
        """An uninitialized (n, obs_dim) float32 observation array."""
        return np.empty((self.n, self.obs_dim), dtype=np.float32)

    def theta(self) -> np.ndarray:
        """(n,) orbit angle of each row now, rad."""
        return 2.0 * math.pi * self.systems["k"] / self.config.steps_per_orbit

    def set_rng(self, i: int, rng: np.random.Generator) -> None:
        """Set row ``i``'s generator.

        Parameters
        ----------
        i : int
            The row.
        rng : numpy.random.Generator
            Its generator; the compiled autoreset draws through its ``next_double`` and state
            addresses (kept here, rebuilt for a copy).
        """
        self.rngs[i] = rng
        c = rng.bit_generator.ctypes
        self._rng_ptr[i, 0] = ctypes.cast(c.next_double, ctypes.c_void_p).value
        self._rng_ptr[i, 1] = c.state_address

    def _setup_for(self, params, name: str) -> EpisodeSetup:
        if params == self.config.params:
            return self.nominal
        last = self._last_custom
        if last is None or last.params != params:
            last = self._last_custom = episode_setup(params, self.config, name)
        return last

    def reset_rows(self, rows: np.ndarray, rates0, angles0, params_opt, record: np.ndarray, obs: np.ndarray) -> None:
        """Start a new episode in each of ``rows`` (int64), every row drawing from its own generator
        (:func:`~.config.start_episodes`; a row without one gets a fresh unseeded generator).

        Parameters
        ----------
        rows : (k,) int64
            The rows.
        rates0, angles0, params_opt :
            The validated reset options (:func:`~.config.parse_reset_options`), or None.
        record : (n,) STEP
            Out: the new episodes' records in ``rows`` (:func:`~.step_kernels.refresh_row`).
        obs : (n, obs_dim) float32
            Out: their observations in ``rows``.
        """
        for i in rows:
            if self.rngs[i] is None:
                self.set_rng(i, seeding.np_random(None)[0])
        setups, Y0 = start_episodes([self.rngs[i] for i in rows], self.config, self._setup_for, rates0, angles0,
                                    params_opt, self.stop)
        first = setups[0]
        if all(s is first for s in setups):  # the common case: one parameter set
            groups = [(first, rows, Y0)]
        else:
            members = {}
            for k, s in enumerate(setups):
                members.setdefault(id(s), (s, []))[1].append(k)
            groups = [(s, rows[ks], Y0[ks]) for s, ks in members.values()]
        for s, r, y0 in groups:  # one compiled call per parameter set
            start_rows(r, y0, s.kernel, self.systems, self.spec, record, obs)
        changed = False
        for i, s in zip(rows, setups, strict=True):
            changed = changed or s.nsub != self.setups[i].nsub
            self.setups[i] = s
            if s is self.nominal:
                self.custom.discard(int(i))
            else:
                self.custom.add(int(i))
        if changed:
            self._order = tile_order(self.systems["nsub"])

    def autoreset(self, mask: np.ndarray, record: np.ndarray, obs: np.ndarray) -> None:
        """Start a new episode, without options, in some rows.

        Parameters
        ----------
        mask : (n,) bool
            The rows.
        record, obs :
            Out, as for :meth:`reset_rows`.

        Notes
        -----
        For a scenario that is not randomized every new episode has the nominal setup and draws
        only its rates, so the whole reset is one compiled call (:func:`~.step_kernels.autoreset_rows`,
        which draws from each row's own generator what :func:`~.config.draw_rates` draws); otherwise
        :meth:`reset_rows`.
        """
        if self.randomized:
            self.reset_rows(np.flatnonzero(mask), None, None, None, record, obs)
            return
        autoreset_rows(mask, self._rng_ptr, self.nominal.kernel, self.systems, self.spec, record, obs)
        if self.custom:  # rows that ran an options['params'] episode are back on the nominal setup
            changed = False
            for i in np.flatnonzero(mask):
                changed = changed or self.setups[i].nsub != self.nominal.nsub
                self.setups[i] = self.nominal
                self.custom.discard(int(i))
            if changed:
                self._order = tile_order(self.systems["nsub"])

    def observe(self, rows: np.ndarray, obs: np.ndarray) -> None:
        """Observe rows.

        Parameters
        ----------
        rows : (k,) int64
            The rows.
        obs : (n, obs_dim) float32
            Out: their observations.
        """
        observe_rows(rows, self.systems, self.spec, obs)

    # ------------------------------------------------------------------ the step
    def actions(self, actions) -> np.ndarray:
        """Check actions and put them in the form the compiled step takes.

        Parameters
        ----------
        actions : array-like
            (m,) for a single env; (n, m), or (m,) for one row, for a batch.

        Returns
        -------
        (n, m) float64, C-contiguous

        Raises
        ------
        ValueError
            Naming the argument, for a wrong type or shape.
        """
        n, m = self.n, self.action_dim
        name, want = ("action", f"({m},)") if self.single else ("actions", f"({n}, {m})")
        try:
            A = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be an array of shape {want} of real numbers, got {actions!r}") from None
        if A.shape == (n, m) and not self.single:
            return A if A.flags.c_contiguous else np.ascontiguousarray(A)
        if A.shape == (m,) and n == 1:
            return A.reshape(1, m)
        raise ValueError(f"{name} must have shape {want}, got shape {A.shape}")

    def step(self, A: np.ndarray, record: np.ndarray, obs: np.ndarray, spec: np.ndarray) -> int:
        """Step every row by one compiled call (:func:`~.step_kernels.step_rows`).

        Parameters
        ----------
        A : (n, m) float64
            Actions (:meth:`actions`), finite; clipped to [-1, 1].
        record : (n,) STEP
            Out: the step's record.
        obs : (n, obs_dim) float32
            Out: the observations.
        spec : (1,) SPEC
            :attr:`spec` or :attr:`spec_lean`.

        Returns
        -------
        int
            The number of rows that ended. A row with NaN or inf raises ``ValueError`` (then
            nothing has changed).
        """
        ended = self._kernel(A, self.systems, spec, record, obs, self._order)
        if ended < 0:
            self._refuse(A, -1 - ended)
        return ended

    def _refuse(self, A, bad: int):
        """The ``ValueError`` for row ``bad`` of the actions ``A`` holding NaN or inf."""
        refuse_nonfinite_action(A, bad, self.single)

    def info(self, record: np.ndarray, k=None) -> dict:
        """The ``info`` of a step of every row.

        Parameters
        ----------
        record : (n,) STEP
            The step's record.
        k : (n,) int, optional
            The rows' step counts after the step (default: now).

        Returns
        -------
        dict
            :func:`step_info` over all rows, with ``termination_reason`` (object array of str)
            where a row terminated.
        """
        k = self.systems["k"] if k is None else k
        info = step_info([record[name] for name in STEP.names], 2.0 * math.pi * k / self.config.steps_per_orbit,
                         (self.n, 2, 2))
        terminated = record["terminated"]
        if terminated.any():
            info["termination_reason"] = reason_names(np.where(terminated, record["status"], 0))
        return info

    def step_one(self, action):
        """The single environment's step (one row): :meth:`actions`, :meth:`step` and the step's
        record read by :func:`step_info`.

        Parameters
        ----------
        action : array_like, shape (m,)
            Normalized commands of the one row (checked by :meth:`actions`).

        Returns
        -------
        obs : (obs_dim,) float32
        reward : float
        terminated, truncated : bool
        info : dict
            :func:`step_info` of the row (Python scalars and arrays of a record made for this
            step), with ``termination_reason`` (str) when terminated.
        """
        A = self.actions(action)
        obs = np.empty((1, self.obs_dim), dtype=np.float32)
        record = np.empty(1, dtype=STEP)
        if self._kernel(A, self.systems, self.spec, record, obs, self._order) < 0:  # :meth:`step`, inlined
            self._refuse(A, 0)
        f = record.item(0)
        info = step_info(f, 2.0 * math.pi * self._k.item(0) / self.config.steps_per_orbit, (2, 2))
        if f[_TERMINATED]:
            info["termination_reason"] = TERMINATION_REASONS[f[_STATUS]]
        return obs[0], f[_REWARD], f[_TERMINATED], f[_TRUNCATED], info

    # ------------------------------------------------------------------ rendering
    def render_frame(self, i: int, angle_gain: float = 1.0, title: str | None = None) -> np.ndarray:
        """Draw a row.

        Parameters
        ----------
        i : int
            The row.
        angle_gain : float
            Magnification of the drawn angles (> 0).
        title : str, optional
            Text at the top.

        Returns
        -------
        (480, 480, 3) uint8
            The frame (:func:`~.rendering.render_frame`): tethers coloured by tension, red at twice
            the mean equilibrium tension.
        """
        if not (math.isfinite(angle_gain) and angle_gain > 0):
            raise ValueError(f"angle_gain={angle_gain!r} is outside the allowed range (0, inf)")
        s = self.systems[i]
        y, p, g = s["y"], s["p"], s["g"]
        pw = p.copy()
        pw[GEOMETRY] = g
        lij, eps, lam = np.empty(4), np.empty(4), np.empty(4)
        tether_geometry(y, pw, lij, eps, lam)
        yq = np.zeros(8)
        yq[:4] = self.setups[i].q_eq
        lam_eq = np.empty(4)
        tether_geometry(yq, p, np.empty(4), np.empty(4), lam_eq)
        theta = 2.0 * math.pi * int(s["k"]) / self.config.steps_per_orbit
        return render_frame(y, g, lam, eps, theta, 2.0 * float(np.mean(lam_eq)), angle_gain=angle_gain,
                            size=FRAME_SIZE, title=title)

    # ------------------------------------------------------------------ pickling
    def __getstate__(self):
        d = self.__dict__.copy()
        del d["_rng_ptr"]  # addresses into this process's generators: rebuilt for the copy's own
        del d["_k"]  # a view of the rows: rebuilt on the copy's
        return d

    def __setstate__(self, d):
        self.__dict__.update(d)
        self._k = self.systems["k"]
        self._rng_ptr = np.zeros((self.n, 2), dtype=np.int64)
        for i, rng in enumerate(self.rngs):
            if rng is not None:
                self.set_rng(i, rng)


__all__ = ["FIELD", "PARALLEL_MIN_ENVS", "Engine", "reason_names", "step_info"]
