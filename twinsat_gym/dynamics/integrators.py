"""Compiled integrators over the model: the adaptive DOP853 of ``simulate`` and the shooting
(:func:`dop853_grid`, with its ``prange`` batch), and the fixed-step RK4 over lanes of many systems
with actuator ramps (:func:`rk4_lanes`), which the environment's step and ``simulate(method="rk4")``
run. The DOP853 coefficient tables are SciPy's own (:mod:`.dop853_tables`);
``docs/design.md`` says why the package has its own DOP853.

Status codes returned by every integrator (see :data:`STATUS_MESSAGES`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ..jit import jit
from ..params import N_PARAMS, P_A, P_E
from . import dop853_tables as _dc
from .inputs import orbit_lanes, ramp_lanes
from .kernel import CIRCULAR, flow, rhs_lanes, tether_geometry
from .lanes import LANES, TILE

OK, TUMBLING, TETHER_BREAK, COLLISION, NONFINITE, MAX_STEPS, STEP_UNDERFLOW = 0, 1, 2, 3, 4, 5, 6
STATUS_MESSAGES = {
    OK: "completed",
    TUMBLING: "tumbling: a pitch angle exceeded the angle limit",
    TETHER_BREAK: "tether break: a strain exceeded the breaking strain",
    COLLISION: "collision: the satellites came closer than the minimum separation",
    NONFINITE: "non-finite state",
    MAX_STEPS: "integrator step budget exhausted",
    STEP_UNDERFLOW: "integrator step size underflow",
}

_NS = _dc.N_STAGES  # 12
_A = np.ascontiguousarray(_dc.A[:_NS, :_NS])
_B = np.ascontiguousarray(_dc.B)
_Cn = np.ascontiguousarray(_dc.C[:_NS])
_E3 = np.ascontiguousarray(_dc.E3)
_E5 = np.ascontiguousarray(_dc.E5)


@jit(inline=True)
def stop_code(x, r, e, limits):
    """The stopping test, branch-free (it vectorizes in the environment's post-step).

    Parameters
    ----------
    x : tuple of 4 floats
        Configuration (alpha1, alpha2, beta, l): rad, rad, rad, L_ref.
    r, e : tuple of 4 floats
        The tethers' stretched lengths (L_ref) and strains, order 11, 12, 21, 22.
    limits : tuple of 3 floats
        (angle_limit (rad), max_strain, min_separation (L_ref)).

    Returns
    -------
    int
        The status code, tested in this order: tumbling, tether break, collision (l <=
        min_separation, l <= 0 or a tether of zero length); OK when none.
    """
    lim, emax, smin = limits
    tumble = (abs(x[0]) > lim) | (abs(x[1]) > lim) | (abs(x[2]) > lim)
    brk = (e[0] > emax) | (e[1] > emax) | (e[2] > emax) | (e[3] > emax)
    col = ((x[3] <= smin) | (x[3] <= 0.0) | (r[0] <= 1e-12) | (r[1] <= 1e-12) | (r[2] <= 1e-12)
           | (r[3] <= 1e-12))
    return TUMBLING if tumble else (TETHER_BREAK if brk else (COLLISION if col else OK))


@jit
def check_state(y, p, stop):
    """Stopping test on a state.

    Parameters
    ----------
    y : (8,) float64
        State.
    p : (N_PARAMS,) float64
        Parameter vector.
    stop : (3,) float64
        [angle_limit (rad), max_strain, min_separation (L_ref)]; inf / inf / 0 disable them.

    Returns
    -------
    int
        A status code of :data:`STATUS_MESSAGES` (OK = 0: no stop).
    """
    return check_state_into(y, p, stop, np.empty(4), np.empty(4), np.empty(4))


@jit(nrt=False)
def check_state_into(y, p, stop, lij, eps, lam):
    """:func:`check_state` that also leaves the tether geometry of ``y`` in work arrays.

    Parameters
    ----------
    y : (8,) float64
        State.
    p : (N_PARAMS,) float64
        Parameter vector.
    stop : (3,) float64
        [angle_limit (rad), max_strain, min_separation (L_ref)], as in :func:`check_state`.
    lij, eps, lam : (4,) float64
        Out: l_ij (L_ref), strains and tensions
        (:func:`~twinsat_gym.dynamics.kernel.tether_geometry`; not filled for a non-finite state).

    Returns
    -------
    int
        A status code of :data:`STATUS_MESSAGES` (OK = 0: no stop).
    """
    for i in range(8):
        if not math.isfinite(y[i]):
            return NONFINITE
    tether_geometry(y, p, lij, eps, lam)
    return stop_code((y[0], y[1], y[2], y[3]), (lij[0], lij[1], lij[2], lij[3]), (eps[0], eps[1], eps[2], eps[3]),
                     (stop[0], stop[1], stop[2]))


@jit(internal=True)
def _rms_norm(x, scale):
    s = 0.0
    for i in range(x.shape[0]):
        v = x[i] / scale[i]
        s += v * v
    return math.sqrt(s / x.shape[0])


@jit(internal=True)
def dop853_error(K, h, y, ynew, rtol, atol, acc):
    """DOP853's error norm of a step (Hairer's), for a state of any size (the planar and the
    spatial integrators both use it).

    The stage sums run with the state index innermost (they vectorize over the state; each sum
    still adds its terms in stage order, so the result is the same bit for bit as the
    stage-innermost loop).

    Parameters
    ----------
    K : (14, n) float64
        The stages of the step (the last one the derivative at its end).
    h : float
        Step, rad of theta.
    y, ynew : (n,) float64
        The states at the step's start and end.
    rtol, atol : float
        Tolerances.
    acc : (2, n) float64
        Work space.

    Returns
    -------
    float
        The error norm (the step is accepted below 1).
    """
    n = y.shape[0]
    for i in range(n):
        acc[0, i] = 0.0
        acc[1, i] = 0.0
    for m in range(_NS + 1):
        c5 = _E5[m]
        c3 = _E3[m]
        for i in range(n):
            acc[0, i] += c5 * K[m, i]
            acc[1, i] += c3 * K[m, i]
    e5 = 0.0
    e3 = 0.0
    for i in range(n):
        sc = atol + rtol * max(abs(y[i]), abs(ynew[i]))
        e5 += (acc[0, i] / sc) ** 2
        e3 += (acc[1, i] / sc) ** 2
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    denom = e5 + 0.01 * e3
    return abs(h) * e5 / math.sqrt(denom * n)


# rows of the DOP853 work array (:func:`_dop853_step`): the 13 stages, the new state, its derivative,
# a stage state and two accumulators
_W_K, _W_YNEW, _W_FNEW, _W_TMP, _W_ACC = 0, _NS + 1, _NS + 2, _NS + 3, _NS + 4
_W_ROWS = _NS + 6


@jit(internal=True)
def _dop853_step(t, y, f0, h, p, W):
    """One DOP853 step of size h from (t, y) with f0 = f(t, y) (:func:`~.kernel.flow`): fills the
    work array ``W`` (_W_ROWS, n) with the stages, the new state and its derivative."""
    K = W[_W_K:_W_K + _NS + 1]
    ynew = W[_W_YNEW]
    fnew = W[_W_FNEW]
    tmp = W[_W_TMP]
    s0 = W[_W_ACC]
    n = y.shape[0]
    for i in range(n):
        K[0, i] = f0[i]
    # the stage sums with the state index innermost (vectorized over the state); each sum adds
    # its terms in stage order, as a stage-innermost loop would: the same result bit for bit
    for s in range(1, _NS):
        for i in range(n):
            s0[i] = 0.0
        for m in range(s):
            a = _A[s, m]
            for i in range(n):
                s0[i] += a * K[m, i]
        for i in range(n):
            tmp[i] = y[i] + h * s0[i]
        flow(t + _Cn[s] * h, tmp, p, K[s])
    for i in range(n):
        s0[i] = 0.0
    for m in range(_NS):
        b = _B[m]
        for i in range(n):
            s0[i] += b * K[m, i]
    for i in range(n):
        ynew[i] = y[i] + h * s0[i]
    flow(t + h, ynew, p, fnew)
    for i in range(n):
        K[_NS, i] = fnew[i]


@jit
def dop853_grid(y0, p, t_eval, tol, stop, Y):
    """Adaptive DOP853 over an output grid.

    Parameters
    ----------
    y0 : (n,) float64
        Initial state: the model's 8 (:func:`~.kernel.rhs`), or 72 with the state-transition
        matrix (:func:`~.kernel.rhs_variational`; :func:`~.kernel.flow` tells them apart).
    p : (N_PARAMS,) float64
        Parameter vector.
    t_eval : (k,) float64
        Output grid, rad of theta, increasing; the run starts at ``t_eval[0]``. Steps are clamped
        onto the grid, so every sample is an integration step.
    tol : (float, float, int)
        (rtol, atol, max_steps): error tolerances and step budget.
    stop : (3,) float64
        Stop limits (:func:`check_state`), tested on the first 8 entries of the state.
    Y : (k, n) float64
        Out: the state at every ``t_eval``.

    Returns
    -------
    (int, int, int, int, int)
        (n_done, status, nfev, n_accepted, n_rejected): ``Y[:n_done]`` is valid; status is a
        code of :data:`STATUS_MESSAGES`; on a stop the last row is the offending state.
    """
    rtol, atol, max_steps = tol
    n = y0.shape[0]
    W = np.empty((_W_ROWS, n))
    K = W[_W_K:_W_K + _NS + 1]
    ynew = W[_W_YNEW]
    fnew = W[_W_FNEW]
    tmp = W[_W_TMP]
    acc = W[_W_ACC:_W_ACC + 2]
    y = y0.copy()
    f0 = np.empty(n)
    for i in range(n):
        Y[0, i] = y[i]
    st = check_state(y, p, stop)
    if st != OK:
        return 1, st, 0, 0, 0
    t = t_eval[0]
    flow(t, y, p, f0)
    nfev = 1
    # initial step (Hairer, Norsett & Wanner II.4)
    scale = np.empty(n)
    for i in range(n):
        scale[i] = atol + abs(y[i]) * rtol
    d0 = _rms_norm(y, scale)
    d1 = _rms_norm(f0, scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    for i in range(n):
        tmp[i] = y[i] + h0 * f0[i]
    flow(t + h0, tmp, p, fnew)
    nfev += 1
    for i in range(n):
        tmp[i] = (fnew[i] - f0[i]) / scale[i]
    d2 = 0.0
    for i in range(n):
        d2 += tmp[i] * tmp[i]
    d2 = math.sqrt(d2 / n) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    h = min(100.0 * h0, h1)
    nacc = 0
    nrej = 0
    k = 1
    n_out = t_eval.shape[0]
    while k < n_out:
        target = t_eval[k]
        if nacc + nrej >= max_steps:
            return k, MAX_STEPS, nfev, nacc, nrej
        remaining = target - t
        clamped = h >= remaining
        if clamped:
            hs = remaining
        else:
            # spread the steps evenly over what is left of the output interval instead of
            # ending it with a sliver of a step
            m_steps = math.ceil(remaining / h)
            hs = remaining / m_steps
            clamped = m_steps == 1
        if hs <= 1e-14 * max(1.0, abs(t)):
            return k, STEP_UNDERFLOW, nfev, nacc, nrej
        _dop853_step(t, y, f0, hs, p, W)
        nfev += _NS
        err = dop853_error(K, hs, y, ynew, rtol, atol, acc)
        if not math.isfinite(err):
            h = 0.2 * hs
            nrej += 1
            continue
        if err < 1.0:
            # step-size factor bounds [0.333, 6] as in Hairer's DOP853
            fac = 6.0 if err == 0.0 else min(6.0, 0.9 * err ** (-1.0 / 8.0))
            t = target if clamped else t + hs
            for i in range(n):
                y[i] = ynew[i]
                f0[i] = fnew[i]
            nacc += 1
            if not clamped:
                h = hs * fac
            elif fac < 1.0:
                h = min(h, hs * fac)
            if clamped:
                for i in range(n):
                    Y[k, i] = y[i]
                st = check_state(y, p, stop)
                if st != OK:
                    return k + 1, st, nfev, nacc, nrej
                k += 1
            else:
                st = check_state(y, p, stop)
                if st == NONFINITE or st == COLLISION:
                    for i in range(n):
                        Y[k, i] = y[i]
                    return k + 1, st, nfev, nacc, nrej
        else:
            h = hs * max(0.333, 0.9 * err ** (-1.0 / 8.0))
            nrej += 1
    return n_out, OK, nfev, nacc, nrej


@jit(parallel=True)
def dop853_grid_batch(Y0, P, t_eval, tol, stop, out):
    """Batched :func:`dop853_grid` over threads.

    Parameters
    ----------
    Y0 : (n, 8) float64
        Initial states.
    P : (n, N_PARAMS) float64
        Parameter vectors.
    t_eval, tol, stop :
        As for :func:`dop853_grid`.
    out : ((n, len(t_eval), 8) float64, (n, 5) int64)
        Out: the states and (n_done, status, nfev, n_accepted, n_rejected) of each row.
    """
    rtol, atol, max_steps = tol  # a parallel loop's body captures arrays and scalars, not tuples
    Yout, info = out
    for m in prange(Y0.shape[0]):
        r = dop853_grid(Y0[m], P[m], t_eval, (rtol, atol, max_steps), stop, Yout[m])
        for c in range(5):
            info[m, c] = r[c]


# --------------------------------------------------------------------------- fixed-step RK4
# over tiles of systems held as lanes (:mod:`.lanes`)


@jit(nrt=False, internal=True)
def rk4_lanes(lanes, nl, dt, nsub, elliptic):
    """Classical RK4 of the model under the actuator ramp, for lanes 0..nl-1 of a tile.

    Parameters
    ----------
    lanes : record with the fields of :data:`LANES`
        ``y`` is advanced in place; ``par`` (non-geometry rows), ``g0``, ``gcmd``, ``rate``,
        ``nu`` and, on circular orbits, ``orb`` (:data:`~.kernel.CIRCULAR`) are read.
    nl : int
        Lanes in use.
    dt : float
        Step, rad of theta.
    nsub : int
        Substeps (h = dt / nsub).
    elliptic : bool
        Whether a lane is on an elliptic orbit: the orbit factors are then evaluated at every
        stage (:func:`~.inputs.orbit_lanes`).

    Notes
    -----
    At every stage the inputs (:func:`~.inputs.ramp_lanes`, so the kink where an actuator reaches
    its command is resolved to one substep) and the model (:func:`~.kernel.rhs_lanes`) are
    evaluated; y += h/6 (k1 + 2 k2 + 2 k3 + k4), the sum accumulated left to right.
    """
    y = lanes.y
    ys = lanes.ys
    k = lanes.k
    acc = lanes.acc
    h = dt / nsub
    hh = 0.5 * h
    h6 = h / 6.0
    tau = 0.0
    for _ in range(nsub):
        # the four stages as one loop around a single evaluation of the model: a quarter of the
        # machine code of four copies, which keeps the kernel inside the instruction cache
        for stage in range(4):
            if stage == 0:
                ts = tau
                for e in range(nl):  # the lane loops: lanes outside, the 8 rows inside
                    for i in range(8):
                        ys[i, e] = y[i, e]
            else:
                ts = tau + (h if stage == 3 else hh)
            ramp_lanes(lanes, ts, nl)
            if elliptic:
                orbit_lanes(lanes, ts, nl)
            rhs_lanes(lanes, nl)
            if stage == 0:
                for e in range(nl):
                    for i in range(8):
                        acc[i, e] = k[i, e]
                        ys[i, e] = y[i, e] + hh * k[i, e]
            elif stage < 3:
                c = h if stage == 2 else hh
                for e in range(nl):
                    for i in range(8):
                        acc[i, e] = acc[i, e] + 2.0 * k[i, e]
                        ys[i, e] = y[i, e] + c * k[i, e]
        for e in range(nl):
            for i in range(8):
                y[i, e] = y[i, e] + h6 * (acc[i, e] + k[i, e])
        tau += h


def tile_order(nsub) -> np.ndarray:
    """The order in which rows are cut into tiles: sorted stably by substep count.

    Parameters
    ----------
    nsub : (n,) int
        Substep counts.

    Returns
    -------
    (n,) int64
        ``np.argsort(nsub, kind="stable")``.
    """
    return np.argsort(np.asarray(nsub), kind="stable").astype(np.int64)


@jit(nrt=False)
def tile_bounds(keys, bounds):
    """Cut rows into tiles: runs of at most :data:`TILE` rows with equal substep counts.

    Parameters
    ----------
    keys : (n,) int64
        The rows' substep counts, in tile order (:func:`tile_order`).
    bounds : (n + 1,) int64
        Out: tile t is rows ``bounds[t]:bounds[t + 1]`` of the tile order.

    Returns
    -------
    int
        The number of tiles. The cut holds for any order: rows of unequal counts never share a tile.
    """
    n = keys.shape[0]
    nt = 0
    lo = 0
    bounds[0] = 0
    while lo < n:
        hi = lo + 1
        while hi < n and hi - lo < TILE and keys[hi] == keys[lo]:
            hi += 1
        nt += 1
        bounds[nt] = hi
        lo = hi
    return nt


@jit
def rk4_grid(y0, p, t_eval, nsub, stop, Y):
    """Fixed-step RK4 over an output grid with constant geometry (one lane of :func:`rk4_lanes`).

    Parameters
    ----------
    y0 : (8,) float64
        Initial state.
    p : (N_PARAMS,) float64
        Parameter vector.
    t_eval : (k,) float64
        Output grid, rad of theta.
    nsub : int
        RK4 substeps per output interval.
    stop : (3,) float64
        Stop limits (:func:`check_state`).
    Y : (k, 8) float64
        Out: the states.

    Returns
    -------
    (int, int, int, int, int)
        As :func:`dop853_grid` (nfev = 4 per substep, no rejected steps).
    """
    storage = np.empty(1, dtype=LANES)
    lanes = storage[0]
    for i in range(N_PARAMS):
        lanes.par[i, 0] = p[i]
    for i in range(8):
        lanes.y[i, 0] = y0[i]
        lanes.g0[i, 0] = p[P_A + i]
        lanes.gcmd[i, 0] = p[P_A + i]
        lanes.rate[i, 0] = 0.0
        Y[0, i] = y0[i]
    lanes.orb[0, 0], lanes.orb[1, 0], lanes.orb[2, 0] = CIRCULAR
    elliptic = p[P_E] != 0.0
    y = Y[0]
    st = check_state(y, p, stop)
    if st != OK:
        return 1, st, 0, 0, 0
    nfev = 0
    for k in range(1, t_eval.shape[0]):
        lanes.nu[0, 0] = t_eval[k - 1]
        rk4_lanes(lanes, 1, t_eval[k] - t_eval[k - 1], nsub, elliptic)
        nfev += 4 * nsub
        for i in range(8):
            Y[k, i] = lanes.y[i, 0]
        st = check_state(Y[k], p, stop)
        if st != OK:
            return k + 1, st, nfev, k * nsub, 0
    return t_eval.shape[0], OK, nfev, (t_eval.shape[0] - 1) * nsub, 0


__all__ = ["COLLISION", "LANES", "MAX_STEPS", "NONFINITE", "OK", "STATUS_MESSAGES", "STEP_UNDERFLOW", "TETHER_BREAK",
           "TILE", "TUMBLING", "check_state", "check_state_into", "dop853_error", "dop853_grid", "dop853_grid_batch",
           "rk4_grid", "rk4_lanes", "stop_code", "tile_bounds", "tile_order"]
