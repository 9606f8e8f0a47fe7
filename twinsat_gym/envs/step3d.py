"""The compiled step of ``TwinSat3D-v0``: actions -> actuator commands -> RK4 of the spatial
model (:func:`twinsat_gym.spatial.rk4.rk4_ramp`) -> stop tests, reward, step record and
observation, for rows of systems (the single env is one row).

Every kernel takes named record types (numpy structured dtypes): :data:`SYSTEM3D` (one row per
system), :data:`SPEC3D` (the environment's constant configuration, one element) and
:data:`STEP3D` (what one step produced, one row per system), plus the float32 observation array.
:func:`step_rows3d` runs the rows on one thread, :func:`step_rows3d_parallel` over numba's
threads; each row's arithmetic is the same in both, so a row of a batch equals the single
environment bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ..dynamics.integrators import COLLISION, NONFINITE, OK, TETHER_BREAK, TUMBLING
from ..jit import jit
from ..spatial.model import NQ, NSTATE, energy, tether_state
from ..spatial.params import N_PARAMS, P_L0
from ..spatial.rk4 import rk4_ramp
from .step_kernels import count_ended, first_bad_row

#: most actuated entries (the action dimension of ``length+offset``)
MAX_ACTIONS = 8
#: the attitude angles among the coordinates (all but l): alpha1, alpha2, beta, roll1, yaw1, roll2, yaw2, gamma
ANGLES = (0, 1, 2, 4, 5, 6, 7, 8)
#: the in-plane (pitch) angles and the out-of-plane ones, for the two angle costs
PITCH_ANGLES = (0, 1, 2)
OUT_OF_PLANE_ANGLES = (4, 5, 6, 7, 8)

#: One system: ``y`` the state (coordinates then rates), ``p`` the parameter vector with the
#: actuators now, ``pnom`` the nominal one, ``scale`` the physical deviation per unit action (first
#: m entries, L_ref), ``rate`` the slew limits (L_ref per rad of theta), ``nsub`` the RK4 substeps,
#: ``q_eq`` the equilibrium coordinates, ``l_e`` the equilibrium separation (L_ref), ``k`` the steps
#: taken in the episode.
SYSTEM3D = np.dtype([("y", np.float64, NSTATE), ("p", np.float64, N_PARAMS), ("pnom", np.float64, N_PARAMS),
                     ("scale", np.float64, MAX_ACTIONS), ("rate", np.float64, MAX_ACTIONS), ("nsub", np.int64),
                     ("q_eq", np.float64, NQ), ("l_e", np.float64), ("k", np.int64)], align=True)

#: The configuration: ``m`` actions, ``idx`` the actuated entries of the parameter vector (first
#: m), ``dt`` the control step (rad of theta), ``max_steps`` (truncation), ``limits`` (angle limit
#: in rad, max strain, min separation in L_ref), ``weights`` the normalized cost weights (pitch,
#: roll_yaw, effort, slew), ``angle_scale`` (rad), ``survival`` and ``termination_penalty``
#: (reward units), ``obs_scale`` the scales of the 18 state entries of the observation.
SPEC3D = np.dtype([("m", np.int64), ("idx", np.int64, MAX_ACTIONS), ("dt", np.float64), ("max_steps", np.int64),
                   ("limits", np.float64, 3), ("weights", np.float64, 4), ("angle_scale", np.float64),
                   ("survival", np.float64), ("termination_penalty", np.float64),
                   ("obs_scale", np.float64, NSTATE)], align=True)

#: What a step produced: ``reward``, ``terminated``, ``truncated``, ``status`` (stop code),
#: ``state`` (18), ``strain`` and ``tension`` (order 11, 12, 21, 22; tension in units of
#: m2 L_ref Omega^2), ``actuator`` the actuated entries now (first m, L_ref), ``jacobi`` the energy
#: function, ``cost_terms`` (pitch, roll_yaw, effort, slew), each in [0, 1].
STEP3D = np.dtype([("reward", np.float64), ("terminated", np.bool_), ("truncated", np.bool_), ("status", np.int64),
                   ("state", np.float64, NSTATE), ("strain", np.float64, 4), ("tension", np.float64, 4),
                   ("actuator", np.float64, MAX_ACTIONS), ("jacobi", np.float64), ("cost_terms", np.float64, 4)],
                  align=True)


@jit(internal=True)
def stop_code3d(y, p, limits, lij, lam):
    """The stop test of a state: tumbling, tether break, collision, in this order.

    Parameters
    ----------
    y : (18,) float64
        State.
    p : (N_PARAMS,) float64
        Parameters with the actuators now.
    limits : (3,) float64
        Angle limit (rad) on every attitude angle, max strain, min separation (L_ref).
    lij, lam : (4,) float64
        Out: stretched lengths (L_ref) and tensions.

    Returns
    -------
    int
        A status code of :mod:`twinsat_gym.dynamics.integrators` (OK when none).
    """
    tether_state(y, p, lij, lam)
    tumble = False
    for i in ANGLES:
        tumble = tumble or abs(y[i]) > limits[0]
    brk = False
    col = y[3] <= limits[2] or y[3] <= 0.0
    for k in range(4):
        brk = brk or lij[k] / p[P_L0 + k] - 1.0 > limits[1]
        col = col or lij[k] <= 1e-12
    return TUMBLING if tumble else (TETHER_BREAK if brk else (COLLISION if col else OK))


@jit
def check_state3d(y, p, limits):
    """:func:`stop_code3d` of a state, from Python.

    Parameters
    ----------
    y : (18,) float64
        State.
    p : (N_PARAMS,) float64
        Parameter vector.
    limits : (3,) float64
        Angle limit (rad), max strain, min separation (L_ref).

    Returns
    -------
    int
        The status code (OK when none).
    """
    lij = np.empty(4)
    lam = np.empty(4)
    return stop_code3d(y, p, limits, lij, lam)


@jit(internal=True)
def observe_row3d(r, systems, spec, obs):
    """Scaled float32 observation of one row.

    Parameters
    ----------
    r : int
        The row.
    systems : (n,) SYSTEM3D
        The rows.
    spec : SPEC3D record
        The configuration.
    obs : (n, 18 + m) float32
        Out: ``obs[r]``: the coordinates' deviations from the equilibrium and the rates, each over
        its scale ((l - l_e)/l_e and l'/l_e for the separation), then the actuator deviations as
        fractions of their ranges.
    """
    s = systems[r]
    sc = spec.obs_scale
    l_e = s.l_e
    for i in range(NQ):
        obs[r, i] = (s.y[i] - s.q_eq[i]) / sc[i]
        obs[r, NQ + i] = s.y[NQ + i] / sc[NQ + i]
    obs[r, 3] = (s.y[3] - l_e) / l_e / sc[3]
    obs[r, NQ + 3] = s.y[NQ + 3] / l_e / sc[NQ + 3]
    for k in range(spec.m):
        j = spec.idx[k]
        f = (s.p[j] - s.pnom[j]) / s.scale[k]
        if f > 1.0:  # the ramp never leaves the range; this only removes rounding at the ends
            f = 1.0
        elif f < -1.0:
            f = -1.0
        obs[r, NSTATE + k] = f


@jit(internal=True)
def refresh_row3d(r, systems, spec, record):
    """The step record of a freshly reset row (state, tethers, energy; reward 0, cost terms 0).

    Parameters
    ----------
    r : int
        The row.
    systems : (n,) SYSTEM3D
        The rows.
    spec : SPEC3D record
        The configuration.
    record : (n,) STEP3D
        Out: ``record[r]``.
    """
    s = systems[r]
    rec = record[r]
    lij = np.empty(4)
    lam = np.empty(4)
    y = s.y[:]
    p = s.p[:]
    tether_state(y, p, lij, lam)
    for i in range(NSTATE):
        rec.state[i] = y[i]
    for k in range(4):
        rec.strain[k] = lij[k] / p[P_L0 + k] - 1.0
        rec.tension[k] = lam[k]
    for k in range(MAX_ACTIONS):
        rec.actuator[k] = p[spec.idx[k]] if k < spec.m else 0.0
    for k in range(4):
        rec.cost_terms[k] = 0.0
    rec.jacobi = energy(s.k * spec.dt, y, p)
    rec.reward = 0.0
    rec.terminated = False
    rec.truncated = False
    rec.status = OK


@jit(internal=True)
def step_row3d(r, actions, systems, spec, record, obs):
    """One control step of one row.

    Parameters
    ----------
    r : int
        The row.
    actions : (n, m) float64
        Finite actions, clipped here to [-1, 1]; command k is ``pnom[idx[k]] + scale[k] a_k``.
    systems : (n,) SYSTEM3D
        The rows; row ``r`` is advanced (a step whose state goes non-finite is undone).
    spec : SPEC3D record
        The configuration.
    record : (n,) STEP3D
        Out: ``record[r]``: reward = survival - cost (or -cost - termination_penalty on a
        terminating step), cost = weighted mean of the four cost terms, flags and status.
    obs : (n, 18 + m) float32
        Out: ``obs[r]``.
    """
    s = systems[r]
    rec = record[r]
    m = spec.m
    idx = spec.idx[:m]
    dt = spec.dt
    aclip = np.empty(m)
    cmd = np.empty(m)
    rate = np.empty(m)
    for k in range(m):
        v = actions[r, k]
        v = 1.0 if v > 1.0 else (-1.0 if v < -1.0 else v)
        aclip[k] = v
        cmd[k] = s.pnom[idx[k]] + s.scale[k] * v
        rate[k] = s.rate[k]
    y = s.y.copy()
    p0 = s.p.copy()
    p = np.empty(N_PARAMS)
    rk4_ramp(y, p0, idx, cmd, rate, s.k * dt, dt, s.nsub, p)
    finite = True
    for i in range(NSTATE):
        finite = finite and math.isfinite(y[i])
    lij = np.empty(4)
    lam = np.empty(4)
    if finite:
        st = stop_code3d(y, p, spec.limits, lij, lam)
    else:  # undo the step: never hand out NaN
        st = NONFINITE
        y[:] = s.y
        p[:] = p0
        tether_state(y, p, lij, lam)
    # the cost terms
    x0 = spec.angle_scale
    cp = 0.0
    for i in PITCH_ANGLES:
        z = y[i] / x0
        cp += 1.0 - math.exp(-z * z)
    co = 0.0
    for i in OUT_OF_PLANE_ANGLES:
        z = y[i] / x0
        co += 1.0 - math.exp(-z * z)
    ce = 0.0
    cs = 0.0
    for k in range(m):
        ce += aclip[k] * aclip[k]
        mx = rate[k] * dt
        z = (p[idx[k]] - p0[idx[k]]) / mx
        cs += z * z
    cp /= len(PITCH_ANGLES)
    co /= len(OUT_OF_PLANE_ANGLES)
    ce /= m
    cs = min(cs / m, 1.0)  # rounding only: |p - p0| <= rate dt
    w = spec.weights
    cost = w[0] * cp + w[1] * co + w[2] * ce + w[3] * cs
    for i in range(NSTATE):
        s.y[i] = y[i]
        rec.state[i] = y[i]
    for j in range(N_PARAMS):
        s.p[j] = p[j]
    for k in range(4):
        rec.strain[k] = lij[k] / p[P_L0 + k] - 1.0
        rec.tension[k] = lam[k]
    for k in range(MAX_ACTIONS):
        rec.actuator[k] = p[spec.idx[k]] if k < m else 0.0
    rec.cost_terms[0] = cp
    rec.cost_terms[1] = co
    rec.cost_terms[2] = ce
    rec.cost_terms[3] = cs
    s.k += 1
    rec.jacobi = energy(s.k * dt, y, p)
    rec.status = st
    rec.terminated = st != OK
    rec.truncated = st == OK and s.k >= spec.max_steps
    rec.reward = -cost - spec.termination_penalty if st != OK else spec.survival - cost
    observe_row3d(r, systems, spec, obs)


@jit
def step_rows3d(actions, systems, spec, record, obs):
    """One control step of every row, on one thread.

    Parameters
    ----------
    actions : (n, m) float64
        The actions, C-contiguous.
    systems : (n,) SYSTEM3D
        The rows, advanced in place.
    spec : (1,) SPEC3D
        The configuration.
    record : (n,) STEP3D
        Out: what the step produced.
    obs : (n, 18 + m) float32
        Out: the observations.

    Returns
    -------
    int
        The number of rows that ended, or -1 - r for the first row r whose action is not finite
        (then nothing has changed).
    """
    bad = first_bad_row(actions)
    if bad >= 0:
        return -1 - bad
    sp = spec[0]
    for r in range(systems.shape[0]):
        step_row3d(r, actions, systems, sp, record, obs)
    return count_ended(record)


@jit(parallel=True)
def step_rows3d_parallel(actions, systems, spec, record, obs):
    """:func:`step_rows3d` with the rows spread over numba's threads; the same results.

    Parameters
    ----------
    actions, systems, spec, record, obs
        As for :func:`step_rows3d`.

    Returns
    -------
    int
        As for :func:`step_rows3d`.
    """
    bad = first_bad_row(actions)
    if bad >= 0:
        return -1 - bad
    for r in prange(systems.shape[0]):
        step_row3d(r, actions, systems, spec[0], record, obs)
    return count_ended(record)


@jit
def start_rows3d(rows, Y0, systems, spec, record, obs):
    """Start an episode in each of the given rows (their setup fields already installed).

    Parameters
    ----------
    rows : (k,) int64
        The rows.
    Y0 : (k, 18) float64
        Their initial states.
    systems : (n,) SYSTEM3D
        Out: state and step count (0) of the rows; their actuators back at nominal.
    spec : (1,) SPEC3D
        The configuration.
    record : (n,) STEP3D
        Out: the rows' records (:func:`refresh_row3d`).
    obs : (n, 18 + m) float32
        Out: the rows' observations.
    """
    sp = spec[0]
    for k in range(rows.shape[0]):
        r = rows[k]
        s = systems[r]
        for i in range(NSTATE):
            s.y[i] = Y0[k, i]
        for j in range(N_PARAMS):
            s.p[j] = s.pnom[j]
        s.k = 0
        observe_row3d(r, systems, sp, obs)
        refresh_row3d(r, systems, sp, record)


@jit
def observe_rows3d(rows, systems, spec, obs):
    """:func:`observe_row3d` of the listed rows.

    Parameters
    ----------
    rows : (k,) int64
        The rows.
    systems : (n,) SYSTEM3D
        The rows.
    spec : (1,) SPEC3D
        The configuration.
    obs : (n, 18 + m) float32
        Out: the observations of ``rows``.
    """
    sp = spec[0]
    for r in rows:
        observe_row3d(r, systems, sp, obs)


__all__ = ["ANGLES", "MAX_ACTIONS", "check_state3d", "SPEC3D", "STEP3D", "SYSTEM3D", "observe_row3d", "observe_rows3d",
           "refresh_row3d", "start_rows3d", "step_row3d", "step_rows3d", "step_rows3d_parallel", "stop_code3d"]
