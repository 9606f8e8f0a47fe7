"""The compiled spatial model: right-hand side, tether geometry, Jacobi integral and equilibrium.

State ``y`` (18,): the nine coordinates :data:`COORDINATES` then their rates d/dtheta in the same
order (angles in rad, l in L_ref). Parameter vector ``p``: :meth:`SpatialParams.as_array
<twinsat_gym.spatial.params.SpatialParams.as_array>`. The terms of the equations of motion
M(q) q'' = f_T(q, q') - psi dT/dq' - (1/kappa) dV_g/dq - w sum_ij lambda_ij grad l_ij(q) (the
orbit factors psi, 1/kappa, w of the true anomaly as in the planar model; 0, 1, 1 on the circular
orbit) come from the sympy derivation of
``scripts/generate_spatial.py`` (module :mod:`twinsat_gym.spatial._generated`); this module
compiles them and solves for q'' (Cholesky factorization of the symmetric positive definite M).

On the planar subspace (all out-of-plane coordinates and rates exactly zero, and every
attachment point in its satellite's x = 0 plane: no cross-track component) the out-of-plane
generalized forces vanish identically, but their generated expressions leave rounding residues of
~1e-17; :func:`rhs` sets them to zero there, so that the planar subspace is invariant in floating
point too (M has no planar/out-of-plane coupling there, exactly).
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import jit
from . import _generated as gen
from .params import P_C, P_D, P_E, P_L0, SpatialParams

#: generalized coordinates, the planar ones first (``docs/equations.md``)
COORDINATES = ("alpha1", "alpha2", "beta", "l", "roll1", "yaw1", "roll2", "yaw2", "gamma")
NQ = gen.N
NSTATE = 2 * NQ
#: indices of the coordinates that stay zero on the planar subspace
OUT_OF_PLANE = (4, 5, 6, 7, 8)

_mass_matrix = gen.mass_matrix
_smooth_force = gen.smooth_force
_tether_lengths = gen.tether_lengths
_momentum = gen.momentum
_frame_energy = gen.frame_energy
_gravity_potential = gen.gravity_potential


@jit(internal=True)
def orbit_factors(nu, e):
    """The orbit factors of the equations of motion, as in the planar model.

    Parameters
    ----------
    nu : float
        True anomaly, rad from perigee.
    e : float
        Orbit eccentricity.

    Returns
    -------
    (float, float, float)
        psi = -2 e sin nu / kappa, 1/kappa and w = (1 - e^2)^3 / kappa^4 with kappa = 1 + e cos nu;
        exactly (0, 1, 1) at e = 0.
    """
    if e == 0.0:
        return 0.0, 1.0, 1.0
    ik = 1.0 / (1.0 + e * math.cos(nu))
    eta = 1.0 - e * e
    return -2.0 * e * math.sin(nu) * ik, ik, eta * eta * eta * (ik * ik) * (ik * ik)


@jit(internal=True)
def _cholesky_solve(M, b, x):
    """Solve M x = b for symmetric positive definite M (n, n); M is overwritten by its factor.
    Returns False when M is not positive definite (a singular attitude)."""
    n = M.shape[0]
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s -= M[j, k] * M[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        M[j, j] = d
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= M[i, k] * M[j, k]
            M[i, j] = s / d
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= M[i, k] * x[k]
        x[i] = s / M[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= M[k, i] * x[k]
        x[i] = s / M[i, i]
    return True


@jit(internal=True)
def _tensions(q, p, lij, G, lam):
    """Stretched lengths, gradients and tensions lambda_ij = C (l_ij - l_ij0)/l_ij0 (0 when slack)."""
    _tether_lengths(q, p, lij, G)
    C = p[P_C]
    for k in range(4):
        l0 = p[P_L0 + k]
        lam[k] = C * (lij[k] - l0) / l0 if lij[k] > l0 else 0.0


@jit
def rhs(theta, y, p, dy):
    """The equations of motion y' = F(y) (the passive system on the circular orbit).

    Parameters
    ----------
    theta : float
        Orbit angle, rad; on an elliptic orbit the true anomaly nu from perigee (read only there).
    y : (18,) float64
        State.
    p : (N_PARAMS,) float64
        Parameter vector.
    dy : (18,) float64
        Out: y' = (q', q''). All NaN where the mass matrix is singular (roll_i or gamma at +-90 deg).
    """
    q = y[:NQ]
    dq = y[NQ:]
    M = np.zeros((NQ, NQ))
    f = np.empty(NQ)
    lij = np.empty(4)
    G = np.empty((4, NQ))
    lam = np.empty(4)
    psi, ik, w = orbit_factors(theta, p[P_E])
    _mass_matrix(q, p, M)
    _smooth_force(q, dq, p, ik, f)
    _tensions(q, p, lij, G, lam)
    for k in range(4):
        for j in range(NQ):
            f[j] -= w * lam[k] * G[k, j]
    if psi != 0.0:
        mom = np.empty(NQ)
        _momentum(q, dq, p, mom)
        for j in range(NQ):
            f[j] -= psi * mom[j]
    planar = True
    for j in OUT_OF_PLANE:
        planar = planar and q[j] == 0.0 and dq[j] == 0.0
    for k in range(4):  # an attachment point off the orbit plane (cross-track, d_x != 0) pushes out of it
        planar = planar and p[P_D + 3 * k] == 0.0
    if planar:  # the out-of-plane forces vanish there identically; rounding would leave ~1e-17
        for j in OUT_OF_PLANE:
            f[j] = 0.0
    acc = np.empty(NQ)
    ok = _cholesky_solve(M, f, acc)
    for j in range(NQ):
        dy[j] = dq[j]
        dy[NQ + j] = acc[j] if ok else math.nan


@jit
def derivative(theta, y, p):
    """:func:`rhs` returning a new array (for scipy's integrators).

    Parameters
    ----------
    theta : float
        Orbit angle, rad.
    y : (18,) float64
        State.
    p : (N_PARAMS,) float64
        Parameter vector.

    Returns
    -------
    (18,) float64
        y'.
    """
    dy = np.empty(NSTATE)
    rhs(theta, y, p, dy)
    return dy


@jit
def energy(theta, y, p):
    """The energy function h = sum q' dL/dq' - L (the Jacobi integral on the circular orbit).

    Parameters
    ----------
    theta : float
        Orbit angle, rad (the true anomaly on an elliptic orbit).
    y : (18,) float64
        State.
    p : (N_PARAMS,) float64
        Parameter vector.

    Returns
    -------
    float
        h = phi (1/2 q'^T M q' - T0) + (kappa / (1 - e^2)^(3/2)) V_g + V_t / phi in units of
        Ix1 n^2, phi = kappa^2 / (1 - e^2)^(3/2), V_t = sum_ij 1/2 C l_ij0 eps_ij^2 (taut); without
        the constants of :attr:`SpatialParams.energy_constants`. Constant for the passive system on
        the circular orbit; at e > 0, dh/dnu = -dL/dnu.
    """
    q = y[:NQ]
    dq = y[NQ:]
    M = np.zeros((NQ, NQ))
    _mass_matrix(q, p, M)
    t2 = 0.0
    for i in range(NQ):
        for j in range(NQ):
            t2 += 0.5 * dq[i] * M[i, j] * dq[j]
    lij = np.empty(4)
    G = np.empty((4, NQ))
    _tether_lengths(q, p, lij, G)
    vt = 0.0
    C = p[P_C]
    for k in range(4):
        l0 = p[P_L0 + k]
        e = lij[k] / l0 - 1.0
        if e > 0.0:
            vt += 0.5 * C * l0 * e * e
    ecc = p[P_E]
    kap = 1.0 + ecc * math.cos(theta)
    r = (1.0 - ecc * ecc) ** 1.5
    phi = kap * kap / r
    return phi * (t2 - _frame_energy(q, p)) + (kap / r) * _gravity_potential(q, p) + vt / phi


@jit
def tether_state(y, p, lij, lam):
    """Stretched lengths and tensions of the four tethers.

    Parameters
    ----------
    y : (18,) float64
        State.
    p : (N_PARAMS,) float64
        Parameter vector.
    lij, lam : (4,) float64
        Out: l_ij (L_ref) and lambda_ij (units of m2 L_ref Omega^2, 0 when slack), order 11, 12, 21, 22.
    """
    G = np.empty((4, NQ))
    _tensions(y[:NQ], p, lij, G, lam)


def equilibrium(params: SpatialParams, tol: float = 1e-13, max_iter: int = 50) -> np.ndarray:
    """The equilibrium configuration near the upright one (Newton on q'' = 0 at rest), on the
    circular orbit (also for an elliptic one: there it is the start of the forced motion).

    Parameters
    ----------
    params : SpatialParams
        The system.
    tol : float
        Convergence threshold on the Newton step (rad, L_ref).
    max_iter : int
        Newton iterations before giving up.

    Returns
    -------
    (9,) ndarray
        q_e. For the paper's geometry with symmetric tethers all angles are 0 and l = l_e.

    Raises
    ------
    ValueError
        When Newton does not converge (no taut equilibrium near the upright one).
    """
    from scipy.optimize import brentq

    from ..params import equilibrium_length_symmetric

    pl = params.planar
    p = params.as_array()
    p[P_E] = 0.0  # on an elliptic orbit: the equilibrium of the circular orbit of the same mean motion
    q = np.zeros(NQ)
    y = np.zeros(NSTATE)

    def accel(qq):
        y[:NQ] = qq
        return derivative(0.0, y, p)[NQ:]

    def accel_l(length):
        qq = np.zeros(NQ)
        qq[3] = length
        return accel(qq)[3]

    # the separation first, the angles at zero: l'' > 0 while the tethers are slack (the tidal force
    # pulls the pair apart), < 0 once they are stretched enough
    le = equilibrium_length_symmetric(pl.C, pl.k, pl.a, pl.l0)
    grid = np.linspace(0.25 * le, 4.0 * le, 400)
    vals = np.array([accel_l(v) for v in grid])
    change = np.nonzero((vals[:-1] > 0.0) & (vals[1:] <= 0.0))[0]
    q[3] = brentq(accel_l, grid[change[0]], grid[change[0] + 1], xtol=1e-14) if change.size else le
    step = np.full(NQ, np.inf)
    for _ in range(max_iter):
        r = accel(q)
        if not np.all(np.isfinite(r)):
            break
        J = np.empty((NQ, NQ))
        for j in range(NQ):
            h = 1e-7 * max(1.0, abs(q[j]))
            qp, qm = q.copy(), q.copy()
            qp[j] += h
            qm[j] -= h
            J[:, j] = (accel(qp) - accel(qm)) / (2.0 * h)
        step = np.linalg.lstsq(J, -r, rcond=None)[0]  # minimum norm: neutral directions (a spherical body)
        q += step
        if np.max(np.abs(step)) < tol:
            return q
    raise ValueError(f"params: no equilibrium found near the upright configuration within {max_iter} "
                     f"Newton iterations (last step {np.max(np.abs(step)):.3g})")


def jacobian(params: SpatialParams, y=None, h: float = 1e-6) -> np.ndarray:
    """The Jacobian dF/dy of the right-hand side by central differences.

    Parameters
    ----------
    params : SpatialParams
        The system.
    y : (18,) array-like or None
        The state (None: the equilibrium at rest of :func:`equilibrium`).
    h : float
        Difference step, relative to max(1, |y_k|) (rad, L_ref or per rad).

    Returns
    -------
    (18, 18) ndarray
        J[i, k] = dF_i/dy_k; its eigenvalues at the equilibrium are the linear modes (units of the
        orbit rate).
    """
    p = params.as_array()
    if y is None:
        y = np.zeros(NSTATE)
        y[:NQ] = equilibrium(params)
    y = np.array(y, dtype=float)
    J = np.empty((NSTATE, NSTATE))
    for k in range(NSTATE):
        dk = h * max(1.0, abs(y[k]))
        yp, ym = y.copy(), y.copy()
        yp[k] += dk
        ym[k] -= dk
        J[:, k] = (derivative(0.0, yp, p) - derivative(0.0, ym, p)) / (2.0 * dk)
    return J
