"""The environment's compiled step: actions -> actuator commands -> integration -> step record ->
observation, reward and stop tests, for rows of systems (the single env is one row).

One control step of a tile of rows (:func:`~twinsat_gym.dynamics.integrators.tiles`: at most
TILE rows with equal substep counts) is four named pieces, compiled together:

1. :func:`command_lanes` -- clip the actions, turn them into the commanded actuator geometry and
   load the rows into the integrator's lanes (:data:`~twinsat_gym.dynamics.integrators.LANES`);
2. :data:`~twinsat_gym.dynamics.integrators.rk4_ramp`, the generic RK4
   (:func:`~twinsat_gym.dynamics.integrators.rk4_lanes_for`) bound to the model
   (:func:`~twinsat_gym.dynamics.kernel.rhs_lanes`) and the actuator ramp
   (:func:`~twinsat_gym.dynamics.inputs.ramp_lanes`) -- the vectorized RK4;
3. :func:`outcome_lanes` -- vectorized over the tile like the RK4: the actuators at the step's end
   (the same ramp), strains, tensions, the stop code (:func:`~twinsat_gym.dynamics.integrators.stop_code`,
   the integrators' own test) and the cost terms and reward, into the :data:`POST` record;
4. :func:`store_lanes` -- per row: the systems' new state, the step record (:data:`STEP`, the
   named per-step record the env's ``info`` is read from), the observation (:func:`observe_row`)
   and the episode bookkeeping (step count, reward = survival - cost, or -cost - termination
   penalty on a terminating step; truncation).

Every kernel takes a handful of arguments, each a named record type (numpy structured dtypes,
which numba compiles to fields at constant offsets): :data:`SYSTEM` (one row per system: state
and episode setup), :data:`SPEC` (the environment's constant configuration, one element),
:data:`STEP` (one row per system: what the step produced), :data:`SETUP` (one parameter set's
episode setup, one element), plus the float32 observation array; a tile's work space is two
records, the integrator's :data:`~twinsat_gym.dynamics.integrators.LANES` and :data:`POST`.
Records rather than tuples of arrays: numba dispatches a structured array as one argument, about
as fast as one plain array, where each array of a tuple adds to the dispatch cost of every call
(``docs/performance.md``, "Design measurements").
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import prange, types
from numba.extending import intrinsic

from ..dynamics.inputs import ramp_lanes
from ..dynamics.integrators import NONFINITE, OK, TILE, new_lanes, rk4_ramp, rk4_ramp_orbit, stop_code, tiles
from ..dynamics.kernel import energy, tether_geometry, tether_stretch
from ..dynamics.vecmath import exp, sincos
from ..jit import jit
from ..params import N_PARAMS

#: most actuated geometry entries (the action dimension of ``length+offset``)
MAX_ACTIONS = 8

#: One system (a row of the batch; the single env has one): ``y`` the state, ``p`` the parameter
#: vector (nominal geometry), ``g`` the actuator geometry now ``[a11..a22, l110..l220]``, ``gnom`` the
#: nominal geometry, ``scale`` the physical deviation per unit action (first m entries), ``rate`` the
#: slew limits per rad of theta, ``nsub`` the RK4 substeps, ``l_e`` the equilibrium separation, ``k``
#: the steps taken in the episode.
SYSTEM = np.dtype([("y", np.float64, 8), ("p", np.float64, N_PARAMS), ("g", np.float64, 8), ("gnom", np.float64, 8),
                   ("scale", np.float64, MAX_ACTIONS), ("rate", np.float64, 8), ("nsub", np.int64),
                   ("l_e", np.float64), ("k", np.int64)], align=True)

#: The environment's constant configuration (one element): ``m`` actions, ``idx`` the actuated
#: geometry entries (first m), ``dt`` the control step (rad of theta), ``max_steps`` (truncation),
#: ``limits`` (angle limit rad, max strain, min separation), ``weights`` the normalized cost weights
#: (angle, effort, slew), ``angle_scale`` (rad), ``survival`` and ``termination_penalty``
#: (reward), ``obs_scale`` the observation scales of the state entries, ``full_record``: fill the
#: whole :data:`STEP` record (True) or only its reward, flags and status (False: a training loop's
#: record that nobody reads, which then also skips the Jacobi integral); ``rate_lo``, ``rate_span``: the
#: initial rates of a new episode are ``rate_lo + rate_span * u``, u ~ U[0, 1); ``phase``: the
#: observation ends with the orbit phase (cos nu, sin nu) (elliptic orbits; nu = k dt from perigee).
SPEC = np.dtype([("m", np.int64), ("idx", np.int64, MAX_ACTIONS), ("dt", np.float64), ("max_steps", np.int64),
                 ("limits", np.float64, 3), ("weights", np.float64, 3), ("angle_scale", np.float64),
                 ("survival", np.float64), ("termination_penalty", np.float64), ("obs_scale", np.float64, 8),
                 ("full_record", np.bool_), ("rate_lo", np.float64), ("rate_span", np.float64),
                 ("phase", np.bool_)], align=True)

#: What one step produced, per system: ``reward``, ``terminated``, ``truncated``, ``status`` (stop
#: code), ``state``, ``strain`` and ``tension`` eps_ij and lambda_ij (order 11, 12, 21, 22),
#: ``actuator`` the geometry, ``jacobi`` the Jacobi integral, ``cost_terms`` angle, effort, slew,
#: each in [0, 1].
STEP = np.dtype([("reward", np.float64), ("terminated", np.bool_), ("truncated", np.bool_), ("status", np.int64),
                 ("state", np.float64, 8), ("strain", np.float64, 4), ("tension", np.float64, 4),
                 ("actuator", np.float64, 8), ("jacobi", np.float64), ("cost_terms", np.float64, 3)], align=True)

#: One parameter set's episode setup (one element): ``p``, ``gnom``, ``scale`` (first m), ``rate``,
#: ``nsub``, ``l_e`` as in :data:`SYSTEM`, and ``q_eq`` the equilibrium (alpha1, alpha2, beta, l).
SETUP = np.dtype([("p", np.float64, N_PARAMS), ("gnom", np.float64, 8), ("scale", np.float64, MAX_ACTIONS),
                  ("rate", np.float64, 8), ("nsub", np.int64), ("l_e", np.float64), ("q_eq", np.float64, 4)],
                 align=True)

#: The post-step of a tile's lanes, a record (fields (rows, TILE)) like the integrator's
#: :data:`~twinsat_gym.dynamics.integrators.LANES`: ``aclip`` the clipped actions (m rows), ``yprev``
#: the states at the step's start, ``g_end`` the actuators at its end, ``strain``, ``tension`` (4
#: each), ``stop`` (TILE,) the stop codes, ``cost`` the three cost terms, ``reward`` (TILE,) minus
#: the weighted cost, ``scratch`` (8 + N_PARAMS,) work space for the Jacobi integral.
POST = np.dtype([("aclip", np.float64, (MAX_ACTIONS, TILE)), ("yprev", np.float64, (8, TILE)),
                 ("g_end", np.float64, (8, TILE)), ("strain", np.float64, (4, TILE)),
                 ("tension", np.float64, (4, TILE)), ("stop", np.int64, (TILE,)), ("cost", np.float64, (3, TILE)),
                 ("reward", np.float64, (TILE,)), ("scratch", np.float64, (8 + N_PARAMS,))], align=True)


@jit
def new_post():
    """Storage for one tile's :data:`POST` record: a one-element array (take element 0)."""
    return np.empty(1, dtype=POST)


