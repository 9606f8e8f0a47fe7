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

from .kernel import rhs, rhs_accel, rhs_pull, rhs_trig, tether_geometry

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


@njit(cache=True, error_model="numpy")
def check_state(y, p, stop):
    """Stopping test on a state. ``stop`` = [angle_limit (rad), max_strain, min_separation];
    use inf / inf / 0 to disable. Returns a status code (0 = fine)."""
    return check_state_into(y, p, stop, np.empty(4), np.empty(4), np.empty(4))


@njit(cache=True, error_model="numpy", _nrt=False)
def check_state_into(y, p, stop, lij, eps, lam):
    """:func:`check_state` that leaves the tether geometry of ``y`` in ``lij``, ``eps``, ``lam``
    (4,) (:func:`~twinsat_gym.dynamics.kernel.tether_geometry`; not filled for a non-finite state)."""
    for i in range(8):
        if not math.isfinite(y[i]):
            return NONFINITE
    tether_geometry(y, p, lij, eps, lam)
    lim = stop[0]
    if abs(y[0]) > lim or abs(y[1]) > lim or abs(y[2]) > lim:
        return TUMBLING
    for i in range(4):
        if eps[i] > stop[1]:
            return TETHER_BREAK
    if y[3] <= stop[2] or y[3] <= 0.0:
        return COLLISION
    for i in range(4):
        if lij[i] <= 1e-12:
            return COLLISION
    return OK


@njit(cache=True, error_model="numpy")
def _rms_norm(x, scale):
    s = 0.0
    for i in range(x.shape[0]):
        v = x[i] / scale[i]
        s += v * v
    return math.sqrt(s / x.shape[0])


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, parallel=True, error_model="numpy")
def dop853_grid_batch(Y0, P, t_eval, rtol, atol, max_steps, stop, Yout, info):
    """Batched :func:`dop853_grid`: ``Y0`` (n, 8), ``P`` (n, 13), ``Yout`` (n, len(t_eval), 8),
    ``info`` (n, 5) int64 receives (n_done, status, nfev, n_accepted, n_rejected)."""
    for m in prange(Y0.shape[0]):
        r = dop853_grid(Y0[m], P[m], t_eval, rtol, atol, max_steps, stop, Yout[m])
        for c in range(5):
            info[m, c] = r[c]


# --------------------------------------------------------------------------- fixed-step RK4
@njit(inline="always", cache=True, error_model="numpy")
def ramp(g0, gcmd, rate, tau):
    """One actuator's ramp: from ``g0`` toward ``gcmd`` at most at ``rate`` (per rad of theta),
    reached and then held; its value ``tau`` rad into the step."""
    d = gcmd - g0
    m = rate * tau
    d = m if d > m else (-m if d < -m else d)
    return g0 + d


# Tile kernels. RK4 for many systems runs over tiles of TILE systems held in a flat
# structure-of-arrays buffer (one row of TILE lanes per quantity, at constant offsets), so that
# every stage is a few loops over lanes that LLVM vectorizes (kernel.rhs_point is branch-free).
# A lone system is a tile of one lane: the same IEEE operations, hence bit-identical results
# whether a system is stepped alone or inside any batch.
TILE = 16  #: systems per tile (70 rows x 16 lanes x 8 B = 9 KB, inside L1; AVX2 runs 4 lanes at a time)
_Y, _YS, _K, _ACC, _G0, _GC, _RATE, _PAR = 0, 8, 16, 24, 32, 40, 48, 56  # buffer rows
_TRIG, _PULL = 61, 67  # right-hand side intermediates: 6 sin/cos, then M1, M2, N
_NROWS = 70
TILE_BUFFER = _NROWS * TILE  #: length of a tile's work buffer


@njit(inline="always", cache=True, error_model="numpy")
def _ramp(buf, i, e, tau):
    """Geometry entry i of lane e at time tau into the step (:func:`ramp`)."""
    T = TILE
    return ramp(buf[(_G0 + i) * T + e], buf[(_GC + i) * T + e], buf[(_RATE + i) * T + e], tau)


