"""Compiled shooting for the forced periodic orbit on an elliptic orbit, using the model's
reversibility (numpy + numba only; the analysis is :mod:`twinsat_gym.analysis.periodic`).

**Reversibility.** With symmetric tethers (a_i1 = a_i2 and l_i10 = l_i20: mirroring the angles
swaps the two tethers of a pair), the equations of motion satisfy f(-nu, R y) = -R f(nu, y) for
the involution R = diag(-1, -1, -1, 1, 1, 1, 1, -1) on ``[alpha1, alpha2, beta, l, alpha1',
alpha2', beta', l']``: the orbit factors psi is odd in nu, 1/kappa and w are even. So if y(nu)
is a solution, R y(-nu) is one too, and the forced periodic orbit (unique near the circular
equilibrium away from resonances) is symmetric: it crosses the fixed set Fix(R) = {angles = 0,
l' = 0} at perigee and at apogee.

**Shooting over half an orbit.** The unknowns are the four free components (l, alpha1', alpha2',
beta') of the state at perigee on Fix(R); the four equations say that the state at nu = pi is on
Fix(R) again (alpha1 = alpha2 = beta = l' = 0). Newton's Jacobian is the 4 x 4 block of the
half-orbit state-transition matrix Phi_h = Phi(pi, 0), integrated from the analytic variational
equations (:func:`~.kernel.rhs_variational`).

**Monodromy.** Reversibility and periodicity give Phi(2 pi, pi) = Phi(0, -pi) = R Phi_h^-1 R, so

    M = R Phi_h^-1 R Phi_h,

and then M^-1 = R M R: M is similar to its inverse for *any* Phi_h, so its multipliers come in
exact pairs (mu, 1/mu). Integration error moves a simple multiplier on the unit circle along the
circle, never off it; only a collision of two of them (the edge of an instability tongue) lets a
pair leave. The stability verdict therefore does not depend on the integration tolerance, which
only shifts where the tongues' edges lie (by the phase error, ``docs/elliptic.md``).

Units: dimensionless; nu in rad from perigee, rates d/dnu.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ..jit import jit
from ..params import P_A, P_E, P_L0
from .integrators import OK, dop853_grid
from .kernel import jacobian, rhs, solve_into, tether_geometry

#: the involution's signs: R = diag(SIGNS)
SIGNS = np.array([-1.0, -1.0, -1.0, 1.0, 1.0, 1.0, 1.0, -1.0])
#: state components that are zero on Fix(R) (the equations at apogee) ...
ODD = np.array([0, 1, 2, 7])
#: ... and the free ones at perigee (the unknowns)
EVEN = np.array([3, 4, 5, 6])
#: shooting outcomes besides the integrator's status codes (:data:`~.integrators.STATUS_MESSAGES`)
NOT_CONVERGED, SINGULAR, SLACK = 100, 101, 102
#: the half orbit is integrated in this many pieces, with the strain tested between them (an iterate
#: whose tethers go slack is abandoned there when asked to, before the costly slack-and-snap motion)
SEGMENTS = 4
#: defaults of the residual below which Newton stops integrating the variational equations and
#: keeps the last iterate's transition matrix (``opts[6]`` of :func:`shoot`): the next step lands
#: within ~residual^2 of the orbit, and the kept monodromy is off by about the residual. Tight for
#: :func:`~twinsat_gym.analysis.periodic_orbit` (whose integration error is ~1e-10); matched to the
#: charts' integration error for the batch (``docs/elliptic.md``).
VARIATIONAL_BELOW = 1e-8
VARIATIONAL_BELOW_CHARTS = 1e-4
#: the largest Newton step in the angles' rates (rad per rad): larger steps are scaled down
STEP_LIMIT = 0.2
#: Steps on an approximate matrix (the circular exp(pi A), Broyden-updated) contract the residual
#: linearly, by a factor rho: a priori RHO_START * e (the circular matrix is within O(e) of the
#: elliptic one), afterwards the observed ratio of successive residuals. The variational equations
#: (several times the cost of the state alone) are integrated only once the next iterate is predicted
#: to lie within ``m_below`` of the orbit (rho * residual <= m_below: its matrix is then kept for the
#: monodromy, :func:`shoot`), or when such
#: steps stop paying: after APPROX_STEPS of them, or at once when one contracted by less than RHO_MAX
#: (then the variational equations start from that step's iterate, where the earlier scheme would
#: have been, so that near resonances Newton follows the same path to the same orbit).
RHO_START = 3.0
RHO_MAX = 0.3
APPROX_STEPS = 4
#: info fields of :func:`shoot`
INFO_FIELDS = ("status", "iterations", "residual", "min_strain", "amp_alpha1", "amp_alpha2", "amp_beta", "variational",
               "fevals", "fevals_variational")


@jit
def symmetric(p):
    """Whether the tether geometry is symmetric (a_i1 = a_i2, l_i10 = l_i20): the model is reversible.

    Parameters
    ----------
    p : (N_PARAMS,) float64
        Parameter vector.

    Returns
    -------
    bool
        True for a symmetric geometry (module docstring).
    """
    return (p[P_A] == p[P_A + 1] and p[P_A + 2] == p[P_A + 3] and p[P_L0] == p[P_L0 + 1]
            and p[P_L0 + 2] == p[P_L0 + 3])


@jit
def monodromy_into(phi_h, M):
    """The monodromy M = R Phi_h^-1 R Phi_h of a symmetric periodic orbit (module docstring).

    Parameters
    ----------
    phi_h : (8, 8) float64
        Half-orbit state-transition matrix.
    M : (8, 8) float64
        Out: the monodromy.

    Returns
    -------
    bool
        False when Phi_h is singular.
    """
    rp = np.empty((8, 8))
    for i in range(8):
        for j in range(8):
            rp[i, j] = SIGNS[i] * phi_h[i, j]
    ok = solve_into(phi_h, rp, M)
    for i in range(8):
        for j in range(8):
            M[i, j] *= SIGNS[i]
    return ok


@jit
def _matmul(A, B, C):
    """C = A B for square matrices (C distinct from A and B)."""
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += A[i, k] * B[k, j]
            C[i, j] = acc


@jit
def expm_into(A, t, E):
    """E = exp(t A) by scaling and squaring (Taylor series to degree 14 of exp(t A / 2^s)).

    Parameters
    ----------
    A : (n, n) float64
        Square matrix, per rad.
    t : float
        Time, rad.
    E : (n, n) float64
        Out: exp(t A).
    """
    n = A.shape[0]
    norm = 0.0
    for i in range(n):
        r = 0.0
        for j in range(n):
            r += abs(t * A[i, j])
        norm = max(norm, r)
    s = 0
    while norm > 0.5 and s < 60:
        norm *= 0.5
        s += 1
    scale = t / 2.0 ** s
    term = np.zeros((n, n))
    nxt = np.empty((n, n))
    for i in range(n):
        term[i, i] = 1.0
    for i in range(n):
        for j in range(n):
            E[i, j] = term[i, j]
    B = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            B[i, j] = scale * A[i, j]
    for k in range(1, 15):
        _matmul(term, B, nxt)
        for i in range(n):
            for j in range(n):
                term[i, j] = nxt[i, j] / k
                E[i, j] += term[i, j]
    for _ in range(s):
        _matmul(E, E, nxt)
        for i in range(n):
            for j in range(n):
                E[i, j] = nxt[i, j]


@jit
def _harmonic_solve(A, k, b, sol):
    """The response Re[Y exp(i k nu)] of y' = A y + b_c cos(k nu) + b_s sin(k nu): solves
    (i k I - A) Y = b_c - i b_s as the real system [[-A, -k I], [k I, -A]] [Yr; Yi] = [b_c; -b_s],
    ``b`` (16, 1) holding [b_c; -b_s], into ``sol`` (16, 1) = [Yr; Yi] (k = 0: the constant forcing's
    response -A^-1 b_c). Returns False when k is a circular frequency (resonance: singular)."""
    K = np.zeros((16, 16))
    for i in range(8):
        for j in range(8):
            K[i, j] = -A[i, j]
            K[8 + i, 8 + j] = -A[i, j]
        K[i, 8 + i] = -k
        K[8 + i, i] = k
    return solve_into(K, b, sol)


#: the eccentricity step of the central difference for df/de in :func:`linear_start`
DE = 1e-6


@jit
def linear_start(y_eq, p, X, phi0):
    """The linear forced solution and the circular half-orbit matrix, for Newton's start.

    The complex amplitude X of y(nu) = y_eq + e Re[X exp(i nu)] + O(e^2) solves (i I - A) X =
    b_c - i b_s, with A the circular Jacobian and b_c cos nu + b_s sin nu = df/de at (y_eq, e = 0)
    (``docs/elliptic.md``).

    Parameters
    ----------
    y_eq : (8,) float64
        The circular equilibrium state of ``p``.
    p : (N_PARAMS,) float64
        Parameter vector.
    X : (2, 8) float64
        Out: real and imaginary parts of X.
    phi0 : (8, 8) float64
        Out: exp(pi A), the circular half-orbit matrix.

    Returns
    -------
    bool
        False when the system is singular (a circular frequency at 1 per orbit: resonance).
    """
    p0 = p.copy()
    p0[P_E] = 0.0
    A = np.empty((8, 8))
    jacobian(y_eq, p0, A)
    fp = np.empty(8)
    fm = np.empty(8)
    rhs16 = np.empty((16, 1))
    for c in range(2):
        nu = 0.0 if c == 0 else 0.5 * math.pi
        p0[P_E] = DE
        rhs(nu, y_eq, p0, fp)
        p0[P_E] = -DE
        rhs(nu, y_eq, p0, fm)
        for i in range(8):
            d = (fp[i] - fm[i]) / (2.0 * DE)
            rhs16[i + 8 * c, 0] = d if c == 0 else -d
    sol = np.empty((16, 1))
    ok = _harmonic_solve(A, 1.0, rhs16, sol)
    for i in range(8):
        X[0, i] = sol[i, 0]
        X[1, i] = sol[8 + i, 0]
    expm_into(A, math.pi, phi0)
    return ok


@jit
def quadratic_start(y_eq, p, X, d2):
    """The second-order term of the forced solution at perigee, for Newton's start.

    With y(nu) = y_eq + e y1(nu) + e^2 y2(nu) + O(e^3) and y1 = Re[X exp(i nu)], y2 solves
    y2' = A y2 + q(nu) with q = q_0 + q_c cos 2nu + q_s sin 2nu (harmonics 0 and 2,
    ``docs/elliptic.md``).

    Parameters
    ----------
    y_eq : (8,) float64
        The circular equilibrium state of ``p``.
    p : (N_PARAMS,) float64
        Parameter vector.
    X : (2, 8) float64
        Real and imaginary parts of the first-order amplitude (:func:`linear_start`).
    d2 : (8,) float64
        Out: e^2 y2(0) (rad, L_ref, rad/rad, L_ref/rad).

    Returns
    -------
    bool
        False when a system is singular (a circular frequency at 0 or 2 per orbit).
    """
    e = p[P_E]
    p0 = p.copy()
    p0[P_E] = 0.0
    A = np.empty((8, 8))
    jacobian(y_eq, p0, A)
    q = np.empty((3, 8))
    f = np.empty(8)
    yy = np.empty(8)
    for c in range(3):
        nu = 0.25 * math.pi * c
        cn = math.cos(nu)
        sn = math.sin(nu)
        for i in range(8):
            q[c, i] = 0.0
        for sg in (1.0, -1.0):
            p0[P_E] = sg * e
            for i in range(8):
                yy[i] = y_eq[i] + sg * e * (X[0, i] * cn - X[1, i] * sn)
            rhs(nu, yy, p0, f)
            for i in range(8):
                q[c, i] += 0.5 * f[i]
    # q(0) = q0 + qc, q(pi/4) = q0 + qs, q(pi/2) = q0 - qc
    b0 = np.zeros((16, 1))
    b2 = np.empty((16, 1))
    for i in range(8):
        q0 = 0.5 * (q[0, i] + q[2, i])
        b0[i, 0] = q0
        b2[i, 0] = 0.5 * (q[0, i] - q[2, i])
        b2[8 + i, 0] = -(q[1, i] - q0)
    s0 = np.empty((16, 1))
    s2 = np.empty((16, 1))
    ok = _harmonic_solve(A, 0.0, b0, s0) and _harmonic_solve(A, 2.0, b2, s2)
    for i in range(8):
        d2[i] = s0[i, 0] + s2[i, 0]
    return ok


@jit
def _strain_and_amplitude(Y, p, info):
    """Min strain over the sampled half orbit ``Y`` (k, 8) (by symmetry, the whole orbit's: the
    mirrored half swaps the tethers of each pair) and max |alpha1|, |alpha2|, |beta| (deg) into
    ``info[3:7]``."""
    lij = np.empty(4)
    eps = np.empty(4)
    lam = np.empty(4)
    ms = math.inf
    amp = np.zeros(3)
    for r in range(Y.shape[0]):
        tether_geometry(Y[r], p, lij, eps, lam)
        for j in range(4):
            ms = min(ms, eps[j])
        for j in range(3):
            amp[j] = max(amp[j], abs(Y[r, j]))
    info[3] = ms
    for j in range(3):
        info[4 + j] = math.degrees(amp[j])


@jit
def _half_orbit(z, p, variational, itol, limits, Ys, info):
    """Integrate the state (``variational`` False: ``z`` (8,)) or the state with its transition
    matrix (True: ``z`` (72,)) over [0, pi] in :data:`SEGMENTS` pieces, in place; the states at the
    len(Ys) equally spaced points from 0 to pi go into ``Ys``. ``itol`` are DOP853's tolerances and
    step budget, ``limits`` = (stop, floor): the integrator's stop limits and the strain below which
    the flow is abandoned. Returns an integrator status, or :data:`SLACK` when a sampled strain falls
    below ``floor``. Adds the right-hand-side evaluations to ``info[8]`` (state alone) or ``info[9]``
    (with the variational equations)."""
    stop, floor = limits
    grid = np.linspace(0.0, math.pi, Ys.shape[0])
    per = (grid.shape[0] - 1) // SEGMENTS
    buf = np.empty((per + 1, z.shape[0]))
    lij = np.empty(4)
    eps = np.empty(4)
    lam = np.empty(4)
    for s in range(SEGMENTS):
        t = grid[s * per:(s + 1) * per + 1]
        r = dop853_grid(z, p, t, itol, stop, buf)  # z: the state, or the state and its transition matrix
        info[9 if variational else 8] += r[2]
        if r[1] != OK:
            return r[1]
        for k in range(per + 1):
            for i in range(8):
                Ys[s * per + k, i] = buf[k, i]
            tether_geometry(buf[k, :8], p, lij, eps, lam)
            for j in range(4):
                if eps[j] < floor:
                    return SLACK
        for i in range(z.shape[0]):
            z[i] = buf[per, i]
    return OK


@jit
def shoot(start, p, opts, out):
    """The symmetric forced periodic orbit by Newton shooting over half an orbit (module docstring).

    The first Newton steps use the circular half-orbit matrix exp(pi A), improved by Broyden's
    update while they contract the residual well (:data:`RHO_START`, :data:`RHO_MAX`,
    :data:`APPROX_STEPS`); the variational equations come in within ``m_below`` of the orbit, and
    the monodromy is that of the last variational iterate. Newton stops early when a step on an
    iterate's own matrix does not lower the residual (no periodic orbit nearby).

    Parameters
    ----------
    start : (2, 8) float64
        Row 0: the circular equilibrium state of ``p``. Row 1: the initial state at perigee, or
        NaN in its first entry for the forced solution to second order in e (:func:`linear_start`,
        :func:`quadratic_start`; the second-order term left out near a 2:1 resonance; the
        components in :data:`ODD` set to zero).
    p : (N_PARAMS,) float64
        Parameter vector: symmetric geometry (:func:`symmetric`), e > 0.
    opts : tuple
        (rtol, tol, max_iter, max_steps, samples, slack_stop, m_below): DOP853's relative tolerance
        (absolute 1e-3 rtol); Newton's stopping residual max |y_odd(pi)| (rad, L_ref, rad/rad);
        the Newton steps and the DOP853 steps per piece of the half orbit at most; the points over
        the half orbit at which strains and amplitudes are sampled (a multiple of
        :data:`SEGMENTS`); if > 0, abandon an iterate (:data:`SLACK`) once a strain falls below
        -slack_stop times the guess's smallest strain (0: never); the residual below which the
        last variational iterate's matrix is kept (:data:`VARIATIONAL_BELOW`).
    out : tuple
        Out: (state0 (8,), phi_h (8, 8), M (8, 8), info (10,)): the orbit's state at perigee, the
        half-orbit transition matrix, the monodromy and :data:`INFO_FIELDS` (the last three count
        the variational integrations and the right-hand-side evaluations: the work).

    Returns
    -------
    int
        :data:`OK` (0) when converged, else an integrator status or :data:`NOT_CONVERGED`,
        :data:`SINGULAR`, :data:`SLACK`.
    """
    rtol, tol, max_iter, max_steps, samples, slack_stop, m_below = opts
    state0, phi_h, M, info = out
    if info.shape[0] != 10 or state0.shape[0] != 8:
        raise ValueError("shoot: out must be (state0 (8,), phi_h (8, 8), M (8, 8), info (10,)) (INFO_FIELDS)")
    for i in range(7):
        info[i] = math.nan
    for i in range(7, 10):
        info[i] = 0
    X = np.empty((2, 8))
    phi0 = np.empty((8, 8))
    if not linear_start(start[0], p, X, phi0):
        info[0] = SINGULAR
        info[1] = 0
        return SINGULAR
    y = np.empty(8)
    for i in range(8):
        y[i] = start[1, i] if math.isfinite(start[1, 0]) else start[0, i] + p[P_E] * X[0, i]
    if not math.isfinite(start[1, 0]):
        # the second-order term too, unless the expansion fails (near a 2:1 resonance it is not smaller
        # than the first-order one)
        d2 = np.empty(8)
        ok2 = quadratic_start(start[0], p, X, d2)
        big1 = 0.0
        big2 = 0.0
        for i in EVEN:
            big1 = max(big1, abs(p[P_E] * X[0, i]))
            big2 = max(big2, abs(d2[i]))
        if ok2 and big2 < big1:
            for i in range(8):
                y[i] += d2[i]
    for i in ODD:
        y[i] = 0.0
    z = np.empty(72)
    yh = np.empty(8)
    Ys = np.empty((samples + 1, 8))
    stop = np.array([0.5 * math.pi, math.inf, 0.0])
    itol = (rtol, 1e-3 * rtol, max_steps)
    floor = -math.inf
    if slack_stop > 0.0:
        lij = np.empty(4)
        eps = np.empty(4)
        lam = np.empty(4)
        tether_geometry(y, p, lij, eps, lam)
        floor = -slack_stop * abs(eps.min())
    J = np.empty((4, 4))  # Newton's matrix: an iterate's own block of phi_h, or the approximate one
    for a in range(4):
        for b in range(4):
            J[a, b] = phi0[ODD[a], EVEN[b]]
    G = np.empty((4, 1))
    G_old = np.empty(4)  # the residual before the last step, and the step (for Broyden's update)
    dy = np.empty(4)
    dx = np.empty((4, 1))
    exact_phi = False  # Newton's matrix is an iterate's own (else the approximate one)
    for i in range(8):
        for j in range(8):
            phi_h[i, j] = phi0[i, j]
    res_prev = math.inf
    res = math.inf
    step_exact = False  # the last Newton step used an iterate's own matrix
    approx_step = False  # the last Newton step used the approximate matrix
    rho = RHO_START * p[P_E]
    n_approx = 0
    variational = False
    status = NOT_CONVERGED
    for it in range(max_iter + 1):
        info[1] = it
        if variational:
            for i in range(8):
                z[i] = y[i]
            for i in range(64):
                z[8 + i] = 1.0 if i % 9 == 0 else 0.0
            info[7] += 1
            st = _half_orbit(z, p, True, itol, (stop, floor), Ys, info)
        else:
            for i in range(8):
                yh[i] = y[i]
            st = _half_orbit(yh, p, False, itol, (stop, floor), Ys, info)
        if st != OK:
            status = st
            break
        if variational:
            for i in range(8):
                for j in range(8):
                    phi_h[i, j] = z[8 + 8 * i + j]
            for a in range(4):
                for b in range(4):
                    J[a, b] = phi_h[ODD[a], EVEN[b]]
            exact_phi = True
        res = 0.0
        for k in range(4):
            G[k, 0] = Ys[samples, ODD[k]]
            res = max(res, abs(G[k, 0]))
        info[2] = res
        if approx_step and not exact_phi:
            # Broyden's update of the approximate matrix with the last step, J += (dG - J dy) dy^T / dy^T dy,
            # and the contraction that step achieved
            ss = 0.0
            for b in range(4):
                ss += dy[b] * dy[b]
            if ss > 0.0:
                for a in range(4):
                    r = G[a, 0] - G_old[a]
                    for b in range(4):
                        r -= J[a, b] * dy[b]
                    for b in range(4):
                        J[a, b] += r * dy[b] / ss
            rho = res / res_prev
        if res <= tol and exact_phi:
            _strain_and_amplitude(Ys, p, info)
            for i in range(8):
                state0[i] = y[i]
            status = OK if monodromy_into(phi_h, M) else SINGULAR
            break
        if it == max_iter or not math.isfinite(res) or (res >= res_prev and step_exact):
            # out of steps, or Newton is not closing in (no periodic orbit nearby); a step on the
            # approximate matrix that does not lower the residual is not a verdict (near resonances
            # that matrix is a poor guide): the next step uses this iterate's own
            break
        if res <= tol or (approx_step and not exact_phi and rho > RHO_MAX):
            # converged on the approximate matrix, or its last step contracted poorly (near resonances it
            # is a poor guide, and stepping on it again can lead to another orbit): this iterate's own
            # matrix next, from the same point
            res_prev = math.inf
            approx_step = False
            variational = True
            continue
        if not solve_into(J, G, dx):
            status = SINGULAR
            break
        big = 0.0
        for k in range(1, 4):
            big = max(big, abs(dx[k, 0]))
        fac = 1.0 if big <= STEP_LIMIT else STEP_LIMIT / big
        for k in range(4):
            dy[k] = -fac * dx[k, 0]
            y[EVEN[k]] += dy[k]
            G_old[k] = G[k, 0]
        res_prev = res
        step_exact = exact_phi
        approx_step = not exact_phi
        if exact_phi:
            variational = res > m_below
        else:
            n_approx += 1
            variational = rho * res <= m_below or n_approx >= APPROX_STEPS
    info[0] = status
    return status


@jit(parallel=True)
def shoot_batch(starts, P, opts, out):
    """:func:`shoot` for many parameter sets over numba's threads (each row independent).

    Parameters
    ----------
    starts : (n, 2, 8) float64
        Starts, one per row, as in :func:`shoot`.
    P : (n, N_PARAMS) float64
        Parameter vectors.
    opts : tuple
        As in :func:`shoot`.
    out : tuple
        Out: (states (n, 8), phi_h (n, 8, 8), M (n, 8, 8), info (n, 10)).
    """
    rtol, tol, max_iter, max_steps, samples, slack_stop, m_below = opts
    S, PH, MM, INFO = out
    for m in prange(starts.shape[0]):
        shoot(starts[m], P[m], (rtol, tol, max_iter, max_steps, samples, slack_stop, m_below),
              (S[m], PH[m], MM[m], INFO[m]))


def first_loss(check, lo: float, hi: float, step: float, rtol: float, low_end_error: str) -> float:
    """The parameter where a property is first lost, by continuation then bisection.

    Steps from ``lo`` towards ``hi`` by ``step``, passing each point's result on as the next
    point's starting guess (continuation), and bisects the first step across which the property
    is lost, each trial starting from the last point that kept it. Both critical-eccentricity
    searches use it (:func:`twinsat_gym.analysis.periodic.critical_eccentricity`,
    :func:`twinsat_gym.spatial.periodic.critical_eccentricity`).

    Parameters
    ----------
    check : callable
        ``check(x, guess) -> (holds, new_guess)``; ``guess`` is None at ``lo`` and afterwards the
        ``new_guess`` of the last point that held.
    lo, hi : float
        The range; the property must hold at ``lo`` (``ValueError`` otherwise).
    step : float
        Continuation step (> 0), in the parameter's units.
    rtol : float
        Relative width at which the bisection stops (> 0).
    low_end_error : str
        The message of the ``ValueError`` raised when the property does not hold at ``lo``.

    Returns
    -------
    float
        The middle of the final bracket; ``hi`` when the property holds over the whole range.
    """
    ok, guess = check(lo, None)
    if not ok:
        raise ValueError(low_end_error)
    x = lo
    while x < hi:
        x_next = min(hi, x + step)
        ok, g_next = check(x_next, guess)
        if not ok:
            a, b = x, x_next
            while b - a > rtol * b:
                mid = 0.5 * (a + b)
                ok_m, g_m = check(mid, guess)
                if ok_m:
                    a, guess = mid, g_m
                else:
                    b = mid
            return 0.5 * (a + b)
        x, guess = x_next, g_next
    return hi


__all__ = ["APPROX_STEPS", "DE", "EVEN", "INFO_FIELDS", "NOT_CONVERGED", "ODD", "RHO_MAX", "RHO_START", "SEGMENTS",
           "SIGNS", "SINGULAR", "SLACK", "VARIATIONAL_BELOW", "VARIATIONAL_BELOW_CHARTS", "expm_into", "first_loss",
           "linear_start",
           "monodromy_into", "quadratic_start", "shoot", "shoot_batch", "symmetric"]
