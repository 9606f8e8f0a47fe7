"""Compiled adaptive DOP853 over the spatial right-hand side (:func:`twinsat_gym.spatial.model.rhs`).

The method of :func:`twinsat_gym.dynamics.integrators.dop853_grid` (Hairer's DOP853 with its error
norm and step control, the Butcher tables of :mod:`twinsat_gym.dynamics.dop853_tables`): steps are
clamped onto the output grid, so every sample is an integration step, and the run stops with a
status code instead of producing NaN.
"""

from __future__ import annotations

import math

import numpy as np

from ..dynamics import dop853_tables as _dc
from ..dynamics.integrators import dop853_error
from ..jit import jit
from .model import NQ, rhs

OK, COLLISION, SINGULAR, NONFINITE, MAX_STEPS, STEP_UNDERFLOW = 0, 1, 2, 3, 4, 5
#: status code -> message
STATUS_MESSAGES = {
    OK: "completed",
    COLLISION: "collision: l fell to min_separation",
    SINGULAR: "singular attitude: a roll angle or gamma reached the coordinates' singularity margin",
    NONFINITE: "non-finite state",
    MAX_STEPS: "integrator step budget exhausted",
    STEP_UNDERFLOW: "integrator step size underflow",
}

_NS = _dc.N_STAGES
_A = np.ascontiguousarray(_dc.A[:_NS, :_NS])
_B = np.ascontiguousarray(_dc.B)
_Cn = np.ascontiguousarray(_dc.C[:_NS])


@jit(internal=True)
def _check(y, sep, lim):
    """Status of a state: non-finite, collision (l <= sep) or singular (|roll_i|, |gamma| >= lim)."""
    for i in range(y.shape[0]):
        if not math.isfinite(y[i]):
            return NONFINITE
    if y[3] <= sep:
        return COLLISION
    if abs(y[4]) >= lim or abs(y[6]) >= lim or abs(y[8]) >= lim:
        return SINGULAR
    return OK


@jit
def dop853_grid(y0, p, t_eval, tol, stop, Y):
    """Adaptive DOP853 of the spatial model over an output grid.

    Parameters
    ----------
    y0 : (18,) float64
        Initial state.
    p : (N_PARAMS,) float64
        Parameter vector.
    t_eval : (k,) float64
        Output grid, rad of theta, increasing; the run starts at ``t_eval[0]``.
    tol : (float, float, int)
        (rtol, atol, max_steps).
    stop : (2,) float64
        (min_separation in L_ref, singularity limit on |roll_i| and |gamma| in rad).
    Y : (k, 18) float64
        Out: the state at every ``t_eval``.

    Returns
    -------
    (int, int, int)
        (n_done, status, nfev): ``Y[:n_done]`` is valid; status is a code of
        :data:`STATUS_MESSAGES`; on a stop the last row is the offending state.
    """
    rtol, atol, max_steps = tol
    sep = stop[0]
    lim = stop[1]
    n = y0.shape[0]
    K = np.empty((_NS + 1, n))
    ynew = np.empty(n)
    fnew = np.empty(n)
    tmp = np.empty(n)
    s0 = np.empty(n)
    acc = np.empty((2, n))
    y = y0.copy()
    f0 = np.empty(n)
    for i in range(n):
        Y[0, i] = y[i]
    st = _check(y, sep, lim)
    if st != OK:
        return 1, st, 0
    t = t_eval[0]
    rhs(t, y, p, f0)
    nfev = 1
    # initial step (Hairer, Norsett & Wanner II.4)
    sc = np.empty(n)
    for i in range(n):
        sc[i] = atol + abs(y[i]) * rtol
    d0 = 0.0
    d1 = 0.0
    for i in range(n):
        d0 += (y[i] / sc[i]) ** 2
        d1 += (f0[i] / sc[i]) ** 2
    d0 = math.sqrt(d0 / n)
    d1 = math.sqrt(d1 / n)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    for i in range(n):
        tmp[i] = y[i] + h0 * f0[i]
    rhs(t + h0, tmp, p, fnew)
    nfev += 1
    d2 = 0.0
    for i in range(n):
        d2 += ((fnew[i] - f0[i]) / sc[i]) ** 2
    d2 = math.sqrt(d2 / n) / h0
    h1 = max(1e-6, h0 * 1e-3) if (d1 <= 1e-15 and d2 <= 1e-15) else (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    h = min(100.0 * h0, h1)
    nsteps = 0
    k = 1
    n_out = t_eval.shape[0]
    while k < n_out:
        target = t_eval[k]
        if nsteps >= max_steps:
            return k, MAX_STEPS, nfev
        remaining = target - t
        clamped = h >= remaining
        if clamped:
            hs = remaining
        else:  # spread the steps evenly over what is left of the output interval
            m_steps = math.ceil(remaining / h)
            hs = remaining / m_steps
            clamped = m_steps == 1
        if hs <= 1e-14 * max(1.0, abs(t)):
            return k, STEP_UNDERFLOW, nfev
        # one step
        for i in range(n):
            K[0, i] = f0[i]
        for s in range(1, _NS):
            for i in range(n):
                s0[i] = 0.0
            for m in range(s):
                a = _A[s, m]
                for i in range(n):
                    s0[i] += a * K[m, i]
            for i in range(n):
                tmp[i] = y[i] + hs * s0[i]
            rhs(t + _Cn[s] * hs, tmp, p, K[s])
        for i in range(n):
            s0[i] = 0.0
        for m in range(_NS):
            b = _B[m]
            for i in range(n):
                s0[i] += b * K[m, i]
        for i in range(n):
            ynew[i] = y[i] + hs * s0[i]
        rhs(t + hs, ynew, p, fnew)
        for i in range(n):
            K[_NS, i] = fnew[i]
        nfev += _NS
        nsteps += 1
        err = dop853_error(K, hs, y, ynew, rtol, atol, acc)
        if not math.isfinite(err):
            h = 0.2 * hs
            continue
        if err < 1.0:
            fac = 6.0 if err == 0.0 else min(6.0, 0.9 * err ** (-1.0 / 8.0))
            t = target if clamped else t + hs
            for i in range(n):
                y[i] = ynew[i]
                f0[i] = fnew[i]
            if not clamped:
                h = hs * fac
            elif fac < 1.0:
                h = min(h, hs * fac)
            st = _check(y, sep, lim)
            if clamped or st != OK:
                for i in range(n):
                    Y[k, i] = y[i]
                if st != OK:
                    return k + 1, st, nfev
                k += 1
        else:
            h = hs * max(0.333, 0.9 * err ** (-1.0 / 8.0))
    return n_out, OK, nfev


#: the state size of :func:`dop853_grid`
NSTATE = 2 * NQ