@jit(nrt=False)
def command_lanes(actions, systems, spec, sel, lanes, post):
    """Rows ``sel`` (one tile) into lanes 0..len(sel)-1 of the integrator's ``lanes``: state,
    parameters, and the actuator ramp from the geometry now (``g0``) toward the command (``gcmd``)
    at the slew limit, where entry ``idx[k]`` of the command is ``gnom + scale[k] * clip(a_k, -1, 1)``
    (actions must be finite, see :func:`first_bad_row`); the clipped actions and the states at the
    step's start into ``post``; on elliptic orbits the eccentricity and the true anomaly at the step's
    start, nu = k dt. Returns True when a row of the tile is on an elliptic orbit."""
    elliptic = False
    for e in range(sel.shape[0]):
        s = systems[sel[e]]
        for i in range(8):
            g = s.g[i]
            lanes.g0[i, e] = g
            lanes.gcmd[i, e] = g
            lanes.rate[i, e] = s.rate[i]
            lanes.y[i, e] = s.y[i]
            post.yprev[i, e] = s.y[i]
        for i in range(5):
            lanes.par[i, e] = s.p[i]
        ecc = s.p[13]
        lanes.par[5, e] = ecc
        lanes.nu[0, e] = s.k * spec.dt
        elliptic = elliptic or ecc != 0.0
        for k in range(spec.m):
            v = actions[sel[e], k]
            if v > 1.0:
                v = 1.0
            elif v < -1.0:
                v = -1.0
            post.aclip[k, e] = v
            j = spec.idx[k]
            lanes.gcmd[j, e] = s.gnom[j] + s.scale[k] * v
    return elliptic