@njit(cache=True, error_model="numpy", _nrt=False)
def _tile_eval(buf, nl, tau, src, dst):
    """Rows dst..dst+7 = f(rows src..src+7) for lanes 0..nl-1 with the actuator geometry at ``tau``:
    :func:`kernel.rhs_point` as three vectorized loops over the lanes (its three parts, intermediates
    in buffer rows). The split is for speed: one loop over the whole right-hand side is a
    ~300-instruction dependency chain per 4 lanes that the out-of-order core cannot overlap with the
    next 4; three short loops measured 13 % faster, with bit-identical results. (The row-by-row
    stores of each part's tuple are what keeps the loops vectorizable.)"""
    T = TILE
    for e in range(nl):
        t = rhs_trig(buf[(src + 0) * T + e], buf[(src + 1) * T + e], buf[(src + 2) * T + e])
        buf[(_TRIG + 0) * T + e] = t[0]
        buf[(_TRIG + 1) * T + e] = t[1]
        buf[(_TRIG + 2) * T + e] = t[2]
        buf[(_TRIG + 3) * T + e] = t[3]
        buf[(_TRIG + 4) * T + e] = t[4]
        buf[(_TRIG + 5) * T + e] = t[5]
    for e in range(nl):
        m = rhs_pull(buf[(_TRIG + 0) * T + e], buf[(_TRIG + 1) * T + e], buf[(_TRIG + 2) * T + e],
                     buf[(_TRIG + 3) * T + e], buf[(_TRIG + 4) * T + e], buf[(_TRIG + 5) * T + e],
                     buf[(src + 3) * T + e], buf[(_PAR + 0) * T + e],
                     _ramp(buf, 0, e, tau), _ramp(buf, 1, e, tau), _ramp(buf, 2, e, tau), _ramp(buf, 3, e, tau),
                     _ramp(buf, 4, e, tau), _ramp(buf, 5, e, tau), _ramp(buf, 6, e, tau), _ramp(buf, 7, e, tau))
        buf[(_PULL + 0) * T + e] = m[0]
        buf[(_PULL + 1) * T + e] = m[1]
        buf[(_PULL + 2) * T + e] = m[2]
    for e in range(nl):
        r = rhs_accel(buf[(_TRIG + 0) * T + e], buf[(_TRIG + 1) * T + e], buf[(_TRIG + 2) * T + e],
                      buf[(_TRIG + 3) * T + e], buf[(_TRIG + 4) * T + e], buf[(_TRIG + 5) * T + e],
                      buf[(src + 3) * T + e], buf[(src + 4) * T + e], buf[(src + 5) * T + e],
                      buf[(src + 6) * T + e], buf[(src + 7) * T + e],
                      buf[(_PAR + 1) * T + e], buf[(_PAR + 2) * T + e], buf[(_PAR + 3) * T + e],
                      buf[(_PAR + 4) * T + e],
                      buf[(_PULL + 0) * T + e], buf[(_PULL + 1) * T + e], buf[(_PULL + 2) * T + e])
        buf[(dst + 0) * T + e] = r[0]
        buf[(dst + 1) * T + e] = r[1]
        buf[(dst + 2) * T + e] = r[2]
        buf[(dst + 3) * T + e] = r[3]
        buf[(dst + 4) * T + e] = r[4]
        buf[(dst + 5) * T + e] = r[5]
        buf[(dst + 6) * T + e] = r[6]
        buf[(dst + 7) * T + e] = r[7]


@njit(inline="always", cache=True, error_model="numpy")
def _tile_axpy(buf, nl, dst, a, src, x):
    """buf[dst] = buf[a] + x * buf[src], 8 rows x nl lanes."""
    T = TILE
    for i in range(8):
        for e in range(nl):
            buf[(dst + i) * T + e] = buf[(a + i) * T + e] + x * buf[(src + i) * T + e]


@njit(cache=True, error_model="numpy", _nrt=False)
def _tile_rk4(buf, nl, dt, nsub):
    """``nsub`` classical RK4 substeps over ``dt`` for lanes 0..nl-1 of a loaded tile buffer:
    y += h/6 (k1 + 2 k2 + 2 k3 + k4), the sum accumulated left to right."""
    T = TILE
    h = dt / nsub
    hh = 0.5 * h
    h6 = h / 6.0
    tau = 0.0
    for _ in range(nsub):
        # the four stages as one loop around a single _tile_eval call: a quarter of the machine code
        # of four inlined copies, which keeps the kernel inside the instruction cache; stage 1
        # reads Y and writes k1 straight into the accumulator (no copies)
        for stage in range(4):
            if stage == 0:
                _tile_eval(buf, nl, tau, _Y, _ACC)
                _tile_axpy(buf, nl, _YS, _Y, _ACC, hh)
            else:
                _tile_eval(buf, nl, tau + (h if stage == 3 else hh), _YS, _K)
                if stage < 3:
                    _tile_axpy(buf, nl, _ACC, _ACC, _K, 2.0)
                    _tile_axpy(buf, nl, _YS, _Y, _K, h if stage == 2 else hh)
        for i in range(8):
            for e in range(nl):
                buf[(_Y + i) * T + e] = buf[(_Y + i) * T + e] + h6 * (buf[(_ACC + i) * T + e] + buf[(_K + i) * T + e])
        tau += h


