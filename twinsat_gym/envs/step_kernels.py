"""The environment's compiled step: actions -> actuator commands -> integration -> step record ->
observation, reward and stop tests, for rows of systems (the single env is one row).

One control step is :func:`step_rows` (or :func:`step_rows_parallel`, the same over threads): it
checks the actions, cuts the rows into tiles (:func:`~twinsat_gym.dynamics.integrators.tile_bounds`:
at most TILE rows with equal substep counts) and runs :func:`step_tile` on each, which is five named
calls:

1. :func:`command_lanes` -- clip the actions, turn them into the commanded actuator geometry and
   load the rows into the integrator's lanes (:data:`~twinsat_gym.dynamics.lanes.LANES`);
2. :func:`~twinsat_gym.dynamics.integrators.rk4_lanes` -- the vectorized RK4 of the model under
   the actuator ramp (on elliptic orbits with the orbit factors of every stage);
3. :func:`undo_nonfinite` -- a lane whose state went non-finite gets its step undone;
4. :func:`outcome_lanes` -- vectorized over the tile like the RK4: the actuators at the step's end,
   strains, tensions, the stop code (:func:`~twinsat_gym.dynamics.integrators.stop_code`, the
   integrators' own test) and the cost terms and reward, into the :data:`POST` record;
5. :func:`store_lanes` -- per row: the new state, the step record (:data:`STEP`, the named per-step
   record the env's ``info`` is read from), the observation (:func:`observe_row`) and the episode
   bookkeeping.

Every kernel takes a handful of arguments, each a named record type (numpy structured dtypes,
which numba compiles to fields at constant offsets): :data:`SYSTEM` (one row per system: state
and episode setup), :data:`SPEC` (the environment's constant configuration, one element),
:data:`STEP` (one row per system: what the step produced), :data:`SETUP` (one parameter set's
episode setup, one element), plus the float32 observation array; a tile's work space is two
records, the integrator's :data:`~twinsat_gym.dynamics.lanes.LANES` and :data:`POST`.
The kernels behind a reset are :func:`start_rows` (rows with given initial states) and
:func:`autoreset_rows` (the vector env's compiled autoreset).
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import prange, types
from numba.extending import intrinsic

from ..dynamics.inputs import ramp_lanes
from ..dynamics.integrators import NONFINITE, OK, TETHER_BREAK, TUMBLING, rk4_lanes, stop_code, tile_bounds
from ..dynamics.kernel import CIRCULAR, energy, tether_geometry
from ..dynamics.lanes import LANES, TILE
from ..dynamics.vecmath import exp, sincos
from ..jit import jit
from ..params import N_PARAMS, P_A, P_C, P_CD, P_E, P_L0
from ..tether import tether_rate, tether_stretch, tether_tension

#: most actuated geometry entries (the action dimension of ``length+offset``)
MAX_ACTIONS = 8

#: One system (a row of the batch; the single env has one): ``y`` the state, ``p`` the parameter
#: vector (nominal geometry), ``g`` the actuator geometry now ``[a11..a22, l110..l220]``, ``gnom`` the
#: nominal geometry, ``scale`` the physical deviation per unit action (first m entries), ``rate`` the
#: slew limits per rad of theta, ``nsub`` the RK4 substeps, ``l_e`` the equilibrium separation, ``k``
#: the steps taken in the episode, ``max_tension`` the tethers' rated tension (units of
#: m2 L_ref Omega^2; inf when the parameters give none).
SYSTEM = np.dtype([("y", np.float64, 8), ("p", np.float64, N_PARAMS), ("g", np.float64, 8), ("gnom", np.float64, 8),
                   ("scale", np.float64, MAX_ACTIONS), ("rate", np.float64, 8), ("nsub", np.int64),
                   ("l_e", np.float64), ("k", np.int64), ("max_tension", np.float64)], align=True)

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
#: ``nsub``, ``l_e``, ``max_tension`` as in :data:`SYSTEM`, and ``q_eq`` the equilibrium (alpha1,
#: alpha2, beta, l).
SETUP = np.dtype([("p", np.float64, N_PARAMS), ("gnom", np.float64, 8), ("scale", np.float64, MAX_ACTIONS),
                  ("rate", np.float64, 8), ("nsub", np.int64), ("l_e", np.float64), ("q_eq", np.float64, 4),
                  ("max_tension", np.float64)], align=True)

#: The post-step of a tile's lanes, a record (fields (rows, TILE)) like the integrator's
#: :data:`~twinsat_gym.dynamics.lanes.LANES`: ``aclip`` the clipped actions (m rows), ``yprev`` the
#: states at the step's start, ``strain``, ``tension`` (4 each), ``max_tension`` (TILE,) the rows'
#: rated tensions, ``stop`` (TILE,) the stop codes,
#: ``cost`` the three cost terms, ``reward`` (TILE,) minus the weighted cost, ``scratch``
#: (8 + N_PARAMS,) work space for the Jacobi integral. (The actuators at the step's end are the
#: geometry rows of the lanes' ``par``.)
POST = np.dtype([("aclip", np.float64, (MAX_ACTIONS, TILE)), ("yprev", np.float64, (8, TILE)),
                 ("strain", np.float64, (4, TILE)), ("tension", np.float64, (4, TILE)),
                 ("max_tension", np.float64, (TILE,)), ("stop", np.int64, (TILE,)), ("cost", np.float64, (3, TILE)),
                 ("reward", np.float64, (TILE,)),
                 ("scratch", np.float64, (8 + N_PARAMS,))], align=True)


@jit(nrt=False, internal=True)
def command_lanes(actions, systems, spec, sel, lanes, post):
    """Load rows ``sel`` (one tile) into lanes 0..len(sel)-1 with their actuator commands.

    Parameters
    ----------
    actions : (n, m) float32 or float64
        Finite actions (checked by :func:`step_rows`); entry ``idx[k]`` of a row's command is
        ``gnom + scale[k] * clip(a_k, -1, 1)``.
    systems : (n,) SYSTEM
        The rows.
    spec : SPEC record
        The configuration.
    sel : (nl,) int64
        The tile's rows.
    lanes : LANES record
        Out: state, parameter vector, the ramp from the geometry now (``g0``) toward the command
        (``gcmd``) at the slew limit, the true anomaly at the step's start (nu = k dt) and, on a
        circular tile, the orbit factors :data:`~twinsat_gym.dynamics.kernel.CIRCULAR`.
    post : POST record
        Out: the clipped actions, the states at the step's start and the rows' rated tensions.

    Returns
    -------
    bool
        Whether a row of the tile is on an elliptic orbit.
    """
    elliptic = False
    for e in range(sel.shape[0]):
        s = systems[sel[e]]
        post.max_tension[e] = s.max_tension
        for i in range(8):
            g = s.g[i]
            lanes.g0[i, e] = g
            lanes.gcmd[i, e] = g
            lanes.rate[i, e] = s.rate[i]
            lanes.y[i, e] = s.y[i]
            post.yprev[i, e] = s.y[i]
        for i in range(N_PARAMS):
            lanes.par[i, e] = s.p[i]
        lanes.nu[0, e] = s.k * spec.dt
        elliptic = elliptic or s.p[P_E] != 0.0
        for k in range(spec.m):
            v = actions[sel[e], k]
            if v > 1.0:
                v = 1.0
            elif v < -1.0:
                v = -1.0
            post.aclip[k, e] = v
            j = spec.idx[k]
            lanes.gcmd[j, e] = s.gnom[j] + s.scale[k] * v
    if not elliptic:
        psi, ik, w = CIRCULAR
        for e in range(sel.shape[0]):
            lanes.orb[0, e] = psi
            lanes.orb[1, e] = ik
            lanes.orb[2, e] = w
    return elliptic


@jit(nrt=False, internal=True)
def undo_nonfinite(lanes, post, nl):
    """Undo the step of every lane whose state went non-finite, so that no NaN is handed out.

    Parameters
    ----------
    lanes : LANES record
        The integrated tile; a non-finite lane's state and commanded actuators go back to the
        step's start.
    post : POST record
        Out: ``stop`` is NONFINITE for those lanes and OK for the others (which
        :func:`outcome_lanes` then sets).
    nl : int
        Lanes in use.
    """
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


@jit(nrt=False, internal=True)
def outcome_lanes(lanes, post, spec, nl):
    """The post-step of the lanes of an integrated tile, as loops over lanes that LLVM vectorizes.

    Parameters
    ----------
    lanes : LANES record
        The integrated tile; the geometry rows of its ``par`` get the actuators at the step's end
        (the input ramp at ``dt``).
    post : POST record
        Out: strains, tensions (:func:`~twinsat_gym.tether.tether_stretch`,
        :func:`~twinsat_gym.tether.tether_tension` with the damping), the stop code
        (:func:`~twinsat_gym.dynamics.integrators.stop_code`, for lanes not already NONFINITE;
        a tension above the row's ``max_tension`` is a tether break too),
        the cost terms and minus the weighted cost. The vectorizable sin and exp of
        :mod:`~twinsat_gym.dynamics.vecmath` (within 1 ulp of libm) are used; tests compare with
        the scalar functions.
    spec : SPEC record
        The configuration.
    nl : int
        Lanes in use.
    """
    dt = spec.dt
    x0 = spec.angle_scale
    m = spec.m
    limits = (spec.limits[0], spec.limits[1], spec.limits[2])
    y = lanes.y
    g = lanes.par
    ramp_lanes(lanes, dt, nl)  # the ramp the integrator applied, at its end
    for e in range(nl):
        a1 = y[0, e]
        a2 = y[1, e]
        b = y[2, e]
        l = y[3, e]
        C = g[P_C, e]
        cd = g[P_CD, e]
        s1, c1 = sincos(a1 - b)
        s2, c2 = sincos(a2 - b)
        r11, e11 = tether_stretch(g[P_A, e], g[P_L0, e], l, s1, -1.0)
        r12, e12 = tether_stretch(g[P_A + 1, e], g[P_L0 + 1, e], l, s1, 1.0)
        r21, e21 = tether_stretch(g[P_A + 2, e], g[P_L0 + 2, e], l, s2, -1.0)
        r22, e22 = tether_stretch(g[P_A + 3, e], g[P_L0 + 3, e], l, s2, 1.0)
        post.strain[0, e] = e11
        post.strain[1, e] = e12
        post.strain[2, e] = e21
        post.strain[3, e] = e22
        dl = y[7, e]
        dp1 = y[4, e] - y[6, e]
        dp2 = y[5, e] - y[6, e]
        # the strain rates, read only where the damping is not 0 (tether_tension)
        t11 = tether_tension(C, e11, cd, tether_rate(g[P_A, e], l, r11, s1, c1, -1.0, dl, dp1) / g[P_L0, e])
        t12 = tether_tension(C, e12, cd, tether_rate(g[P_A + 1, e], l, r12, s1, c1, 1.0, dl, dp1) / g[P_L0 + 1, e])
        t21 = tether_tension(C, e21, cd, tether_rate(g[P_A + 2, e], l, r21, s2, c2, -1.0, dl, dp2) / g[P_L0 + 2, e])
        t22 = tether_tension(C, e22, cd, tether_rate(g[P_A + 3, e], l, r22, s2, c2, 1.0, dl, dp2) / g[P_L0 + 3, e])
        post.tension[0, e] = t11
        post.tension[1, e] = t12
        post.tension[2, e] = t21
        post.tension[3, e] = t22
        code = stop_code((a1, a2, b, l), (r11, r12, r21, r22), (e11, e12, e21, e22), limits)
        tmax = post.max_tension[e]
        over = (t11 > tmax) | (t12 > tmax) | (t21 > tmax) | (t22 > tmax)
        code = TETHER_BREAK if (over & (code != TUMBLING)) else code  # stop_code's order: tumbling first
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
            z = (g[P_A + j, e] - lanes.g0[j, e]) / mx
            post.cost[2, e] += z * z if mx > 0.0 else 0.0
    w_angle = spec.weights[0]
    w_effort = spec.weights[1]
    w_slew = spec.weights[2]
    for e in range(nl):
        ta = post.cost[0, e]
        te = post.cost[1, e] / m
        ts = post.cost[2, e] / m
        ts = 1.0 if 1.0 < ts else ts  # min(., 1): rounding only, |g - g0| <= rate * dt
        post.cost[1, e] = te
        post.cost[2, e] = ts
        post.reward[e] = -(w_angle * ta + w_effort * te + w_slew * ts)


@jit(nrt=False, internal=True)
def observe_row(r, systems, spec, obs):
    """Scaled float32 observation of one row.

    Parameters
    ----------
    r : int
        The row.
    systems : (n,) SYSTEM
        The rows.
    spec : SPEC record
        The configuration (its ``obs_scale``, actuated entries and ``phase``).
    obs : (n, obs_dim) float32
        Out: ``obs[r]`` gets the scaled state, the actuator fractions in [-1, 1] and, on elliptic
        orbits, the orbit phase (cos nu, sin nu), all dimensionless.
    """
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
    """:func:`observe_row` of the listed rows.

    Parameters
    ----------
    rows : (k,) int64
        The rows to observe.
    systems : (n,) SYSTEM
        The rows.
    spec : (1,) SPEC
        The configuration.
    obs : (n, obs_dim) float32
        Out: the observations of ``rows``.
    """
    sp = spec[0]
    for r in rows:
        observe_row(r, systems, sp, obs)


@jit(nrt=False, internal=True)
def store_lanes(systems, spec, record, obs, sel, lanes, post):
    """Store a stepped tile's results per row, with the episode bookkeeping.

    Parameters
    ----------
    systems : (n,) SYSTEM
        Out: the new state and actuators of the tile's rows, their step count + 1.
    spec : SPEC record
        The configuration.
    record : (n,) STEP
        Out: the step record of the tile's rows (all of it when ``spec.full_record``, else the
        reward, flags and status): reward = survival - cost, or -cost - termination penalty on a
        terminating step; truncated at ``spec.max_steps``.
    obs : (n, obs_dim) float32
        Out: the observations (:func:`observe_row`).
    sel : (nl,) int64
        The tile's rows.
    lanes : LANES record
        The integrated tile.
    post : POST record
        Its post-step (:func:`outcome_lanes`).
    """
    y = post.scratch[0:8]
    pw = post.scratch[8:8 + N_PARAMS]
    for e in range(sel.shape[0]):
        r = sel[e]
        s = systems[r]
        rec = record[r]
        st = post.stop[e]
        for i in range(8):
            s.y[i] = lanes.y[i, e]
            s.g[i] = lanes.par[P_A + i, e]
        rec.status = st
        if spec.full_record:
            for i in range(8):
                rec.state[i] = s.y[i]
                rec.actuator[i] = s.g[i]
                y[i] = s.y[i]
            for i in range(4):
                rec.strain[i] = post.strain[i, e]
                rec.tension[i] = post.tension[i, e]
            for i in range(N_PARAMS):  # the row's parameters with the actuators now
                pw[i] = lanes.par[i, e]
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


@jit(splice=True)
def step_tile(actions, systems, spec, record, obs, sel, lanes, post):
    """One control step of one tile of rows (equal substep counts): the five calls of the module
    docstring.

    Parameters
    ----------
    actions, systems, record, obs
        As for :func:`step_rows`.
    spec : SPEC record
        The configuration (one element, not the array).
    sel : (nl,) int64
        The tile's rows, at most TILE.
    lanes : LANES record
        Work space: the integrator's lanes.
    post : POST record
        Work space: the post-step.
    """
    nl = sel.shape[0]
    elliptic = command_lanes(actions, systems, spec, sel, lanes, post)
    rk4_lanes(lanes, nl, spec.dt, systems[sel[0]].nsub, elliptic)
    undo_nonfinite(lanes, post, nl)
    outcome_lanes(lanes, post, spec, nl)
    store_lanes(systems, spec, record, obs, sel, lanes, post)


@jit(splice=True)
def first_bad_row(actions):
    """The first row of a batch of actions that holds NaN or inf (both env kernels refuse it).

    Parameters
    ----------
    actions : (n, m) float64
        Actions, one row per system.

    Returns
    -------
    int
        Its index, or -1 when every entry is finite.
    """
    for r in range(actions.shape[0]):
        for k in range(actions.shape[1]):
            if not math.isfinite(actions[r, k]):
                return r
    return -1


@jit(splice=True)
def _tile_bounds(systems, order):
    """The tiles of the rows in ``order`` (:func:`~twinsat_gym.dynamics.integrators.tile_bounds`):
    returns their number and their bounds in ``order``."""
    n = order.shape[0]
    keys = np.empty(n, dtype=np.int64)
    for i in range(n):
        keys[i] = systems[order[i]].nsub
    bounds = np.empty(n + 1, dtype=np.int64)
    return tile_bounds(keys, bounds), bounds


@jit(splice=True)
def count_ended(record):
    """Number of rows of a step record that terminated or were truncated (both env kernels).

    Parameters
    ----------
    record : (n,) STEP or STEP3D
        The step's record.

    Returns
    -------
    int
    """
    n = 0
    for r in range(record.shape[0]):
        if record[r].terminated or record[r].truncated:
            n += 1
    return n


@jit
def step_rows(actions, systems, spec, record, obs, order):
    """One control step of every row, on one thread.

    Parameters
    ----------
    actions : (n, m) float32 or float64
        The actions, C-contiguous.
    systems : (n,) SYSTEM
        The rows, advanced in place.
    spec : (1,) SPEC
        The configuration.
    record : (n,) STEP
        Out: what the step produced.
    obs : (n, obs_dim) float32
        Out: the observations.
    order : (n,) int64
        The rows in tile order (:func:`~twinsat_gym.dynamics.integrators.tile_order` of their
        substep counts): tiles are cut from it where the count changes, so any permutation of the
        rows gives correct results, this one the fullest tiles.

    Returns
    -------
    int
        The number of rows that ended (terminated or truncated), or -1 - r for the first row r
        whose action is not finite (then nothing has changed). :func:`step_tile` runs per tile of
        rows with equal substep counts; the single env is one row of this call, so each row of a
        batch equals it bit for bit.
    """
    bad = first_bad_row(actions)
    if bad >= 0:
        return -1 - bad
    nt, bounds = _tile_bounds(systems, order)
    lanes = np.empty(1, dtype=LANES)
    post = np.empty(1, dtype=POST)
    for t in range(nt):
        step_tile(actions, systems, spec[0], record, obs, order[bounds[t]:bounds[t + 1]], lanes[0], post[0])
    return count_ended(record)


@jit(parallel=True)
def step_rows_parallel(actions, systems, spec, record, obs, order):
    """:func:`step_rows` with the tiles distributed over threads (``prange``); same results.

    Parameters
    ----------
    actions, systems, spec, record, obs, order
        As for :func:`step_rows`.

    Returns
    -------
    int
        As for :func:`step_rows`: the number of rows that ended, or -1 - r for the first row r
        whose action is not finite.
    """
    bad = first_bad_row(actions)
    if bad >= 0:
        return -1 - bad
    nt, bounds = _tile_bounds(systems, order)
    for t in prange(nt):
        _tile_task(actions, systems, spec[0], record, obs, order[bounds[t]:bounds[t + 1]])
    return count_ended(record)


@jit(internal=True)
def _tile_task(actions, systems, spec, record, obs, sel):
    """One tile of :func:`step_rows_parallel`: its own work records and :func:`step_tile`, as a
    function of its own (numba's parallel loop runs a call faster than the same code spliced in)."""
    lanes = np.empty(1, dtype=LANES)
    post = np.empty(1, dtype=POST)
    step_tile(actions, systems, spec, record, obs, sel, lanes[0], post[0])


@jit(nrt=False, internal=True)
def refresh_row(r, systems, record, lij, eps, lam):
    """The step record of a freshly reset row.

    Parameters
    ----------
    r : int
        The row.
    systems : (n,) SYSTEM
        The rows.
    record : (n,) STEP
        Out: ``record[r]`` gets the state, actuators, strains, tensions (m2 L_ref Omega^2) and
        Jacobi integral of the new state, cost terms zero; reward, status and flags are left to
        the caller.
    lij, eps, lam : (4,) float64
        Work arrays.
    """
    s = systems[r]
    rec = record[r]
    y = s.y[:]  # plain arrays, as everywhere else (a record's own field type would compile the callees again)
    p = s.p[:]
    tether_geometry(y, p, lij, eps, lam)
    for i in range(8):
        rec.state[i] = s.y[i]
        rec.actuator[i] = s.g[i]
    for i in range(4):
        rec.strain[i] = eps[i]
        rec.tension[i] = lam[i]
    rec.jacobi = energy(0.0, y, p)  # a reset row is at perigee (nu = 0)
    for i in range(3):
        rec.cost_terms[i] = 0.0


@jit(nrt=False, internal=True)
def install_row(r, y0, setup, systems):
    """Start an episode in one row (step count 0).

    Parameters
    ----------
    r : int
        The row.
    y0 : (8,) float64
        Initial state (alpha1, alpha2, beta in rad, l in L_ref, then their rates per rad of theta).
    setup : SETUP record
        The episode setup (one element, not the array).
    systems : (n,) SYSTEM
        Out: row ``r``.
    """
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
    s.max_tension = setup.max_tension
    s.k = 0


@jit
def start_rows(rows, Y0, setup, systems, spec, record, obs):
    """Start an episode in each of the given rows, in one compiled call.

    Parameters
    ----------
    rows : (k,) int64
        The rows.
    Y0 : (k, 8) float64
        Their initial states (as for :func:`install_row`).
    setup : (1,) SETUP
        The one parameter set's episode setup.
    systems : (n,) SYSTEM
        Out: the rows (:func:`install_row`).
    spec : (1,) SPEC
        The configuration.
    record : (n,) STEP
        Out: the rows' records (:func:`refresh_row`).
    obs : (n, obs_dim) float32
        Out: the rows' observations.
    """
    lij = np.empty(4)
    eps = np.empty(4)
    lam = np.empty(4)
    for k in range(rows.shape[0]):
        r = rows[k]
        install_row(r, Y0[k], setup[0], systems)
        observe_row(r, systems, spec[0], obs)
        refresh_row(r, systems, record, lij, eps, lam)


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
    """Start a new episode of a fixed scenario in every masked row (the vector env's autoreset).

    The new state is the equilibrium ``setup.q_eq`` with the three initial rates
    ``spec.rate_lo + spec.rate_span * u`` (per rad of theta; u from the row's own generator, in the
    order alpha1', alpha2', beta', as :func:`twinsat_gym.envs.config.draw_rates` draws them) and
    l' = 0; then its observation and :func:`refresh_row`.

    Parameters
    ----------
    mask : (n,) bool
        The rows to reset.
    rng : (n, 2) int64
        Per row, the addresses of its NumPy BitGenerator's ``next_double`` function and state
        (its ``ctypes`` interface).
    setup : (1,) SETUP
        The scenario's episode setup.
    systems : (n,) SYSTEM
        Out: the reset rows.
    spec : (1,) SPEC
        The configuration.
    record : (n,) STEP
        Out: the reset rows' records.
    obs : (n, obs_dim) float32
        Out: the reset rows' observations.

    Returns
    -------
    int
        The number of rows reset.
    """
    lij = np.empty(4)
    eps = np.empty(4)
    lam = np.empty(4)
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
        refresh_row(r, systems, record, lij, eps, lam)
    return count


def new_record(n: int) -> np.ndarray:
    """An uninitialized step record (the step kernels fill every row).

    Parameters
    ----------
    n : int
        Rows.

    Returns
    -------
    (n,) STEP
    """
    return np.empty(n, dtype=STEP)


__all__ = ["MAX_ACTIONS", "POST", "SETUP", "SPEC", "STEP", "SYSTEM", "autoreset_rows", "command_lanes", "count_ended",
           "first_bad_row", "install_row", "new_record", "observe_row", "observe_rows", "outcome_lanes", "refresh_row",
           "start_rows", "step_rows", "step_rows_parallel", "step_tile", "store_lanes", "undo_nonfinite"]