@jit(nrt=False)
def undo_nonfinite(lanes, post, nl):
    """Lanes whose state went non-finite get their step undone (state and actuators back at the
    step's start) so that no NaN is ever handed out; their ``post.stop`` becomes NONFINITE (the
    others' is set by :func:`outcome_lanes`)."""
    for e in range(nl):
        bad = False
        for i in range(8):
            if not math.isfinite(lanes.y[i, e]):
                bad = True
        post.stop[e] = NONFINITE if bad else OK
        if bad:
            for i in range(8):
                lanes.y[i, e] = post.yprev[i, e]
                lanes.gcmd[i, e] = lanes.g0[i, e]


@jit(nrt=False)
def outcome_lanes(lanes, post, spec, nl):
    """The post-step of the lanes of an integrated tile, as loops over lanes that LLVM vectorizes:
    the actuators at the step's end (the input function at ``dt``), the tether geometry (strains,
    tensions; :func:`~twinsat_gym.dynamics.kernel.tether_stretch`), the stop code
    (:func:`~twinsat_gym.dynamics.integrators.stop_code`, for lanes not already NONFINITE), the
    cost terms and minus the weighted cost, into ``post``. It uses the vectorizable sin and exp of
    :mod:`~twinsat_gym.dynamics.vecmath` (within 1 ulp of libm); tests compare it with the scalar
    functions."""
    dt = spec.dt
    x0 = spec.angle_scale
    m = spec.m
    limits = (spec.limits[0], spec.limits[1], spec.limits[2])
    y = lanes.y
    ramp_lanes(lanes, dt, nl)  # the ramp the integrator applied, at its end
    g = post.g_end
    for i in range(8):
        for e in range(nl):
            g[i, e] = lanes.geom[i, e]
    for e in range(nl):
        a1 = y[0, e]
        a2 = y[1, e]
        b = y[2, e]
        l = y[3, e]
        C = lanes.par[0, e]
        s1 = sincos(a1 - b)[0]
        s2 = sincos(a2 - b)[0]
        r11, e11 = tether_stretch(g[0, e], g[4, e], l, s1, -1.0)
        r12, e12 = tether_stretch(g[1, e], g[5, e], l, s1, 1.0)
        r21, e21 = tether_stretch(g[2, e], g[6, e], l, s2, -1.0)
        r22, e22 = tether_stretch(g[3, e], g[7, e], l, s2, 1.0)
        post.strain[0, e] = e11
        post.strain[1, e] = e12
        post.strain[2, e] = e21
        post.strain[3, e] = e22
        post.tension[0, e] = C * e11 if e11 > 0.0 else 0.0
        post.tension[1, e] = C * e12 if e12 > 0.0 else 0.0
        post.tension[2, e] = C * e21 if e21 > 0.0 else 0.0
        post.tension[3, e] = C * e22 if e22 > 0.0 else 0.0
        code = stop_code((a1, a2, b, l), (r11, r12, r21, r22), (e11, e12, e21, e22), limits)
        post.stop[e] = NONFINITE if post.stop[e] == NONFINITE else code
        z = a1 / x0
        ta = 1.0 - exp(-z * z)
        z = a2 / x0
        ta += 1.0 - exp(-z * z)
        z = b / x0
        ta += 1.0 - exp(-z * z)
        post.cost[0, e] = ta / 3.0
        post.cost[1, e] = 0.0
        post.cost[2, e] = 0.0
    for k in range(m):  # effort and slew terms
        j = spec.idx[k]
        for e in range(nl):
            v = post.aclip[k, e]
            post.cost[1, e] += v * v
            mx = lanes.rate[j, e] * dt
            z = (g[j, e] - lanes.g0[j, e]) / mx
            post.cost[2, e] += z * z if mx > 0.0 else 0.0
    w_angle = spec.weights[0]
    w_effort = spec.weights[1]
    w_slew = spec.weights[2]
    for e in range(nl):
        ta = post.cost[0, e]
        te = post.cost[1, e] / m
        ts = min(post.cost[2, e] / m, 1.0)  # rounding only: |g - g0| <= rate * dt
        post.cost[1, e] = te
        post.cost[2, e] = ts
        post.reward[e] = -(w_angle * ta + w_effort * te + w_slew * ts)