@njit(cache=True, error_model="numpy", _nrt=False)
def _rk4_rows(Y, P, G0, Gcmd, Rate, dt, nsub, status, rows, lo, hi, buf):
    """Load rows ``rows[lo:hi]`` (at most TILE, all with the same substep count) into ``buf``,
    integrate them, store them back and set their status (OK or NONFINITE)."""
    T = TILE
    nl = hi - lo
    for e in range(nl):
        r = rows[lo + e]
        for i in range(8):
            buf[(_Y + i) * T + e] = Y[r, i]
            buf[(_G0 + i) * T + e] = G0[r, i]
            buf[(_GC + i) * T + e] = Gcmd[r, i]
            buf[(_RATE + i) * T + e] = Rate[r, i]
        for i in range(5):
            buf[(_PAR + i) * T + e] = P[r, i]
    _tile_rk4(buf, nl, dt, nsub[rows[lo]])
    for e in range(nl):
        r = rows[lo + e]
        st = OK
        for i in range(8):
            v = buf[(_Y + i) * T + e]
            Y[r, i] = v
            if not math.isfinite(v):
                st = NONFINITE
        status[r] = st


@njit(cache=True, error_model="numpy")
def _tiles(nsub):
    """Row order and tile bounds: rows sorted (stably) by substep count, cut into runs of at most
    TILE rows with equal counts. Returns (rows, bounds) with tile t = rows[bounds[t]:bounds[t+1]]."""
    n = nsub.shape[0]
    uniform = True
    for m in range(1, n):
        if nsub[m] != nsub[0]:
            uniform = False
            break
    rows = np.arange(n) if uniform else np.argsort(nsub, kind="mergesort")
    bounds = np.empty(n + 1, dtype=np.int64)
    nt = 0
    lo = 0
    bounds[0] = 0
    while lo < n:
        hi = lo + 1
        while hi < n and hi - lo < TILE and nsub[rows[hi]] == nsub[rows[lo]]:
            hi += 1
        nt += 1
        bounds[nt] = hi
        lo = hi
    return rows, bounds[:nt + 1]


@njit(cache=True, error_model="numpy")
def rk4_control_step(y, p, g0, gcmd, rate, dt, nsub):
    """Advance ``y`` (8,) in place by ``dt`` (rad of theta) with ``nsub`` classical RK4 substeps.

    ``p`` (13,) gives C, k, g, Ir1, Ir2; the geometry (entries 5-12) follows the actuator ramp
    from ``g0`` toward ``gcmd`` at ``rate`` (see :func:`ramp`), evaluated at every stage,
    so the kink where an actuator reaches its command is resolved to one substep. With
    ``gcmd == g0`` this is the passive system. Returns a status: 0 or NONFINITE. Runs as a
    one-lane tile, bit-identical to the same system inside :func:`rk4_control_step_batch`.
    """
    Y = np.empty((1, 8))
    P = np.empty((1, 13))
    G0 = np.empty((1, 8))
    Gc = np.empty((1, 8))
    R = np.empty((1, 8))
    for i in range(8):
        Y[0, i] = y[i]
        G0[0, i] = g0[i]
        Gc[0, i] = gcmd[i]
        R[0, i] = rate[i]
    for i in range(13):
        P[0, i] = p[i]
    ns = np.full(1, nsub, dtype=np.int64)
    st = np.empty(1, dtype=np.int64)
    rows = np.zeros(1, dtype=np.int64)
    _rk4_rows(Y, P, G0, Gc, R, dt, ns, st, rows, 0, 1, np.empty(TILE_BUFFER))
    for i in range(8):
        y[i] = Y[0, i]
    return st[0]


@njit(cache=True, parallel=True, error_model="numpy")
def rk4_control_step_batch(Y, P, G0, Gcmd, Rate, dt, nsub, status):
    """Batched :func:`rk4_control_step` over rows: ``Y`` (n, 8) in place, ``P`` (n, 13),
    ``G0``/``Gcmd``/``Rate`` (n, 8), ``nsub`` (n,) int64 substeps, ``status`` (n,) int64 out.
    Vectorized tiles of :data:`TILE` rows, distributed over threads with ``prange``."""
    rows, bounds = _tiles(nsub)
    for t in prange(bounds.shape[0] - 1):
        _rk4_rows(Y, P, G0, Gcmd, Rate, dt, nsub, status, rows, bounds[t], bounds[t + 1],
                  np.empty(TILE_BUFFER))


@njit(cache=True, error_model="numpy")
def rk4_control_step_rows(Y, P, G0, Gcmd, Rate, dt, nsub, status):
    """Serial twin of :func:`rk4_control_step_batch` (same tiles and arithmetic, one thread):
    cheaper for small batches, where a parallel launch costs more than the work."""
    rows, bounds = _tiles(nsub)
    buf = np.empty(TILE_BUFFER)
    for t in range(bounds.shape[0] - 1):
        _rk4_rows(Y, P, G0, Gcmd, Rate, dt, nsub, status, rows, bounds[t], bounds[t + 1], buf)


@njit(cache=True, error_model="numpy")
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
