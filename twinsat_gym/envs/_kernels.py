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
from numba import njit

from ..dynamics.integrators import NONFINITE, OK, check_state, geometry_at, rk4_control_step
from ..dynamics.kernel import jacobi, tether_geometry

CFG_SIZE = 16
OUT_SIZE = 30
O_REWARD, O_STATUS, O_STATE, O_STRAIN, O_TENSION, O_ACT, O_JACOBI, O_TERMS = 0, 1, 2, 10, 14, 18, 26, 27
#: returned by :func:`command` / :func:`env_step` when the action holds NaN or inf
BAD_ACTION = -1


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
def post(y, y_prev, p, g, g0, gcmd, rate, gnom, idx, scale, a_clip, status_in, stop, cfg, l_e, out, obs):
    """After integration: advance the actuators, check stops, fill ``out`` and ``obs``.

    On a non-finite state the step is undone (``y`` and ``g`` restored to the step start) so that
    no NaN is ever handed out; the status then says ``NONFINITE``.
    """
    dt = cfg[3]
    status = status_in
    pw = np.empty(13)
    if status == NONFINITE:
        for i in range(8):
            y[i] = y_prev[i]
        geometry_at(p, g0, gcmd, rate, 0.0, pw)  # the actuators stay where the step started
    else:
        geometry_at(p, g0, gcmd, rate, dt, pw)  # the ramp the integrator applied, at its end
    for i in range(8):
        g[i] = pw[5 + i]
    if status != NONFINITE:
        status = check_state(y, pw, stop)
    lij = np.empty(4)
    eps = np.empty(4)
    lam = np.empty(4)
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
    post(y, y_prev, p, g, g0, gcmd, rate, gnom, idx, scale, a_clip, st, stop, cfg, l_e, out, obs)
    return int(out[O_STATUS])


@njit(cache=True)
def command_batch(A, G, Gnom, idx, Scale, G0, Gcmd, Aclip, Y, Yprev):
    """Batched :func:`command` that also saves ``Y`` into ``Yprev``. Serial on purpose: it is a
    few hundred ns per row, less than a parallel launch costs on a busy machine. Returns the
    number of rows whose action is not finite (then nothing is trusted)."""
    n = A.shape[0]
    bad = 0
    for r in range(n):
        if not command(A[r], G[r], Gnom[r], idx, Scale[r], G0[r], Gcmd[r], Aclip[r]):
            bad += 1
        for i in range(8):
            Yprev[r, i] = Y[r, i]
    return bad


@njit(cache=True)
def post_batch(Y, Yprev, P, G, G0, Gcmd, Rate, Gnom, idx, Scale, Aclip, status, stop, cfg, L_e, Out, Obs):
    """Batched :func:`post` over rows (serial: ~0.5 us per row, cheaper than a parallel launch)."""
    for r in range(Y.shape[0]):
        post(Y[r], Yprev[r], P[r], G[r], G0[r], Gcmd[r], Rate[r], Gnom[r], idx, Scale[r], Aclip[r], status[r],
             stop, cfg, L_e[r], Out[r], Obs[r])


__all__ = ["BAD_ACTION", "CFG_SIZE", "OK", "OUT_SIZE", "command", "command_batch", "env_step", "observe", "post",
           "post_batch"]
