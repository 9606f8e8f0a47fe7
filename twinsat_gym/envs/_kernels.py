"""Compiled (numba, ``cache=True``) step kernels shared by :class:`TwinSatEnv` and
:class:`TwinSatVectorEnv`, so the single and the batched environment run the very same
floating-point operations.

Both environments keep their systems as rows of 2-D arrays (the single env has one row) and step
them with :func:`step_one` (single) or :func:`step_rows` / :func:`step_rows_parallel` (batched),
which all run :func:`_step_rows` per tile, so a system gives bit-identical results alone and
inside any batch. Per tile of rows (:func:`twinsat_gym.dynamics.integrators._tiles`) one
control step is three parts:

1. :func:`command_row` -- clip the action, turn it into the commanded actuator geometry ``Gcmd``
   in the kernel's order ``[a11, a12, a21, a22, l110, l120, l210, l220]``;
2. the vectorized tile RK4 of :mod:`twinsat_gym.dynamics.integrators` -- integrate the equations
   of motion with the actuator ramp from ``G0`` toward ``Gcmd`` at the slew limit;
3. :func:`_tile_post` -- vectorized over the tile like the RK4: advance the actuator state by the
   same ramp, check the stopping conditions, compute strains, tensions and the reward terms; then
   per row the observation (:func:`observe_row`), the Jacobi integral (full record only) and the
   episode bookkeeping (step count, reward, truncation).

The per-row functions take the 2-D arrays and a row index rather than row views: creating a view
costs a reference-count round trip, and a dozen of them per row cost more than the row's
post-processing (measured 200 ns against 30 ns per call). For the same reason the functions that
allocate nothing are compiled with ``_nrt=False`` (no reference counting of their array
arguments; numba's runtime is needed only to allocate).

Layouts
-------
``cfg`` (float64, :data:`CFG_SIZE`): 0 angle limit (rad), 1 max strain, 2 min separation,
3 dt (rad of theta), 4-6 normalised reward weights (angle, effort, slew), 7 angle scale of the
reward (rad), 8-15 observation scales of the 8 state entries, 16 steps per episode (truncation),
17 termination penalty (once, on the terminating step), 18 fill the whole per-step record ``out`` (1)
or only its reward and status entries (0: a training loop's scratch record that nobody reads, which
then also skips the Jacobi integral; see :meth:`~.vector_env.TwinSatVectorEnv.step_same_step`),
19 survival reward of a step that does not terminate.

``nom`` (float64, :data:`NOM_SIZE` + m): a fixed scenario's episode setup for the compiled
autoreset, 0-12 the parameter vector, 13-20 nominal geometry, 21-28 slew rates, 29-32 equilibrium
(alpha1, alpha2, beta, l), 33 l_e, 34 substeps, 35.. the m action scales. ``rng`` (int64, (n, 2)):
per row the addresses of its generator's ``next_double`` function and state
(``bit_generator.ctypes``); ``draw`` (2,): lo, span of the initial rates.

``out`` (float64, :data:`OUT_SIZE`) per step: 0 minus the step's cost (in [-1, 0]),
1 status, 2-9 state, 10-13 strains eps_ij, 14-17 tensions lambda_ij, 18-25 actuator geometry
``[a11..a22, l110..l220]``, 26 Jacobi integral, 27-29 the cost terms (angle, effort, slew), each
in [0, 1].
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, prange, types
from numba.extending import intrinsic

from ..dynamics.integrators import (
    _G0,
    _GC,
    _PAR,
    _RATE,
    _Y,
    COLLISION,
    NONFINITE,
    OK,
    TETHER_BREAK,
    TILE,
    TILE_BUFFER,
    TUMBLING,
    _rk4_rows,
    _tiles,
    ramp,
)
from ..dynamics.kernel import jacobi, tether_geometry, tether_stretch
from ..dynamics.vecmath import exp, sincos

CFG_SIZE = 20
CFG_MAX_STEPS, CFG_W_TERM, CFG_RECORD, CFG_W_SURV = 16, 17, 18, 19
OUT_SIZE = 30
O_REWARD, O_STATUS, O_STATE, O_STRAIN, O_TENSION, O_ACT, O_JACOBI, O_TERMS = 0, 1, 2, 10, 14, 18, 26, 27
#: work space of the step kernels for the full record's Jacobi integral: state 8, parameters 13
SCRATCH_SIZE = 21
# Rows of a tile's post-processing, after the integrator's rows in the same buffer (TILE lanes each)
_Q = TILE_BUFFER // TILE
_QG, _QA, _QE, _QT = _Q, _Q + 8, _Q + 16, _Q + 20  # end geometry, clipped actions, strains, tensions
_QST, _QR, _QTA = _Q + 24, _Q + 25, _Q + 26  # stop code, reward, the three cost terms
STEP_BUFFER = (_Q + 29) * TILE  #: length of a tile's work buffer for the step kernels (RK4 + post; 13 KB, in L1)


@njit(cache=True, error_model="numpy", _nrt=False)
def command_row(r, A, G, Gnom, idx, Scale, G0, Gcmd, Aclip):
    """Row ``r``: ``G0`` = ``Gcmd`` = ``G`` (actuator state at step start), then entry ``idx[k]`` of
    ``Gcmd`` becomes ``Gnom[idx[k]] + Scale[k] * clip(A[k], -1, 1)`` (actions must be finite,
    see :func:`first_bad_row`)."""
    for i in range(8):
        G0[r, i] = G[r, i]
        Gcmd[r, i] = G[r, i]
    for k in range(idx.shape[0]):
        v = A[r, k]
        if v > 1.0:
            v = 1.0
        elif v < -1.0:
            v = -1.0
        Aclip[r, k] = v
        j = idx[k]
        Gcmd[r, j] = Gnom[r, j] + Scale[r, k] * v


@njit(cache=True, error_model="numpy", _nrt=False)
def observe_row(r, Y, G, Gnom, idx, Scale, cfg, L_e, Obs):
    """Scaled float32 observation of row ``r`` (state and actuator fractions) into ``Obs[r]``."""
    l_e = L_e[r]
    for i in range(3):
        Obs[r, i] = Y[r, i] / cfg[8 + i]
    Obs[r, 3] = (Y[r, 3] - l_e) / l_e / cfg[11]
    for i in range(3):
        Obs[r, 4 + i] = Y[r, 4 + i] / cfg[12 + i]
    Obs[r, 7] = Y[r, 7] / l_e / cfg[15]
    for k in range(idx.shape[0]):
        j = idx[k]
        f = (G[r, j] - Gnom[r, j]) / Scale[r, k]
        # the ramp never leaves the range; this only removes rounding at the ends
        if f > 1.0:
            f = 1.0
        elif f < -1.0:
            f = -1.0
        Obs[r, 8 + k] = f


@njit(cache=True, error_model="numpy")
def observe_rows(rows, Y, G, Gnom, idx, Scale, cfg, L_e, Obs):
    """:func:`observe_row` of the listed rows."""
    for r in rows:
        observe_row(r, Y, G, Gnom, idx, Scale, cfg, L_e, Obs)


@njit(cache=True, error_model="numpy", _nrt=False)
def refresh_row(r, Y, P, G, Out, lij, eps, lam):
    """``Out[r]`` of a freshly reset row: state, actuators, strains, tensions and Jacobi integral of
    the new state, cost terms zero (the reward entries are left to the caller). ``lij``, ``eps``,
    ``lam`` (4,) are work space."""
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
def refresh_rows(rows, Y, P, G, Out):
    """:func:`refresh_row` of the listed rows."""
    lij = np.empty(4)
    eps = np.empty(4)
    lam = np.empty(4)
    for r in rows:
        refresh_row(r, Y, P, G, Out, lij, eps, lam)


NOM_P, NOM_GNOM, NOM_RATE, NOM_Q, NOM_LE, NOM_NSUB, NOM_SCALE = 0, 13, 21, 29, 33, 34, 35
NOM_SIZE = NOM_SCALE  #: length of ``nom`` without the action scales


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


@njit(cache=True, error_model="numpy")
def autoreset_rows(mask, rng, draw, nom, Y, P, Gnom, G, Scale, Rate, Nsub, L_e, K, idx, cfg, Obs, Out):
    """Start a new episode of a fixed scenario in every row with ``mask[r]``: the equilibrium with
    the three initial rates ``draw[0] + draw[1] * u`` (u from the row's own generator, in the order
    alpha1', alpha2', beta', as :func:`twinsat_gym.envs.core.draw_rates` draws them), l' = 0, the
    setup ``nom``, K = 0; then its observation into ``Obs`` and :func:`refresh_row` into ``Out``.
    Returns the number of rows reset."""
    lij = np.empty(4)
    eps = np.empty(4)
    lam = np.empty(4)
    count = 0
    for r in range(mask.shape[0]):
        if not mask[r]:
            continue
        count += 1
        for i in range(4):
            Y[r, i] = nom[NOM_Q + i]
        for i in range(3):
            Y[r, 4 + i] = draw[0] + draw[1] * _next_double(rng[r, 0], rng[r, 1])
        Y[r, 7] = 0.0
        for i in range(8):
            Gnom[r, i] = nom[NOM_GNOM + i]
            G[r, i] = nom[NOM_GNOM + i]
            Rate[r, i] = nom[NOM_RATE + i]
        for i in range(13):
            P[r, i] = nom[NOM_P + i]
        for i in range(Scale.shape[1]):
            Scale[r, i] = nom[NOM_SCALE + i]
        Nsub[r] = np.int64(nom[NOM_NSUB])
        L_e[r] = nom[NOM_LE]
        K[r] = 0
        observe_row(r, Y, G, Gnom, idx, Scale, cfg, L_e, Obs)
        refresh_row(r, Y, P, G, Out, lij, eps, lam)
    return count


@njit(cache=True, error_model="numpy", _nrt=False)
def _tile_post(buf, nl, idx, cfg, stop):
    """Post-processing of the lanes of an integrated tile, as loops over lanes that LLVM vectorizes:
    the actuators at the step's end (the integrator's ramp at ``dt``), the tether geometry (strains,
    tensions; :func:`~twinsat_gym.dynamics.kernel.tether_geometry`), the stop code
    (:func:`~twinsat_gym.dynamics.integrators.check_state_into`'s tests in its order, for a finite
    state), the cost terms and the reward, into the post rows of ``buf``. It uses the vectorizable sin and exp of
    :mod:`~twinsat_gym.dynamics.vecmath` (within 1 ulp of libm); tests compare it with those
    scalar functions."""
    T = TILE
    dt = cfg[3]
    x0 = cfg[7]
    lim = stop[0]
    emax = stop[1]
    smin = stop[2]
    m = idx.shape[0]
    for i in range(8):  # the ramp the integrator applied, at its end
        for e in range(nl):
            buf[(_QG + i) * T + e] = ramp(buf[(_G0 + i) * T + e], buf[(_GC + i) * T + e], buf[(_RATE + i) * T + e],
                                          dt)
    for e in range(nl):
        a1 = buf[(_Y + 0) * T + e]
        a2 = buf[(_Y + 1) * T + e]
        b = buf[(_Y + 2) * T + e]
        l = buf[(_Y + 3) * T + e]
        C = buf[(_PAR + 0) * T + e]
        s1 = sincos(a1 - b)[0]
        s2 = sincos(a2 - b)[0]
        # tether_geometry, tether by tether (order 11, 12, 21, 22; sigma = -1, +1)
        r11, e11 = tether_stretch(buf[(_QG + 0) * T + e], buf[(_QG + 4) * T + e], l, s1, -1.0)
        r12, e12 = tether_stretch(buf[(_QG + 1) * T + e], buf[(_QG + 5) * T + e], l, s1, 1.0)
        r21, e21 = tether_stretch(buf[(_QG + 2) * T + e], buf[(_QG + 6) * T + e], l, s2, -1.0)
        r22, e22 = tether_stretch(buf[(_QG + 3) * T + e], buf[(_QG + 7) * T + e], l, s2, 1.0)
        buf[(_QE + 0) * T + e] = e11
        buf[(_QE + 1) * T + e] = e12
        buf[(_QE + 2) * T + e] = e21
        buf[(_QE + 3) * T + e] = e22
        buf[(_QT + 0) * T + e] = C * e11 if e11 > 0.0 else 0.0
        buf[(_QT + 1) * T + e] = C * e12 if e12 > 0.0 else 0.0
        buf[(_QT + 2) * T + e] = C * e21 if e21 > 0.0 else 0.0
        buf[(_QT + 3) * T + e] = C * e22 if e22 > 0.0 else 0.0
        # check_state_into's order: tumbling, tether break, collision
        tumble = (abs(a1) > lim) | (abs(a2) > lim) | (abs(b) > lim)
        brk = (e11 > emax) | (e12 > emax) | (e21 > emax) | (e22 > emax)
        col = (l <= smin) | (l <= 0.0) | (r11 <= 1e-12) | (r12 <= 1e-12) | (r21 <= 1e-12) | (r22 <= 1e-12)
        buf[(_QST) * T + e] = float(TUMBLING) if tumble else (
            float(TETHER_BREAK) if brk else (float(COLLISION) if col else float(OK)))
        # angle cost term
        z = a1 / x0
        ta = 1.0 - exp(-z * z)
        z = a2 / x0
        ta += 1.0 - exp(-z * z)
        z = b / x0
        ta += 1.0 - exp(-z * z)
        buf[(_QTA + 0) * T + e] = ta / 3.0
        buf[(_QTA + 1) * T + e] = 0.0
        buf[(_QTA + 2) * T + e] = 0.0
    for k in range(m):  # effort and slew terms
        j = idx[k]
        for e in range(nl):
            v = buf[(_QA + k) * T + e]
            buf[(_QTA + 1) * T + e] += v * v
            mx = buf[(_RATE + j) * T + e] * dt
            g = buf[(_QG + j) * T + e]
            z = (g - buf[(_G0 + j) * T + e]) / mx
            buf[(_QTA + 2) * T + e] += z * z if mx > 0.0 else 0.0
    for e in range(nl):
        ta = buf[(_QTA + 0) * T + e]
        te = buf[(_QTA + 1) * T + e] / m
        ts = min(buf[(_QTA + 2) * T + e] / m, 1.0)  # rounding only: |g - g0| <= rate * dt
        buf[(_QTA + 1) * T + e] = te
        buf[(_QTA + 2) * T + e] = ts
        buf[_QR * T + e] = -(cfg[4] * ta + cfg[5] * te + cfg[6] * ts)


@njit(cache=True, error_model="numpy")
def _step_rows(A, Y, P, G, Gnom, idx, Scale, Rate, Nsub, stop, cfg, L_e, G0, Gcmd, Aclip, Yprev, Status, Out, Obs, K,
               Rew, Term, Trunc, rows, lo, hi, buf, scratch):
    """One control step of rows ``rows[lo:hi]`` (one tile; ``buf`` of :data:`STEP_BUFFER`,
    ``scratch`` of :data:`SCRATCH_SIZE`): command, vectorized RK4, vectorized post-processing
    (:func:`_tile_post`), and the episode bookkeeping (step count, reward = survival - cost, or -cost -
    termination penalty on a terminating step; truncation).

    A row whose state went non-finite has its step undone (state and actuators back at the step
    start) before the post-processing, so that no NaN is ever handed out; its status says
    ``NONFINITE``."""
    T = TILE
    y = scratch[0:8]
    pw = scratch[8:21]
    m = idx.shape[0]
    for e in range(lo, hi):
        r = rows[e]
        command_row(r, A, G, Gnom, idx, Scale, G0, Gcmd, Aclip)
        q = e - lo
        for i in range(8):
            Yprev[r, i] = Y[r, i]
        for k in range(m):
            buf[(_QA + k) * T + q] = Aclip[r, k]
    _rk4_rows(Y, P, G0, Gcmd, Rate, cfg[3], Nsub, Status, rows, lo, hi, buf)
    for e in range(lo, hi):
        r = rows[e]
        if Status[r] == NONFINITE:  # undo the step: the state and the actuators stay at its start
            q = e - lo
            for i in range(8):
                Y[r, i] = Yprev[r, i]
                buf[(_Y + i) * T + q] = Yprev[r, i]
                buf[(_GC + i) * T + q] = buf[(_G0 + i) * T + q]
    _tile_post(buf, hi - lo, idx, cfg, stop)
    record = cfg[CFG_RECORD] != 0.0
    for e in range(lo, hi):
        r = rows[e]
        q = e - lo
        st = NONFINITE if Status[r] == NONFINITE else np.int64(buf[_QST * T + q])
        Status[r] = st
        for i in range(8):
            G[r, i] = buf[(_QG + i) * T + q]
        Out[r, O_REWARD] = buf[_QR * T + q]
        Out[r, O_STATUS] = st
        if record:
            for i in range(8):
                Out[r, O_STATE + i] = Y[r, i]
                Out[r, O_ACT + i] = G[r, i]
                y[i] = Y[r, i]
            for i in range(4):
                Out[r, O_STRAIN + i] = buf[(_QE + i) * T + q]
                Out[r, O_TENSION + i] = buf[(_QT + i) * T + q]
            for i in range(13):
                pw[i] = P[r, i] if i < 5 else G[r, i - 5]
            Out[r, O_JACOBI] = jacobi(y, pw)
            for i in range(3):
                Out[r, O_TERMS + i] = buf[(_QTA + i) * T + q]
        observe_row(r, Y, G, Gnom, idx, Scale, cfg, L_e, Obs)
        k = K[r] + 1
        K[r] = k
        st = Status[r]
        rw = Out[r, O_REWARD]
        if st != OK:
            rw -= cfg[CFG_W_TERM]
        else:
            rw += cfg[CFG_W_SURV]
        Rew[r] = rw
        Term[r] = st != OK
        Trunc[r] = st == OK and k >= cfg[CFG_MAX_STEPS]


@njit(cache=True, error_model="numpy", _nrt=False)
def _ended(Term, Trunc):
    """Number of rows that terminated or were truncated."""
    n = 0
    for r in range(Term.shape[0]):
        if Term[r] or Trunc[r]:
            n += 1
    return n


@njit(cache=True, error_model="numpy", _nrt=False)
def first_bad_row(A):
    """Index of the first row of ``A`` holding NaN or inf, or -1."""
    for r in range(A.shape[0]):
        for k in range(A.shape[1]):
            if not math.isfinite(A[r, k]):
                return r
    return -1


@njit(cache=True, error_model="numpy")
def step_rows(A, Y, P, G, Gnom, idx, Scale, Rate, Nsub, stop, cfg, L_e, G0, Gcmd, Aclip, Yprev, Status, Out, Obs, K,
              Rew, Term, Trunc):
    """One control step of every row of the vector env, on one thread: per tile of rows with equal
    substep counts, :func:`command_row`, the vectorized RK4 of :mod:`~twinsat_gym.dynamics.integrators`
    and :func:`_tile_post` -- the single env is one row of this call, so each row equals it bitwise --
    then ``K`` += 1 and the reward ``Rew``, ``Term``, ``Trunc`` (n,) and
    the stop codes in ``Status``. Returns the number of rows that ended (terminated or truncated),
    or -1 - r for the first row r whose action is not finite (then nothing has changed)."""
    bad = first_bad_row(A)
    if bad >= 0:
        return -1 - bad
    rows, bounds = _tiles(Nsub)
    buf = np.empty(STEP_BUFFER)
    scratch = np.empty(SCRATCH_SIZE)
    for t in range(bounds.shape[0] - 1):
        _step_rows(A, Y, P, G, Gnom, idx, Scale, Rate, Nsub, stop, cfg, L_e, G0, Gcmd, Aclip, Yprev, Status, Out,
                   Obs, K, Rew, Term, Trunc, rows, bounds[t], bounds[t + 1], buf, scratch)
    return _ended(Term, Trunc)


@njit(cache=True, error_model="numpy")
def step_one(A, Y, P, G, Gnom, idx, Scale, Rate, Nsub, stop, cfg, L_e, G0, Gcmd, Aclip, Yprev, Status, Out, Obs, K,
             Rew, Term, Trunc, row0, buf, scratch):
    """:func:`step_rows` for arrays of exactly one row, with the caller's work space (``row0`` =
    [0], ``buf`` of STEP_BUFFER, ``scratch`` of SCRATCH_SIZE): the single environment's step, the
    same operations as row 0 of any batch. Returns as :func:`step_rows` (0, 1 or -1)."""
    bad = first_bad_row(A)
    if bad >= 0:
        return -1 - bad
    _step_rows(A, Y, P, G, Gnom, idx, Scale, Rate, Nsub, stop, cfg, L_e, G0, Gcmd, Aclip, Yprev, Status, Out, Obs, K,
               Rew, Term, Trunc, row0, 0, 1, buf, scratch)
    return _ended(Term, Trunc)


@njit(cache=True, parallel=True, error_model="numpy")
def step_rows_parallel(A, Y, P, G, Gnom, idx, Scale, Rate, Nsub, stop, cfg, L_e, G0, Gcmd, Aclip, Yprev, Status, Out,
                       Obs, K, Rew, Term, Trunc):
    """:func:`step_rows` with the tiles distributed over threads (``prange``); same results."""
    bad = first_bad_row(A)
    if bad >= 0:
        return -1 - bad
    rows, bounds = _tiles(Nsub)
    for t in prange(bounds.shape[0] - 1):
        _step_rows(A, Y, P, G, Gnom, idx, Scale, Rate, Nsub, stop, cfg, L_e, G0, Gcmd, Aclip, Yprev, Status, Out,
                   Obs, K, Rew, Term, Trunc, rows, bounds[t], bounds[t + 1], np.empty(STEP_BUFFER),
                   np.empty(SCRATCH_SIZE))
    return _ended(Term, Trunc)


@njit(cache=True, error_model="numpy", _nrt=False)
def install_row(r, y0, p, gnom, scale, rate, nsub, l_e, Y, P, Gnom, G, Scale, Rate, Nsub, L_e, K):
    """Start an episode in row ``r``: initial state ``y0`` (8,), the setup's parameter vector,
    geometry, action scales, slew rates, substeps and l_e; K = 0."""
    for i in range(8):
        Y[r, i] = y0[i]
        Gnom[r, i] = gnom[i]
        G[r, i] = gnom[i]
        Rate[r, i] = rate[i]
    for i in range(13):
        P[r, i] = p[i]
    for i in range(scale.shape[0]):
        Scale[r, i] = scale[i]
    Nsub[r] = nsub
    L_e[r] = l_e
    K[r] = 0


@njit(cache=True, error_model="numpy", _nrt=False)
def install_rows(rows, Y0, p, gnom, scale, rate, nsub, l_e, Y, P, Gnom, G, Scale, Rate, Nsub, L_e, K):
    """:func:`install_row` for ``rows`` that share one setup, initial states ``Y0`` (len(rows), 8)."""
    for k in range(rows.shape[0]):
        install_row(rows[k], Y0[k], p, gnom, scale, rate, nsub, l_e, Y, P, Gnom, G, Scale, Rate, Nsub, L_e, K)


@njit(cache=True, error_model="numpy")
def restart_rows(rows, Y0, p, gnom, scale, rate, nsub, l_e, Y, P, Gnom, G, Scale, Rate, Nsub, L_e, K, idx, cfg,
                 Obs, Out):
    """:func:`install_rows`, then the new episodes' observations into ``Obs`` and their
    :func:`refresh_row` into ``Out``: an autoreset in one compiled call."""
    lij = np.empty(4)
    eps = np.empty(4)
    lam = np.empty(4)
    for k in range(rows.shape[0]):
        r = rows[k]
        install_row(r, Y0[k], p, gnom, scale, rate, nsub, l_e, Y, P, Gnom, G, Scale, Rate, Nsub, L_e, K)
        observe_row(r, Y, G, Gnom, idx, Scale, cfg, L_e, Obs)
        refresh_row(r, Y, P, G, Out, lij, eps, lam)


__all__ = ["CFG_SIZE", "NOM_SIZE", "OK", "OUT_SIZE", "SCRATCH_SIZE", "STEP_BUFFER", "autoreset_rows", "command_row",
           "first_bad_row", "install_row", "install_rows", "observe_row", "observe_rows", "refresh_row",
           "refresh_rows", "restart_rows", "step_one", "step_rows", "step_rows_parallel"]
