"""Compiled integrators over the kernel: adaptive DOP853 (for ``simulate``) and fixed-step RK4
with actuator ramps (for the environment), each in a scalar and a batched (``prange``) form.

Why our own DOP853 rather than CyRK's ``nbsolve_ivp``: CyRK's ``t_eval`` output is interpolated at
low order between its steps, and the fast tether-stretch mode makes that interpolation error
dominate; we clamp steps onto the output grid instead, so every sample is an integration step.
We also need, in the compiled loop, stopping events with a stated reason (tumbling, tether
breaking, collision, non-finite) and a ``prange`` batch over parameter sets whose geometry is an
argument. The coefficient tables are SciPy's own (the ones ``solve_ivp(method="DOP853")`` uses),
and the accuracy is tested against SciPy at tight tolerances. The comparison's measurements are
in ``docs/performance.md`` ("Design measurements").

Status codes returned by every integrator (see :data:`STATUS_MESSAGES`).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import prange
from scipy.integrate._ivp import dop853_coefficients as _dc

from ..jit import jit, kernel_name
from .inputs import Ramp, ramp_lanes, ramp_orbit_lanes
from .kernel import RHS_WORK_ROWS, rhs, rhs_lanes, rhs_lanes_orbit, rhs_variational, tether_geometry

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
    """The stopping test, branch-free (it vectorizes in the environment's post-step): the status
    code for the configuration ``x = (alpha1, alpha2, beta, l)``, the tethers' stretched lengths
    ``r`` and strains ``e`` (4-tuples, order 11, 12, 21, 22) and
    ``limits = (angle_limit (rad), max_strain, min_separation)``. Tests in this order: tumbling,
    tether break, collision (l <= min_separation, l <= 0 or a tether of zero length)."""
    lim, emax, smin = limits
    tumble = (abs(x[0]) > lim) | (abs(x[1]) > lim) | (abs(x[2]) > lim)
    brk = (e[0] > emax) | (e[1] > emax) | (e[2] > emax) | (e[3] > emax)
    col = ((x[3] <= smin) | (x[3] <= 0.0) | (r[0] <= 1e-12) | (r[1] <= 1e-12) | (r[2] <= 1e-12)
           | (r[3] <= 1e-12))
    return TUMBLING if tumble else (TETHER_BREAK if brk else (COLLISION if col else OK))


@jit
def check_state(y, p, stop):
    """Stopping test on a state. ``stop`` = [angle_limit (rad), max_strain, min_separation];
    use inf / inf / 0 to disable. Returns a status code (0 = fine)."""
    return check_state_into(y, p, stop, np.empty(4), np.empty(4), np.empty(4))


@jit(nrt=False)
def check_state_into(y, p, stop, lij, eps, lam):
    """:func:`check_state` that leaves the tether geometry of ``y`` in ``lij``, ``eps``, ``lam``
    (4,) (:func:`~twinsat_gym.dynamics.kernel.tether_geometry`; not filled for a non-finite state)."""
    for i in range(8):
        if not math.isfinite(y[i]):
            return NONFINITE
    tether_geometry(y, p, lij, eps, lam)
    return stop_code((y[0], y[1], y[2], y[3]), (lij[0], lij[1], lij[2], lij[3]), (eps[0], eps[1], eps[2], eps[3]),
                     (stop[0], stop[1], stop[2]))


@jit
def _rms_norm(x, scale):
    s = 0.0
    for i in range(x.shape[0]):
        v = x[i] / scale[i]
        s += v * v
    return math.sqrt(s / x.shape[0])


@jit
def _dop853_error(K, h, y, ynew, rtol, atol, acc):
    """DOP853's error norm of a step (Hairer's). The stage sums run with the state index innermost
    (they vectorize over the state; each sum still adds its terms in stage order, so the result is
    the same bit for bit as the stage-innermost loop). ``acc`` (2, n): work space."""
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


def dop853_for(f):
    """The adaptive DOP853 integrator, generic over the right-hand side: returns the compiled
    ``grid(y0, p, t_eval, tol, stop, Y)`` for ``f(t, y, p, dy)`` (any state length whose first 8
    entries are the model's state: :func:`~.kernel.rhs`, or :func:`~.kernel.rhs_variational` with
    the 64 entries of the state-transition matrix). ``f`` is bound when the integrator is made, so
    the composition is what numba compiles and caches (as :func:`rk4_lanes_for`)."""
    tag = kernel_name(f)

    @jit(variant=tag)
    def step(t, y, f0, h, p, work):
        """One DOP853 step of size h from (t, y) with f0 = f(t, y). Fills the work arrays
        ``(K (13, n), ynew, fnew, tmp, acc (2, n))``: the stages, the new state and its derivative."""
        K, ynew, fnew, tmp, acc = work
        n = y.shape[0]
        s0 = acc[0]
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
            f(t + _Cn[s] * h, tmp, p, K[s])
        for i in range(n):
            s0[i] = 0.0
        for m in range(_NS):
            b = _B[m]
            for i in range(n):
                s0[i] += b * K[m, i]
        for i in range(n):
            ynew[i] = y[i] + h * s0[i]
        f(t + h, ynew, p, fnew)
        for i in range(n):
            K[_NS, i] = fnew[i]

    @jit(variant=tag)
    def grid(y0, p, t_eval, tol, stop, Y):
        """Integrate from ``t_eval[0]`` with state ``y0`` and write the state at every ``t_eval``
        into ``Y`` (len(t_eval), len(y0)). Steps are clamped onto the grid, so samples are exact steps.
        ``tol = (rtol, atol, max_steps)``: the error tolerances and the step budget.

        Returns ``(n_done, status, nfev, n_accepted, n_rejected)``: ``Y[:n_done]`` is valid; status
        is a code of :data:`STATUS_MESSAGES`; on a stop the last row is the offending state. The stops
        test the first 8 entries of the state (the model's state; further entries, as the variational
        equations', are only integrated).
        """
        rtol, atol, max_steps = tol
        n = y0.shape[0]
        K = np.empty((_NS + 1, n))
        y = y0.copy()
        ynew = np.empty(n)
        f0 = np.empty(n)
        fnew = np.empty(n)
        tmp = np.empty(n)
        acc = np.empty((2, n))
        for i in range(n):
            Y[0, i] = y[i]
        st = check_state(y, p, stop)
        if st != OK:
            return 1, st, 0, 0, 0
        t = t_eval[0]
        f(t, y, p, f0)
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
        f(t + h0, tmp, p, fnew)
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
            step(t, y, f0, hs, p, (K, ynew, fnew, tmp, acc))
            nfev += _NS
            err = _dop853_error(K, hs, y, ynew, rtol, atol, acc)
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

    return grid


_dop853_rhs = dop853_for(rhs)
_dop853_rhs_variational = dop853_for(rhs_variational)


# Module-level entry points that call the factory's integrators as globals: numba's on-disk cache
# keys a closure on its closure variables, which for compiled functions differ in every process (a
# closure called from Python recompiled in each new process, ~5 s), while a module function's cache
# holds the code of every kernel it calls.
@jit
def dop853_grid(y0, p, t_eval, tol, stop, Y):
    """DOP853 of the model (:func:`~.kernel.rhs`); see :func:`dop853_for` for the arguments and the
    return value."""
    return _dop853_rhs(y0, p, t_eval, tol, stop, Y)


@jit
def dop853_variational(y0, p, t_eval, tol, stop, Y):
    """DOP853 of the model with its variational equations (:func:`~.kernel.rhs_variational`): state
    (72,) = the model's state and the state-transition matrix, row-major."""
    return _dop853_rhs_variational(y0, p, t_eval, tol, stop, Y)


@jit(parallel=True)
def dop853_grid_batch(Y0, P, t_eval, tol, stop, out):
    """Batched :func:`dop853_grid`: ``Y0`` (n, 8), ``P`` (n, 14), ``tol`` as there, ``out =
    (Yout, info)``: ``Yout`` (n, len(t_eval), 8) the states, ``info`` (n, 5) int64 (n_done, status,
    nfev, n_accepted, n_rejected)."""
    rtol, atol, max_steps = tol  # a parallel loop's body captures arrays and scalars, not tuples
    Yout, info = out
    for m in prange(Y0.shape[0]):
        r = dop853_grid(Y0[m], P[m], t_eval, (rtol, atol, max_steps), stop, Yout[m])
        for c in range(5):
            info[m, c] = r[c]


# --------------------------------------------------------------------------- fixed-step RK4
# RK4 for many systems runs over tiles of TILE systems held as lanes (structure of arrays: one row
# of TILE lanes per quantity), so that every stage is a few loops over lanes that LLVM vectorizes
# (kernel.rhs_point is branch-free). A lone system is a tile of one lane: the same IEEE
# operations, hence bit-identical results whether a system is stepped alone or inside any batch.
TILE = 16  #: systems per tile (the lanes' arrays, ~9 KB, stay in L1; AVX2 runs 4 lanes at a time)

#: The record of one tile's lanes (numpy structured dtype; each field (rows, TILE)): ``y`` the
#: states (8), ``ys`` the stage state, ``k`` the stage derivative, ``acc`` the derivatives'
#: weighted sum (8 each), ``par`` the entries C, k, g, Ir1, Ir2, e of the parameter vector (6),
#: ``geom`` the input function's output (8), ``work`` the model's intermediates
#: (:data:`~.kernel.RHS_WORK_ROWS`), the input function's parameters ``g0``, ``gcmd``,
#: ``rate`` (8 each; :func:`~.inputs.ramp_lanes`) and, for elliptic orbits, the true anomaly at
#: the step's start ``nu`` (1) and the orbit factors ``orb`` (3; :func:`~.inputs.ramp_orbit_lanes`).
#: One record, not separate arrays: its fields sit
#: at constant offsets from one pointer, so LLVM proves the lane loops independent and vectorizes
#: them (:func:`~.kernel.rhs_lanes`).
LANES = np.dtype([(name, np.float64, (rows, TILE)) for name, rows in
                  (("y", 8), ("ys", 8), ("k", 8), ("acc", 8), ("par", 6), ("geom", 8), ("work", RHS_WORK_ROWS),
                   ("g0", 8), ("gcmd", 8), ("rate", 8), ("nu", 1), ("orb", 3))], align=True)

#: Rows of systems for the batched RK4: ``y`` (n, 8) states (advanced in place), ``p`` (n, 14)
#: parameter vectors, ``ramp`` a :class:`~.inputs.Ramp` of (n, 8) arrays, ``nsub`` (n,) substeps,
#: ``status`` (n,) out (OK or NONFINITE), ``theta`` (n,) the true anomaly at the step's start
#: (rad; read for rows on elliptic orbits).
RK4Rows = namedtuple("RK4Rows", ["y", "p", "ramp", "nsub", "status", "theta"])


@jit
def new_lanes():
    """Storage for one tile's :data:`LANES` record: a one-element array (take element 0)."""
    return np.empty(1, dtype=LANES)


# The small lane operations loop over the lanes outside and the 8 rows inside: LLVM unrolls the
# rows and vectorizes the lane loop all the same, and a tile of one lane (a lone system) sets up one
# loop per operation instead of eight (docs/performance.md, "Design measurements").
@jit(inline=True)
def _axpy(dst, a, x, c, nl):
    """dst = a + c * x over 8 rows x nl lanes."""
    for e in range(nl):
        for i in range(8):
            dst[i, e] = a[i, e] + c * x[i, e]


@jit(inline=True)
def _copy(dst, src, nl):
    """dst = src over 8 rows x nl lanes."""
    for e in range(nl):
        for i in range(8):
            dst[i, e] = src[i, e]


def rk4_lanes_for(f, u):
    """The fixed-step integrator, generic over the model and the input: returns the compiled
    ``rk4(lanes, nl, dt, nsub)`` that takes ``nsub`` classical RK4 substeps over ``dt`` (rad of
    theta) for lanes 0..nl-1 of the tile record ``lanes`` (:data:`LANES`), with

    * ``f(lanes, nl)`` -- the model's right-hand side on lanes (:func:`~.kernel.rhs_lanes`):
      ``k = f(ys, geom, par)``;
    * ``u(lanes, tau, nl)`` -- the input function (:func:`~.inputs.ramp_lanes`): ``geom`` at ``tau``
      rad into the step, evaluated at every stage, so the kink where an actuator reaches its
      command is resolved to one substep.

    y += h/6 (k1 + 2 k2 + 2 k3 + k4), the sum accumulated left to right. ``f`` and ``u`` are bound
    when the integrator is made, so the composition is what numba compiles (and caches, keyed on
    the bound functions), with direct calls, as fast as a hand-written composition."""

    @jit(nrt=False, variant=f"{kernel_name(f)}_{kernel_name(u)}")
    def rk4(lanes, nl, dt, nsub):
        y = lanes.y
        ys = lanes.ys
        k = lanes.k
        acc = lanes.acc
        h = dt / nsub
        hh = 0.5 * h
        h6 = h / 6.0
        tau = 0.0
        for _ in range(nsub):
            # the four stages as one loop around a single call of f: a quarter of the machine code of
            # four inlined copies, which keeps the kernel inside the instruction cache
            for stage in range(4):
                if stage == 0:
                    _copy(ys, y, nl)
                    u(lanes, tau, nl)
                    f(lanes, nl)
                    _copy(acc, k, nl)
                    _axpy(ys, y, acc, hh, nl)
                else:
                    u(lanes, tau + (h if stage == 3 else hh), nl)
                    f(lanes, nl)
                    if stage < 3:
                        _axpy(acc, acc, k, 2.0, nl)
                        _axpy(ys, y, k, h if stage == 2 else hh, nl)
            for e in range(nl):
                for i in range(8):
                    y[i, e] = y[i, e] + h6 * (acc[i, e] + k[i, e])
            tau += h

    return rk4


#: RK4 of the model (:func:`~.kernel.rhs_lanes`) under the actuator ramp (:func:`~.inputs.ramp_lanes`):
#: ``rk4_ramp(lanes, nl, dt, nsub)``, the integrator of the batched forms below and of the environment
rk4_ramp = rk4_lanes_for(rhs_lanes, ramp_lanes)
#: the same on elliptic orbits (:data:`~.kernel.rhs_lanes_orbit` under :func:`~.inputs.ramp_orbit_lanes`)
rk4_ramp_orbit = rk4_lanes_for(rhs_lanes_orbit, ramp_orbit_lanes)
#: compiled closures over compiled functions, for composition inside kernels only: numba's disk cache
#: misses such a closure in every new process, so Python calls module-level kernels instead
COMPOSITION_ONLY = ("rk4_ramp", "rk4_ramp_orbit")


@jit(nrt=False)
def load_lanes(rows, sel, lanes):
    """Rows ``sel`` (at most TILE) of the :class:`RK4Rows` ``rows`` into lanes 0..len(sel)-1.
    Returns True when one of them is on an elliptic orbit."""
    elliptic = False
    for e in range(sel.shape[0]):
        r = sel[e]
        for i in range(8):
            lanes.y[i, e] = rows.y[r, i]
            lanes.g0[i, e] = rows.ramp.g0[r, i]
            lanes.gcmd[i, e] = rows.ramp.gcmd[r, i]
            lanes.rate[i, e] = rows.ramp.rate[r, i]
        for i in range(5):
            lanes.par[i, e] = rows.p[r, i]
        lanes.par[5, e] = rows.p[r, 13]
        lanes.nu[0, e] = rows.theta[r]
        elliptic = elliptic or rows.p[r, 13] != 0.0
    return elliptic


@jit(nrt=False)
def _rk4_tile(rows, dt, sel, storage):
    """Integrate rows ``sel`` (one tile, equal substep counts) with the actuator ramp, store them
    back and set their status (OK or NONFINITE). ``storage``: a :func:`new_lanes` array (its record
    is used while the caller holds the array)."""
    lanes = storage[0]
    if load_lanes(rows, sel, lanes):
        rk4_ramp_orbit(lanes, sel.shape[0], dt, rows.nsub[sel[0]])
    else:
        rk4_ramp(lanes, sel.shape[0], dt, rows.nsub[sel[0]])
    for e in range(sel.shape[0]):
        r = sel[e]
        st = OK
        for i in range(8):
            v = lanes.y[i, e]
            rows.y[r, i] = v
            if not math.isfinite(v):
                st = NONFINITE
        rows.status[r] = st


@jit
def _stable_order(keys):
    """The stable sort order of the small non-negative integers ``keys`` (substep counts), by
    counting: what ``np.argsort(keys, kind="mergesort")`` returns, in O(n + max key) and without
    compiling numba's mergesort (seconds of the env's cold start)."""
    lo = keys.min()
    count = np.zeros(keys.max() - lo + 2, dtype=np.int64)
    for m in range(keys.shape[0]):
        count[keys[m] - lo + 1] += 1
    for j in range(1, count.shape[0]):
        count[j] += count[j - 1]
    rows = np.empty(keys.shape[0], dtype=np.int64)
    for m in range(keys.shape[0]):
        k = keys[m] - lo
        rows[count[k]] = m
        count[k] += 1
    return rows


@jit
def tiles(nsub):
    """Row order and tile bounds: rows sorted (stably) by substep count, cut into runs of at most
    TILE rows with equal counts. Returns (rows, bounds) with tile t = rows[bounds[t]:bounds[t+1]]."""
    n = nsub.shape[0]
    uniform = True
    for m in range(1, n):
        if nsub[m] != nsub[0]:
            uniform = False
            break
    rows = np.arange(n) if uniform else _stable_order(nsub)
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


@jit
def rk4_control_step(y, p, ramp, dt, nsub, theta=0.0):
    """Advance ``y`` (8,) in place by ``dt`` (rad of theta) with ``nsub`` classical RK4 substeps,
    from ``theta`` (the true anomaly at the step's start, rad; read on an elliptic orbit).

    ``p`` (14,) gives C, k, g, Ir1, Ir2 and e; the geometry (entries 5-12) follows the actuator ramp
    ``ramp`` (a :class:`~.inputs.Ramp` of (8,) arrays: from ``g0`` toward ``gcmd`` at ``rate``, see
    :func:`~.inputs.ramp`), evaluated at every stage. With ``gcmd == g0`` this is the passive
    system. Returns a status: 0 or NONFINITE. Runs as a one-lane tile, bit-identical to the same
    system inside :func:`rk4_control_step_batch`.
    """
    rows = RK4Rows(y.reshape((1, 8)).copy(), p.reshape((1, p.shape[0])).copy(),
                   Ramp(ramp.g0.reshape((1, 8)).copy(), ramp.gcmd.reshape((1, 8)).copy(),
                        ramp.rate.reshape((1, 8)).copy()),
                   np.full(1, nsub, dtype=np.int64), np.empty(1, dtype=np.int64), np.full(1, theta))
    _rk4_tile(rows, dt, np.zeros(1, dtype=np.int64), new_lanes())
    for i in range(8):
        y[i] = rows.y[0, i]
    return rows.status[0]


@jit(parallel=True)
def rk4_control_step_batch(Y, P, ramp, dt, nsub, status, theta=None):
    """Batched :func:`rk4_control_step` over rows: ``Y`` (n, 8) in place, ``P`` (n, 14), ``ramp`` a
    :class:`~.inputs.Ramp` of (n, 8) arrays, ``nsub`` (n,) int64 substeps, ``status`` (n,) int64
    out, ``theta`` (n,) the rows' true anomalies at the step's start (default 0). Vectorized tiles of
    :data:`TILE` rows, distributed over threads with ``prange``."""
    g0, gcmd, rate = ramp.g0, ramp.gcmd, ramp.rate  # a parallel loop's body captures arrays, not tuples
    th = np.zeros(Y.shape[0]) if theta is None else theta
    order, bounds = tiles(nsub)
    for t in prange(bounds.shape[0] - 1):
        _rk4_tile(RK4Rows(Y, P, Ramp(g0, gcmd, rate), nsub, status, th), dt, order[bounds[t]:bounds[t + 1]],
                  new_lanes())


@jit
def rk4_control_step_rows(Y, P, ramp, dt, nsub, status, theta=None):
    """Serial twin of :func:`rk4_control_step_batch` (same tiles and arithmetic, one thread):
    cheaper for small batches, where a parallel launch costs more than the work."""
    rows = RK4Rows(Y, P, ramp, nsub, status, np.zeros(Y.shape[0]) if theta is None else theta)
    order, bounds = tiles(nsub)
    storage = new_lanes()
    for t in range(bounds.shape[0] - 1):
        _rk4_tile(rows, dt, order[bounds[t]:bounds[t + 1]], storage)


@jit
def rk4_grid(y0, p, t_eval, nsub, stop, Y):
    """Fixed-step RK4 over a theta grid with ``nsub`` substeps per interval and constant
    geometry; same return convention as :func:`dop853_grid` (nfev = 4 per substep)."""
    y = y0.copy()
    g = p[5:13].copy()
    hold = Ramp(g, g, np.zeros(8))
    for i in range(8):
        Y[0, i] = y[i]
    st = check_state(y, p, stop)
    if st != OK:
        return 1, st, 0, 0, 0
    nfev = 0
    for k in range(1, t_eval.shape[0]):
        rk4_control_step(y, p, hold, t_eval[k] - t_eval[k - 1], nsub, t_eval[k - 1])
        nfev += 4 * nsub
        for i in range(8):
            Y[k, i] = y[i]
        st = check_state(y, p, stop)
        if st != OK:
            return k + 1, st, nfev, k * nsub, 0
    return t_eval.shape[0], OK, nfev, (t_eval.shape[0] - 1) * nsub, 0