@jit(nrt=False)
def observe_row(r, systems, spec, obs):
    """Scaled float32 observation of row ``r`` (state, actuator fractions and, on elliptic orbits,
    the orbit phase) into ``obs[r]``."""
    s = systems[r]
    sc = spec.obs_scale
    l_e = s.l_e
    for i in range(3):
        obs[r, i] = s.y[i] / sc[i]
    obs[r, 3] = (s.y[3] - l_e) / l_e / sc[3]
    for i in range(3):
        obs[r, 4 + i] = s.y[4 + i] / sc[4 + i]
    obs[r, 7] = s.y[7] / l_e / sc[7]
    for k in range(spec.m):
        j = spec.idx[k]
        f = (s.g[j] - s.gnom[j]) / s.scale[k]
        # the ramp never leaves the range; this only removes rounding at the ends
        if f > 1.0:
            f = 1.0
        elif f < -1.0:
            f = -1.0
        obs[r, 8 + k] = f
    if spec.phase:  # the anomaly of the observed state, k steps from perigee (store_lanes counts the step first)
        nu = s.k * spec.dt
        obs[r, 8 + spec.m] = math.cos(nu)
        obs[r, 9 + spec.m] = math.sin(nu)


@jit
def observe_rows(rows, systems, spec, obs):
    """:func:`observe_row` of the listed rows (``spec``: the one-element :data:`SPEC` array)."""
    sp = spec[0]
    for r in rows:
        observe_row(r, systems, sp, obs)


@jit(nrt=False)
def store_lanes(systems, spec, out, sel, work):
    """Per row of the tile: the new state and actuators into ``systems``, the :data:`STEP` record
    (all of it when ``spec.full_record``) and the observation (``out`` = (record, obs)), and the
    episode bookkeeping, from the tile records ``work`` = (lanes, post)."""
    record, obs = out
    lanes, post = work
    y = post.scratch[0:8]
    pw = post.scratch[8:8 + N_PARAMS]
    for e in range(sel.shape[0]):
        r = sel[e]
        s = systems[r]
        rec = record[r]
        st = post.stop[e]
        for i in range(8):
            s.y[i] = lanes.y[i, e]
            s.g[i] = post.g_end[i, e]
        rec.status = st
        if spec.full_record:
            for i in range(8):
                rec.state[i] = s.y[i]
                rec.actuator[i] = s.g[i]
                y[i] = s.y[i]
            for i in range(4):
                rec.strain[i] = post.strain[i, e]
                rec.tension[i] = post.tension[i, e]
            for i in range(N_PARAMS):
                pw[i] = s.g[i - 5] if 5 <= i < 13 else s.p[i]
            rec.jacobi = energy((s.k + 1) * spec.dt, y, pw)
            for i in range(3):
                rec.cost_terms[i] = post.cost[i, e]
        k = s.k + 1
        s.k = k
        observe_row(r, systems, spec, obs)
        rw = post.reward[e]
        if st != OK:
            rw -= spec.termination_penalty
        else:
            rw += spec.survival
        rec.reward = rw
        rec.terminated = st != OK
        rec.truncated = st == OK and k >= spec.max_steps


