"""Compiled fixed-step RK4 of the spatial model with slew-limited parameters (the integrator of
the three-axis environment ``TwinSat3D-v0``).

Over one interval of length ``dt`` some entries of the parameter vector (tether rest lengths or
attachment coordinates, the actuators) move from their value at the interval's start toward a
commanded value at a limited rate: entry ``idx[k]`` is ``p0[idx[k]] + clip(cmd[k] - p0[idx[k]],
-rate[k] t, rate[k] t)`` at time t into the interval, evaluated at every RK4 stage. When every
command equals the value at the start (the zero action of the environment) the parameters stay
exactly constant and the integration is that of the passive model. No Python loop per substep:
:func:`rk4_ramp` integrates one system over all its substeps, :func:`rk4_rows` a batch of systems
(one per row, over numba's threads).
"""

from __future__ import annotations

import numpy as np
from numba import prange

from ..jit import jit
from .model import NSTATE, rhs


@jit(internal=True)
def ramp_params(p0, idx, cmd, rate, t, p):
    """The parameter vector at time ``t`` into the interval.

    Parameters
    ----------
    p0 : (N_PARAMS,) float64
        Parameters at the interval's start.
    idx : (m,) int64
        The actuated entries of the parameter vector.
    cmd : (m,) float64
        Their commanded values (units of the entries: L_ref).
    rate : (m,) float64
        Their slew limits, units of the entry per rad of theta (> 0).
    t : float
        Time since the interval's start, rad of theta (>= 0).
    p : (N_PARAMS,) float64
        Out: ``p0`` with the actuated entries moved toward their commands by at most rate t.
    """
    for j in range(p0.shape[0]):
        p[j] = p0[j]
    for k in range(idx.shape[0]):
        j = idx[k]
        d = cmd[k] - p0[j]
        lim = rate[k] * t
        if d > lim:
            d = lim
        elif d < -lim:
            d = -lim
        p[j] = p0[j] + d


@jit
def rk4_ramp(y, p0, idx, cmd, rate, theta0, dt, nsub, p):
    """Integrate one system over ``dt`` by ``nsub`` classical RK4 substeps, in place.

    Parameters
    ----------
    y : (18,) float64
        State (coordinates then rates d/dtheta); in: at theta0, out: at theta0 + dt.
    p0 : (N_PARAMS,) float64
        Parameter vector at the interval's start.
    idx, cmd, rate : (m,) arrays
        Actuated entries, their commands and slew limits (:func:`ramp_params`).
    theta0 : float
        Orbit angle at the start, rad.
    dt : float
        Interval, rad of theta.
    nsub : int
        Substeps (>= 1).
    p : (N_PARAMS,) float64
        Out: the parameters at the interval's end (the actuators there).
    """
    h = dt / nsub
    k1 = np.empty(NSTATE)
    k2 = np.empty(NSTATE)
    k3 = np.empty(NSTATE)
    k4 = np.empty(NSTATE)
    tmp = np.empty(NSTATE)
    pa = np.empty(p0.shape[0])
    pm = np.empty(p0.shape[0])
    pb = np.empty(p0.shape[0])
    for s in range(nsub):
        t = s * h
        ramp_params(p0, idx, cmd, rate, t, pa)
        ramp_params(p0, idx, cmd, rate, t + 0.5 * h, pm)
        ramp_params(p0, idx, cmd, rate, t + h, pb)
        th = theta0 + t
        rhs(th, y, pa, k1)
        for i in range(NSTATE):
            tmp[i] = y[i] + 0.5 * h * k1[i]
        rhs(th + 0.5 * h, tmp, pm, k2)
        for i in range(NSTATE):
            tmp[i] = y[i] + 0.5 * h * k2[i]
        rhs(th + 0.5 * h, tmp, pm, k3)
        for i in range(NSTATE):
            tmp[i] = y[i] + h * k3[i]
        rhs(th + h, tmp, pb, k4)
        for i in range(NSTATE):
            y[i] = y[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    ramp_params(p0, idx, cmd, rate, dt, p)


@jit(parallel=True)
def rk4_rows(Y, P0, idx, CMD, RATE, theta0, dt, nsub, P):
    """:func:`rk4_ramp` of a batch of systems, one per row, spread over numba's threads.

    Parameters
    ----------
    Y : (n, 18) float64
        States, integrated in place.
    P0 : (n, N_PARAMS) float64
        Parameter vectors at the start.
    idx : (m,) int64
        Actuated entries (the same for every row).
    CMD, RATE : (n, m) float64
        Commands and slew limits per row.
    theta0 : (n,) float64
        Orbit angles at the start, rad.
    dt : float
        Interval, rad of theta.
    nsub : (n,) int64
        Substeps per row.
    P : (n, N_PARAMS) float64
        Out: parameters at the end.
    """
    for r in prange(Y.shape[0]):
        rk4_ramp(Y[r], P0[r], idx, CMD[r], RATE[r], theta0[r], dt, nsub[r], P[r])


__all__ = ["ramp_params", "rk4_ramp", "rk4_rows"]
