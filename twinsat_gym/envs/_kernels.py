"""Compiled (numba, ``cache=True``) step kernels shared by :class:`TwinSatEnv` and
:class:`TwinSatVectorEnv`, so the single and the batched environment run the very same
floating-point operations.

One control step is three parts:

1. :func:`command` -- validate and clip the action, turn it into the commanded actuator
   geometry ``gcmd`` (8,) in the kernel's order ``[a11, a12, a21, a22, l110, l120, l210, l220]``;
2. :func:`twinsat_gym.dynamics.integrators.rk4_control_step` (single) or
   :func:`~twinsat_gym.dynamics.integrators.rk4_control_step_batch` (batched) -- integrate the
   equations of motion with the actuator ramp from ``g0`` toward ``gcmd`` at the slew limit;
3. :func:`post` -- advance the actuator state by the same ramp, check the stopping conditions,
   compute strains, tensions, the Jacobi integral, the reward terms and the observation.

Layouts
-------
``cfg`` (float64, :data:`CFG_SIZE`): 0 angle limit (rad), 1 max strain, 2 min separation,
3 dt (rad of theta), 4-6 normalised reward weights (angle, effort, slew), 7 angle scale of the
reward (rad), 8-15 observation scales of the 8 state entries.

``out`` (float64, :data:`OUT_SIZE`) per step: 0 reward (per-step cost part, in [-1, 0]),
1 status, 2-9 state, 10-13 strains eps_ij, 14-17 tensions lambda_ij, 18-25 actuator geometry
``[a11..a22, l110..l220]``, 26 Jacobi integral, 27-29 the cost terms (angle, effort, slew), each
in [0, 1].
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..dynamics.integrators import (
    NONFINITE,
    OK,
    TILE_BUFFER,
    _rk4_rows,
    _tiles,
    check_state_into,
    geometry_at,
    rk4_control_step,
)
from ..dynamics.kernel import jacobi, tether_geometry

CFG_SIZE = 16
OUT_SIZE = 30
O_REWARD, O_STATUS, O_STATE, O_STRAIN, O_TENSION, O_ACT, O_JACOBI, O_TERMS = 0, 1, 2, 10, 14, 18, 26, 27
#: returned by :func:`command` / :func:`env_step` when the action holds NaN or inf
BAD_ACTION = -1
#: work space of :func:`post` (geometry 13, lengths 4, strains 4, tensions 4)
SCRATCH_SIZE = 25


@njit(cache=True)
def command(action, g, gnom, idx, scale, g0, gcmd, a_clip):
    """Commanded geometry from an action in [-1, 1]^m (finite values outside are clipped).

    Copies ``g`` into ``g0`` (actuator state at step start) and ``gcmd``; entry ``idx[k]`` of
    ``gcmd`` becomes ``gnom[idx[k]] + scale[k] * clip(action[k], -1, 1)``. Returns False (and
    changes nothing) when an action entry is not finite.
    """
    m = action.shape[0]
    for k in range(m):
        if not math.isfinite(action[k]):
            return False
    for i in range(8):
        g0[i] = g[i]
        gcmd[i] = g[i]
    for k in range(m):
        v = action[k]
        if v > 1.0:
            v = 1.0
        elif v < -1.0:
            v = -1.0
        a_clip[k] = v
        j = idx[k]
        gcmd[j] = gnom[j] + scale[k] * v
    return True


@njit(cache=True)
def observe(y, g, gnom, idx, scale, cfg, l_e, obs):
    """Scaled float32 observation of state ``y`` and actuator state ``g`` into ``obs``."""
    for i in range(3):
        obs[i] = y[i] / cfg[8 + i]
    obs[3] = (y[3] - l_e) / l_e / cfg[11]
    for i in range(3):
        obs[4 + i] = y[4 + i] / cfg[12 + i]
    obs[7] = y[7] / l_e / cfg[15]
    for k in range(idx.shape[0]):
        j = idx[k]
        f = (g[j] - gnom[j]) / scale[k]
        # the ramp never leaves the range; this only removes rounding at the ends
        if f > 1.0:
            f = 1.0
        elif f < -1.0:
            f = -1.0
        obs[8 + k] = f


@njit(cache=True)
def post(y, y_prev, p, g, g0, gcmd, rate, gnom, idx, scale, a_clip, status_in, stop, cfg, l_e, out, obs, scratch):
    """After integration: advance the actuators, check stops, fill ``out`` and ``obs``.

    On a non-finite state the step is undone (``y`` and ``g`` restored to the step start) so that
    no NaN is ever handed out; the status then says ``NONFINITE``. ``scratch`` (25,) is work space
    (no allocation per step).
    """
    dt = cfg[3]
    status = status_in
    pw = scratch[:13]
    lij = scratch[13:17]
    eps = scratch[17:21]
    lam = scratch[21:25]
    if status == NONFINITE:
        for i in range(8):
            y[i] = y_prev[i]
        geometry_at(p, g0, gcmd, rate, 0.0, pw)  # the actuators stay where the step started
    else:
        geometry_at(p, g0, gcmd, rate, dt, pw)  # the ramp the integrator applied, at its end
    for i in range(8):
        g[i] = pw[5 + i]
    if status != NONFINITE:
        status = check_state_into(y, pw, stop, lij, eps, lam)
    else:
        tether_geometry(y, pw, lij, eps, lam)
    # reward terms, each in [0, 1]
    x0 = cfg[7]
    ta = 0.0
    for i in range(3):
        z = y[i] / x0
        ta += 1.0 - math.exp(-z * z)
    ta /= 3.0
    m = idx.shape[0]
    te = 0.0
    ts = 0.0
    for k in range(m):
        te += a_clip[k] * a_clip[k]
        j = idx[k]
        mx = rate[j] * dt
        if mx > 0.0:
            z = (g[j] - g0[j]) / mx
            ts += z * z
    te /= m
    ts /= m
    if ts > 1.0:  # rounding only: |g - g0| <= rate * dt by construction
        ts = 1.0
    out[O_REWARD] = -(cfg[4] * ta + cfg[5] * te + cfg[6] * ts)
    out[O_STATUS] = status
    for i in range(8):
        out[O_STATE + i] = y[i]
        out[O_ACT + i] = g[i]
    for i in range(4):
        out[O_STRAIN + i] = eps[i]
        out[O_TENSION + i] = lam[i]
    out[O_JACOBI] = jacobi(y, pw)
    out[O_TERMS] = ta
    out[O_TERMS + 1] = te
    out[O_TERMS + 2] = ts
    observe(y, g, gnom, idx, scale, cfg, l_e, obs)


@njit(cache=True)
def env_step(y, p, g, gnom, idx, scale, rate, action, nsub, stop, cfg, l_e, out, obs):
    """One control step of the single environment, in place on ``y`` (8,) and ``g`` (8,).

    Calls the compiled :func:`rk4_control_step` with ``nsub`` substeps over ``cfg[3]`` rad.
    Returns :data:`BAD_ACTION` when the action is not finite (nothing changed), else the
    status (0 = fine, see :data:`~twinsat_gym.dynamics.integrators.STATUS_MESSAGES`).
    """
    m = action.shape[0]
    g0 = np.empty(8)
    gcmd = np.empty(8)
    a_clip = np.empty(m)
    if not command(action, g, gnom, idx, scale, g0, gcmd, a_clip):
        return BAD_ACTION
    y_prev = y.copy()
    st = rk4_control_step(y, p, g0, gcmd, rate, cfg[3], nsub)
    post(y, y_prev, p, g, g0, gcmd, rate, gnom, idx, scale, a_clip, st, stop, cfg, l_e, out, obs,
         np.empty(SCRATCH_SIZE))
    return int(out[O_STATUS])


@njit(cache=True)
def observe_rows(rows, Y, G, Gnom, idx, Scale, cfg, L_e, Obs):
    """:func:`observe` of the listed rows into ``Obs``."""
    for r in rows:
        observe(Y[r], G[r], Gnom[r], idx, Scale[r], cfg, L_e[r], Obs[r])


@njit(cache=True)
def refresh_rows(rows, Y, P, G, Out):
    """``Out`` rows of freshly reset rows: state, actuators, strains, tensions and Jacobi integral
    of the new state, cost terms zero (the reward entries are left to the caller)."""
    lij = np.empty(4)
    eps = np.empty(4)
    lam = np.empty(4)
    for r in rows:
        tether_geometry(Y[r], P[r], lij, eps, lam)
        for i in range(8):
            Out[r, O_STATE + i] = Y[r, i]
            Out[r, O_ACT + i] = G[r, i]
        for i in range(4):
            Out[r, O_STRAIN + i] = eps[i]
            Out[r, O_TENSION + i] = lam[i]
        Out[r, O_JACOBI] = jacobi(Y[r], P[r])
        for i in range(3):
            Out[r, O_TERMS + i] = 0.0


@njit(cache=True, error_model="numpy")
def _step_rows(A, Y, P, G, Gnom, idx, Scale, Rate, Nsub, stop, cfg, L_e, G0, Gcmd, Aclip, Yprev, Status, Out, Obs,
               rows, lo, hi, buf, scratch):
    """One control step of rows ``rows[lo:hi]`` (one tile): command, vectorized RK4, post."""
    for e in range(lo, hi):
        r = rows[e]
        command(A[r], G[r], Gnom[r], idx, Scale[r], G0[r], Gcmd[r], Aclip[r])
        for i in range(8):
            Yprev[r, i] = Y[r, i]
    _rk4_rows(Y, P, G0, Gcmd, Rate, cfg[3], Nsub, Status, rows, lo, hi, buf)
    for e in range(lo, hi):
        r = rows[e]
        post(Y[r], Yprev[r], P[r], G[r], G0[r], Gcmd[r], Rate[r], Gnom[r], idx, Scale[r], Aclip[r], Status[r],
             stop, cfg, L_e[r], Out[r], Obs[r], scratch)


@njit(cache=True)
def first_bad_row(A):
    """Index of the first row of ``A`` holding NaN or inf, or -1."""
    for r in range(A.shape[0]):
        for k in range(A.shape[1]):
            if not math.isfinite(A[r, k]):
                return r
    return -1


@njit(cache=True)
def step_rows(A, Y, P, G, Gnom, idx, Scale, Rate, Nsub, stop, cfg, L_e, G0, Gcmd, Aclip, Yprev, Status, Out, Obs):
    """One control step of every row, on one thread: per tile of rows with equal substep counts,
    :func:`command`, the vectorized RK4 of :mod:`~twinsat_gym.dynamics.integrators` and
    :func:`post` -- the ops of :func:`env_step`, so each row equals the single env bitwise.
    Returns -1, or the first row whose action is not finite (then nothing has changed)."""
    bad = first_bad_row(A)
    if bad >= 0:
        return bad
    rows, bounds = _tiles(Nsub)
    buf = np.empty(TILE_BUFFER)
    scratch = np.empty(SCRATCH_SIZE)
    for t in range(bounds.shape[0] - 1):
        _step_rows(A, Y, P, G, Gnom, idx, Scale, Rate, Nsub, stop, cfg, L_e, G0, Gcmd, Aclip, Yprev, Status, Out,
                   Obs, rows, bounds[t], bounds[t + 1], buf, scratch)
    return -1


@njit(cache=True, parallel=True)
def step_rows_parallel(A, Y, P, G, Gnom, idx, Scale, Rate, Nsub, stop, cfg, L_e, G0, Gcmd, Aclip, Yprev, Status, Out,
                       Obs):
    """:func:`step_rows` with the tiles distributed over threads (``prange``); same results."""
    bad = first_bad_row(A)
    if bad >= 0:
        return bad
    rows, bounds = _tiles(Nsub)
    for t in prange(bounds.shape[0] - 1):
        _step_rows(A, Y, P, G, Gnom, idx, Scale, Rate, Nsub, stop, cfg, L_e, G0, Gcmd, Aclip, Yprev, Status, Out,
                   Obs, rows, bounds[t], bounds[t + 1], np.empty(TILE_BUFFER), np.empty(SCRATCH_SIZE))
    return -1


__all__ = ["BAD_ACTION", "CFG_SIZE", "OK", "OUT_SIZE", "SCRATCH_SIZE", "command", "env_step", "first_bad_row", "observe", "observe_rows",
           "post", "refresh_rows",
           "step_rows", "step_rows_parallel"]