@jit(nrt=False)
def _ended(record):
    """Number of rows that terminated or were truncated."""
    n = 0
    for r in range(record.shape[0]):
        if record[r].terminated or record[r].truncated:
            n += 1
    return n


@jit(nrt=False)
def first_bad_row(actions):
    """Index of the first row of ``actions`` holding NaN or inf, or -1."""
    for r in range(actions.shape[0]):
        for k in range(actions.shape[1]):
            if not math.isfinite(actions[r, k]):
                return r
    return -1


@jit
def _nsub(systems):
    out = np.empty(systems.shape[0], dtype=np.int64)
    for r in range(systems.shape[0]):
        out[r] = systems[r].nsub
    return out


def _integrate_for(elliptic: bool):
    """The integration piece of :func:`step_tile`: ``integrate(lanes, nl, dt, nsub, orbit)``, where
    ``orbit`` says whether a lane of the tile is on an elliptic orbit (:func:`command_lanes`). The
    circular form holds only :data:`~twinsat_gym.dynamics.integrators.rk4_ramp`, so a circular
    env never compiles the elliptic right-hand side; it must only see rows with e = 0 (a tile with an
    elliptic row is not integrated: its rows end as non-finite, never silently on the circular model)."""
    if elliptic:
        @jit(nrt=False, variant="orbit")
        def integrate(lanes, nl, dt, nsub, orbit):
            if orbit:
                rk4_ramp_orbit(lanes, nl, dt, nsub)
            else:
                rk4_ramp(lanes, nl, dt, nsub)
    else:
        @jit(nrt=False, variant="circular")
        def integrate(lanes, nl, dt, nsub, orbit):
            if orbit:  # never with the env's bookkeeping; if it were, stop the rows rather than integrate them wrongly
                for e in range(nl):
                    lanes.y[0, e] = math.nan
                return
            rk4_ramp(lanes, nl, dt, nsub)
    return integrate


def _step_kernels_for(integrate, tag: str):
    """``(step_tile, step_rows, step_rows_parallel)`` around the integration piece ``integrate``
    (:func:`_integrate_for`), named with the variant ``tag``."""

    @jit(nrt=False, variant=tag)
    def step_tile(actions, systems, spec, out, sel, work):
        """One control step of rows ``sel`` (one tile) into ``out`` = (record, obs), with the tile
        records ``work`` = (lanes, post): the four pieces of the module docstring."""
        lanes, post = work
        nl = sel.shape[0]
        orbit = command_lanes(actions, systems, spec, sel, lanes, post)
        integrate(lanes, nl, spec.dt, systems[sel[0]].nsub, orbit)
        undo_nonfinite(lanes, post, nl)
        outcome_lanes(lanes, post, spec, nl)
        store_lanes(systems, spec, out, sel, work)

    @jit(variant=tag)
    def step_rows(actions, systems, spec, record, obs):
        """One control step of every row, on one thread: ``step_tile`` per tile of rows with equal
        substep counts (the single env is one row of this call, so each row equals it bitwise).
        ``actions`` (n, m), ``systems`` (n,) :data:`SYSTEM`, ``spec`` (1,) :data:`SPEC`, ``record`` (n,)
        :data:`STEP` and ``obs`` (n, 8 + m) float32 (out). Returns the number of rows that ended
        (terminated or truncated), or -1 - r for the first row r whose action is not finite (then
        nothing has changed)."""
        bad = first_bad_row(actions)
        if bad >= 0:
            return -1 - bad
        order, bounds = tiles(_nsub(systems))
        lanes = new_lanes()
        post = new_post()
        for t in range(bounds.shape[0] - 1):
            step_tile(actions, systems, spec[0], (record, obs), order[bounds[t]:bounds[t + 1]], (lanes[0], post[0]))
        return _ended(record)

    @jit(parallel=True, variant=tag)
    def step_rows_parallel(actions, systems, spec, record, obs):
        """``step_rows`` with the tiles distributed over threads (``prange``); same results."""
        bad = first_bad_row(actions)
        if bad >= 0:
            return -1 - bad
        order, bounds = tiles(_nsub(systems))
        for t in prange(bounds.shape[0] - 1):
            lanes = new_lanes()
            post = new_post()
            step_tile(actions, systems, spec[0], (record, obs), order[bounds[t]:bounds[t + 1]], (lanes[0], post[0]))
        return _ended(record)

    return step_tile, step_rows, step_rows_parallel


