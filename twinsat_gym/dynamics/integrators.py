"""Compiled integrators over the kernel: adaptive DOP853 (for ``simulate``) and fixed-step RK4
with actuator ramps (for the environment), each in a scalar and a batched (``prange``) form.

Why our own DOP853 rather than CyRK's ``nbsolve_ivp``: both are numba-compiled Dormand-Prince
8(5,3) schemes with the same step-size control, so per-step cost is alike. Measured here
(CyRK 0.20.0, 10 orbits of the Fig. 2 case, output every 1/200 orbit, error against an
rtol = 1e-13 run, relative to the amplitude): at rtol = 1e-8 / 1e-9 / 1e-10 CyRK took 9.8 /
22.8 / 25.7 ms with errors 1.2e-2 / 7.4e-4 / 4.5e-4, ours 11.3 / 16.0 / 21.5 ms with errors
9.3e-10 / 1.9e-10 / 9.8e-11. CyRK's ``t_eval`` output is interpolated at low order between its
steps, and the fast tether-stretch mode makes that interpolation error dominate; we clamp steps
onto the output grid instead (< 10 % extra steps at the paper's sampling), so every sample is
an integration step. We also need, in the compiled loop, stopping events with a stated reason
(tumbling, tether breaking, collision, non-finite) and a ``prange`` batch over parameter sets
whose geometry is an argument. The coefficient tables are SciPy's own (the ones
``solve_ivp(method="DOP853")`` uses), and the accuracy is tested against SciPy at tight
tolerances. One compiled dependency fewer, too.

Status codes returned by every integrator (see :data:`STATUS_MESSAGES`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange
from scipy.integrate._ivp import dop853_coefficients as _dc

from .kernel import rhs, tether_geometry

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


@njit(cache=True)
def check_state(y, p, stop):
    """Stopping test on a state. ``stop`` = [angle_limit (rad), max_strain, min_separation];
    use inf / inf / 0 to disable. Returns a status code (0 = fine)."""
    for i in range(8):
        if not math.isfinite(y[i]):
            return NONFINITE
    lim = stop[0]
    if abs(y[0]) > lim or abs(y[1]) > lim or abs(y[2]) > lim:
        return TUMBLING
    lij = np.empty(4)
    eps = np.empty(4)
    lam = np.empty(4)
    tether_geometry(y, p, lij, eps, lam)
    for i in range(4):
        if eps[i] > stop[1]:
            return TETHER_BREAK
    if y[3] <= stop[2] or y[3] <= 0.0:
        return COLLISION
    for i in range(4):
        if lij[i] <= 1e-12:
            return COLLISION
    return OK


@njit(cache=True)
def _rms_norm(x, scale):
    s = 0.0
    for i in range(x.shape[0]):
        v = x[i] / scale[i]
        s += v * v
    return math.sqrt(s / x.shape[0])


@njit(cache=True)
def _dop853_step(t, y, f0, h, p, K, ynew, fnew, tmp):
    """One DOP853 step of size h from (t, y) with f0 = f(t, y). Fills K (13, 8), ynew, fnew."""
    n = y.shape[0]
    for i in range(n):
        K[0, i] = f0[i]
    for s in range(1, _NS):
        for i in range(n):
            acc = 0.0
            for m in range(s):
                acc += _A[s, m] * K[m, i]
            tmp[i] = y[i] + h * acc
        rhs(t + _Cn[s] * h, tmp, p, K[s])
    for i in range(n):
        acc = 0.0
        for m in range(_NS):
            acc += _B[m] * K[m, i]
        ynew[i] = y[i] + h * acc
    rhs(t + h, ynew, p, fnew)
    for i in range(n):
        K[_NS, i] = fnew[i]


@njit(cache=True)
def _dop853_error(K, h, y, ynew, rtol, atol):
    n = y.shape[0]
    e5 = 0.0
    e3 = 0.0
    for i in range(n):
        sc = atol + rtol * max(abs(y[i]), abs(ynew[i]))
        a5 = 0.0
        a3 = 0.0
        for m in range(_NS + 1):
            a5 += _E5[m] * K[m, i]
            a3 += _E3[m] * K[m, i]
        e5 += (a5 / sc) ** 2
        e3 += (a3 / sc) ** 2
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    denom = e5 + 0.01 * e3
    return abs(h) * e5 / math.sqrt(denom * n)


@njit(cache=True)
def dop853_grid(y0, p, t_eval, rtol, atol, max_steps, stop, Y):
    """Integrate from ``t_eval[0]`` with state ``y0`` and write the state at every ``t_eval``
    into ``Y`` (len(t_eval), 8). Steps are clamped onto the grid, so samples are exact steps.

    Returns ``(n_done, status, nfev, n_accepted, n_rejected)``: ``Y[:n_done]`` is valid; status
    is a code of :data:`STATUS_MESSAGES`; on a stop the last row is the offending state.
    """
    n = y0.shape[0]
    K = np.empty((_NS + 1, n))
    y = y0.copy()
    ynew = np.empty(n)
    f0 = np.empty(n)
    fnew = np.empty(n)
    tmp = np.empty(n)
    for i in range(n):
        Y[0, i] = y[i]
    st = check_state(y, p, stop)
    if st != OK:
        return 1, st, 0, 0, 0
    t = t_eval[0]
    rhs(t, y, p, f0)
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
    rhs(t + h0, tmp, p, fnew)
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
        _dop853_step(t, y, f0, hs, p, K, ynew, fnew, tmp)
        nfev += _NS
        err = _dop853_error(K, hs, y, ynew, rtol, atol)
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


@njit(cache=True, parallel=True)
def dop853_grid_batch(Y0, P, t_eval, rtol, atol, max_steps, stop, Yout, info):
    """Batched :func:`dop853_grid`: ``Y0`` (n, 8), ``P`` (n, 13), ``Yout`` (n, len(t_eval), 8),
    ``info`` (n, 5) int64 receives (n_done, status, nfev, n_accepted, n_rejected)."""
    for m in prange(Y0.shape[0]):
        r = dop853_grid(Y0[m], P[m], t_eval, rtol, atol, max_steps, stop, Yout[m])
        for c in range(5):
            info[m, c] = r[c]


# --------------------------------------------------------------------------- fixed-step RK4
@njit(cache=True)
def geometry_at(p, g0, gcmd, rate, tau, pout):
    """Geometry ramp of the actuators: each of the 8 entries (a_11..a_22, l_110..l_220) moves
    from g0 toward gcmd at most at ``rate`` (per rad of theta), reached and then held."""
    for i in range(13):
        pout[i] = p[i]
    for i in range(8):
        d = gcmd[i] - g0[i]
        m = rate[i] * tau
        if d > m:
            d = m
        elif d < -m:
            d = -m
        pout[5 + i] = g0[i] + d


@njit(cache=True)
def rk4_control_step(y, p, g0, gcmd, rate, dt, nsub):
    """Advance ``y`` (8,) in place by ``dt`` (rad of theta) with ``nsub`` classical RK4 substeps.

    ``p`` (13,) gives C, k, g, Ir1, Ir2; the geometry (entries 5-12) follows the actuator ramp
    from ``g0`` toward ``gcmd`` at ``rate`` (see :func:`geometry_at`), evaluated at every stage,
    so the kink where an actuator reaches its command is resolved to one substep. With
    ``gcmd == g0`` this is the passive system. Returns a status: 0 or NONFINITE.
    """
    h = dt / nsub
    k1 = np.empty(8)
    k2 = np.empty(8)
    k3 = np.empty(8)
    k4 = np.empty(8)
    tmp = np.empty(8)
    pw = np.empty(13)
    tau = 0.0
    for _ in range(nsub):
        geometry_at(p, g0, gcmd, rate, tau, pw)
        rhs(tau, y, pw, k1)
        for i in range(8):
            tmp[i] = y[i] + 0.5 * h * k1[i]
        geometry_at(p, g0, gcmd, rate, tau + 0.5 * h, pw)
        rhs(tau, tmp, pw, k2)
        for i in range(8):
            tmp[i] = y[i] + 0.5 * h * k2[i]
        rhs(tau, tmp, pw, k3)
        for i in range(8):
            tmp[i] = y[i] + h * k3[i]
        geometry_at(p, g0, gcmd, rate, tau + h, pw)
        rhs(tau, tmp, pw, k4)
        for i in range(8):
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        tau += h
    for i in range(8):
        if not math.isfinite(y[i]):
            return NONFINITE
    return OK


@njit(cache=True, parallel=True)
def rk4_control_step_batch(Y, P, G0, Gcmd, Rate, dt, nsub, status):
    """Batched :func:`rk4_control_step` over rows: ``Y`` (n, 8) in place, ``P`` (n, 13),
    ``G0``/``Gcmd``/``Rate`` (n, 8), ``nsub`` (n,) int64 substeps, ``status`` (n,) int64 out."""
    for m in prange(Y.shape[0]):
        status[m] = rk4_control_step(Y[m], P[m], G0[m], Gcmd[m], Rate[m], dt, nsub[m])


@njit(cache=True)
def rk4_control_step_rows(Y, P, G0, Gcmd, Rate, dt, nsub, status):
    """Serial twin of :func:`rk4_control_step_batch` (same arithmetic, one thread): cheaper for
    small batches, where a parallel launch costs more than the work."""
    for m in range(Y.shape[0]):
        status[m] = rk4_control_step(Y[m], P[m], G0[m], Gcmd[m], Rate[m], dt, nsub[m])


@njit(cache=True)
def rk4_grid(y0, p, t_eval, nsub, stop, Y):
    """Fixed-step RK4 over a theta grid with ``nsub`` substeps per interval and constant
    geometry; same return convention as :func:`dop853_grid` (nfev = 4 per substep)."""
    y = y0.copy()
    g = p[5:13].copy()
    rate = np.zeros(8)
    for i in range(8):
        Y[0, i] = y[i]
    st = check_state(y, p, stop)
    if st != OK:
        return 1, st, 0, 0, 0
    nfev = 0
    for k in range(1, t_eval.shape[0]):
        rk4_control_step(y, p, g, g, rate, t_eval[k] - t_eval[k - 1], nsub)
        nfev += 4 * nsub
        for i in range(8):
            Y[k, i] = y[i]
        st = check_state(y, p, stop)
        if st != OK:
            return k + 1, st, nfev, k * nsub, 0
    return t_eval.shape[0], OK, nfev, (t_eval.shape[0] - 1) * nsub, 0