# the step kernels of circular orbits (every row has e = 0) and of any orbit, as built by the factory
step_tile, _rows, _rows_parallel = _step_kernels_for(_integrate_for(False), "circular")
step_tile_orbit, _rows_orbit, _rows_parallel_orbit = _step_kernels_for(_integrate_for(True), "orbit")


# The entry points are module-level functions that call the factory's kernels as globals: numba's
# on-disk cache keys a closure on its closure variables, which for compiled functions differ in every
# process (a closure entry point recompiled in each new process: 6 s per first step), while a module
# function's cache holds the code of every kernel it calls.
@jit
def step_rows(actions, systems, spec, record, obs):
    """One control step of every row (circular orbits, e = 0 in every row), on one thread: the
    tile step per tile of rows with equal substep counts (the single env is one row of this call, so
    each row equals it bitwise). ``actions`` (n, m), ``systems`` (n,) :data:`SYSTEM`, ``spec`` (1,)
    :data:`SPEC`, ``record`` (n,) :data:`STEP` and ``obs`` (n, 8 + m) float32 (out). Returns the
    number of rows that ended (terminated or truncated), or -1 - r for the first row r whose action
    is not finite (then nothing has changed)."""
    return _rows(actions, systems, spec, record, obs)


@jit
def step_rows_parallel(actions, systems, spec, record, obs):
    """:func:`step_rows` with the tiles distributed over threads (``prange``); same results."""
    return _rows_parallel(actions, systems, spec, record, obs)


@jit
def step_rows_orbit(actions, systems, spec, record, obs):
    """:func:`step_rows` for rows of which some may be on elliptic orbits."""
    return _rows_orbit(actions, systems, spec, record, obs)


@jit
def step_rows_parallel_orbit(actions, systems, spec, record, obs):
    """:func:`step_rows_orbit` with the tiles distributed over threads; same results."""
    return _rows_parallel_orbit(actions, systems, spec, record, obs)


_KERNELS = {False: (step_rows, step_rows_parallel), True: (step_rows_orbit, step_rows_parallel_orbit)}
#: the factory's tile steps, for composition inside kernels only (see the comment above)
COMPOSITION_ONLY = ("step_tile", "step_tile_orbit")


def step_function(elliptic: bool, parallel: bool = False):
    """The step kernel for rows of which some may be on elliptic orbits (``elliptic``; else every
    row must have e = 0): :func:`step_rows` / :func:`step_rows_parallel` or their ``_orbit`` forms.
    One kernel per orbit kind, so that circular envs (the common case) compile only the circular
    model."""
    return _KERNELS[bool(elliptic)][1 if parallel else 0]


@jit(nrt=False)
def refresh_row(r, systems, record, geo):
    """The record of a freshly reset row ``r``: state, actuators, strains, tensions and Jacobi
    integral of the new state, cost terms zero (reward, status and flags are left to the caller).
    ``geo`` = (lij, eps, lam), (4,) work arrays."""
    lij, eps, lam = geo
    s = systems[r]
    rec = record[r]
    tether_geometry(s.y, s.p, lij, eps, lam)
    for i in range(8):
        rec.state[i] = s.y[i]
        rec.actuator[i] = s.g[i]
    for i in range(4):
        rec.strain[i] = eps[i]
        rec.tension[i] = lam[i]
    rec.jacobi = energy(0.0, s.y, s.p)  # a reset row is at perigee (nu = 0)
    for i in range(3):
        rec.cost_terms[i] = 0.0


@jit(nrt=False)
def install_row(r, y0, setup, systems):
    """Start an episode in row ``r``: initial state ``y0`` (8,) and the :data:`SETUP` record
    ``setup``; step count 0."""
    s = systems[r]
    for i in range(8):
        s.y[i] = y0[i]
        s.gnom[i] = setup.gnom[i]
        s.g[i] = setup.gnom[i]
        s.rate[i] = setup.rate[i]
    for i in range(N_PARAMS):
        s.p[i] = setup.p[i]
    for i in range(MAX_ACTIONS):
        s.scale[i] = setup.scale[i]
    s.nsub = setup.nsub
    s.l_e = setup.l_e
    s.k = 0


@jit
def install_rows(rows, Y0, setup, systems):
    """:func:`install_row` for ``rows`` that share one setup (``setup``: the one-element
    :data:`SETUP` array), initial states ``Y0`` (len(rows), 8)."""
    for k in range(rows.shape[0]):
        install_row(rows[k], Y0[k], setup[0], systems)


@jit
def restart_rows(rows, Y0, setup, systems, spec, record, obs):
    """:func:`install_rows`, then the new episodes' observations into ``obs`` and
    :func:`refresh_row` into ``record``: an autoreset in one compiled call."""
    geo = (np.empty(4), np.empty(4), np.empty(4))
    for k in range(rows.shape[0]):
        r = rows[k]
        install_row(r, Y0[k], setup[0], systems)
        observe_row(r, systems, spec[0], obs)
        refresh_row(r, systems, record, geo)


@intrinsic
def _next_double(typingctx, fn, state):
    """``fn(state)`` for the integer addresses of a NumPy BitGenerator's ``next_double`` and state
    (its ``ctypes`` interface): the generator's next U[0, 1) double, advancing its state exactly as
    ``Generator.random()`` does. The addresses are arguments, not constants, so the kernels that use
    this stay cacheable."""
    sig = types.float64(types.int64, types.int64)

    def codegen(context, builder, signature, args):
        vp = ir.IntType(8).as_pointer()
        f = builder.inttoptr(args[0], ir.FunctionType(ir.DoubleType(), [vp]).as_pointer())
        return builder.call(f, [builder.inttoptr(args[1], vp)])

    return sig, codegen


@jit
def autoreset_rows(mask, rng, setup, systems, spec, record, obs):
    """Start a new episode of a fixed scenario in every row with ``mask[r]``: the equilibrium
    ``setup.q_eq`` with the three initial rates ``spec.rate_lo + spec.rate_span * u`` (u from the row's own
    generator, whose ``next_double`` function and state are at the addresses ``rng[r]``, in the order
    alpha1', alpha2', beta', as :func:`twinsat_gym.envs.core.draw_rates` draws them), l' = 0, and
    the :data:`SETUP` ``setup``; then its observation and :func:`refresh_row`. Returns the number
    of rows reset."""
    geo = (np.empty(4), np.empty(4), np.empty(4))
    y0 = np.empty(8)
    st = setup[0]
    sp = spec[0]
    count = 0
    for r in range(mask.shape[0]):
        if not mask[r]:
            continue
        count += 1
        for i in range(4):
            y0[i] = st.q_eq[i]
        for i in range(3):
            y0[4 + i] = sp.rate_lo + sp.rate_span * _next_double(rng[r, 0], rng[r, 1])
        y0[7] = 0.0
        install_row(r, y0, st, systems)
        observe_row(r, systems, sp, obs)
        refresh_row(r, systems, record, geo)
    return count


def new_record(n: int) -> np.ndarray:
    """An uninitialized :data:`STEP` record of ``n`` rows (the step kernels fill every row)."""
    return np.empty(n, dtype=STEP)


__all__ = ["MAX_ACTIONS", "POST", "SETUP", "SPEC", "STEP", "SYSTEM", "autoreset_rows", "command_lanes",
           "first_bad_row", "install_row", "install_rows", "new_post", "new_record", "observe_row", "observe_rows",
           "outcome_lanes", "refresh_row", "restart_rows", "step_function", "step_rows", "step_rows_orbit",
           "step_rows_parallel", "step_rows_parallel_orbit", "step_tile", "step_tile_orbit",
           "store_lanes", "undo_nonfinite"]
