"""Compiled right-hand side, tether geometry, Jacobi integral, Jacobians and equilibrium.

The model layer: every function is compiled with the package's jit settings
(:mod:`twinsat_gym.jit`) over plain float64 arrays or scalars.

State ``y`` (8,): ``[alpha1, alpha2, beta, l, alpha1', alpha2', beta', l']`` -- angles in rad,
``l = L/L_ref`` dimensionless, ``' = d/dtheta``. On the circular orbit theta = Omega t (rad of
orbit); on an elliptic orbit (``e > 0``) theta is the true anomaly nu (rad from perigee).

Parameter vector ``p`` (14,): ``[C, k, g, Ir1, Ir2, a11, a12, a21, a22, l110, l120, l210, l220, e]``
(see :meth:`twinsat_gym.SystemParams.as_array`). Tether geometry (offsets ``a_ij`` and unstretched
lengths ``l_ij0``) is read from ``p`` on every call, so a caller may change it between steps (the
actuated schemes) without recompiling.

Equations (EQUATIONS.md, Eqs. 4-8 and 14), with s_i = sin(alpha_i - beta), c_i = cos(...),
sigma_j = (-1)^j (j = 1: -1, j = 2: +1):

    l_ij   = sqrt(a_ij^2 + l^2 + 2 sigma_j a_ij l s_i)
    eps_ij = l_ij / l_ij0 - 1,     lambda_ij = C eps_ij if eps_ij > 0 else 0
    M_i = sum_j sigma_j a_ij lambda_ij / l_ij,    N = sum_ij lambda_ij (l + sigma_j a_ij s_i) / l_ij
    alpha1'' =  3 Ir1 sin(a1) cos(a1) / kappa - w M_1 l c_1 - psi (1 + alpha1')
    alpha2'' =  3 Ir2 sin(a2) cos(a2) / kappa - w g M_2 l c_2 - psi (1 + alpha2')
    beta''   = -3 sin(b) cos(b) / kappa - (2 l'/l + psi) (1 + beta') + w k (M_1 c_1 + M_2 c_2) / l
    l''      =  [(1 + beta')^2 - (1 - 3 cos^2 b) / kappa] l - w k N - psi l'

with the orbit factors (:func:`orbit_factors`) of the true anomaly nu and the eccentricity e,
kappa = 1 + e cos nu, psi = -2 e sin nu / kappa and w = (1 - e^2)^3 / kappa^4 (``docs/equations.md``
derives them). On the circular orbit kappa = w = 1 and psi = 0: the paper's equations, evaluated
with the same floating-point operations as before the elliptic extension.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ..jit import jit
from .vecmath import sincos, sqrt

NSTATE = 8

#: the orbit factors (psi, 1/kappa, w) of the circular orbit
CIRCULAR = (0.0, 1.0, 1.0)


@jit(inline=True)
def orbit_factors(nu, e):
    """The orbit factors ``(psi, 1/kappa, w)`` of the equations of motion at true anomaly ``nu``
    (rad from perigee) on an orbit of eccentricity ``e``: kappa = 1 + e cos nu, psi = -2 e sin nu /
    kappa (the frame's angular acceleration over its rate squared, d ln(nu_dot)/d nu),
    1/kappa (the gravity gradient mu/R^3 over nu_dot^2) and w = (1 - e^2)^3 / kappa^4 (the mean
    motion squared over nu_dot^2, which scales the tether forces, C being defined with the mean
    motion). At e = 0 exactly :data:`CIRCULAR`."""
    s, c = sincos(nu)
    ik = 1.0 / (1.0 + e * c)
    eta = 1.0 - e * e
    ik2 = ik * ik
    return -2.0 * e * s * ik, ik, eta * eta * eta * (ik2 * ik2)


@jit(inline=True)
def tether_length(a, l, s, sg):
    """The stretched length l_ij = sqrt(a_ij^2 + l^2 + 2 sigma_j a_ij l s_i) of one tether (Eq. 14),
    for offset ``a`` (L_ref), separation ``l`` (L_ref), ``s`` = sin(alpha_i - beta) and sign ``sg``
    (sigma_j = -1, +1); 0 where rounding leaves no positive square. The one implementation of the
    law of cosines of the model: the right-hand side, the strains, the Jacobi integral, the
    Jacobians and the environment's post-step all call it. Branch-free (vectorizable ``sqrt``,
    bit-identical to ``math.sqrt``)."""
    q = a * a + l * l + 2.0 * sg * a * l * s
    return sqrt(q) if q > 0.0 else 0.0


@jit(inline=True)
def tether_stretch(a, l0, l, s, sg):
    """One tether's stretched length l_ij (:func:`tether_length`) and strain eps_ij = l_ij / l_ij0 - 1
    for rest length ``l0``."""
    r = tether_length(a, l, s, sg)
    return r, r / l0 - 1.0


@jit(nrt=False)
def tether_geometry(y, p, lij, eps, lam):
    """Stretched lengths l_ij, strains eps_ij and tensions lambda_ij (Eq. 14, Eq. 8).

    Writes into the flat (4,) arrays ``lij``, ``eps``, ``lam`` in the order 11, 12, 21, 22.
    Slack tethers (eps <= 0) carry no tension. All quantities dimensionless
    (lambda_ij is the tension divided by m2 L_ref Omega^2).
    """
    l = y[3]
    C = p[0]
    for i in range(2):
        phi = y[i] - y[2]
        s = math.sin(phi)
        for j in range(2):
            sg = -1.0 if j == 0 else 1.0
            r, e = tether_stretch(p[5 + 2 * i + j], p[9 + 2 * i + j], l, s, sg)
            lij[2 * i + j] = r
            eps[2 * i + j] = e
            lam[2 * i + j] = C * e if e > 0.0 else 0.0


@jit(inline=True)
def _tether_pull(a, l0, l, s, sg, C):
    """One tether's contributions (sigma_j a_ij lambda_ij / l_ij, lambda_ij (l + sigma_j a_ij s_i) / l_ij)
    to M_i and N, with lambda_ij / l_ij = C (l_ij - l_ij0) / (l_ij0 l_ij) when taut and 0 when slack
    (one division, and l_ij - l_ij0 is exact near the slack point where 1/l_ij0 - 1/l_ij cancels)."""
    r = tether_length(a, l, s, sg)
    T = C * (r - l0) / (l0 * r)
    T = T if r > l0 else 0.0  # taut: eps = r/l0 - 1 > 0
    return sg * a * T, T * (l + sg * a * s)


@jit(inline=True)
def rhs_point(x, q, orb):
    """The equations of motion on scalars: the 8 derivatives d/dtheta of the state tuple
    ``x = (alpha1, alpha2, beta, l, alpha1', alpha2', beta', l')`` for the parameter tuple ``q``
    (the first 13 entries of the parameter vector ``p``, module docstring) and the orbit factors
    ``orb`` (:func:`orbit_factors`; :data:`CIRCULAR` on the circular orbit).

    This is the single implementation of the model's right-hand side: :func:`rhs` calls it on
    arrays, and :func:`rhs_lanes` calls its three parts (:func:`rhs_trig`, :func:`rhs_pull`,
    :func:`rhs_accel`) in three loops over many systems, which LLVM vectorizes (branch-free
    arithmetic, :mod:`.vecmath` sin/cos/sqrt), with the same operations. It uses three sin/cos
    pairs (of alpha1, alpha2, beta; the differences alpha_i - beta by the addition theorems) and
    writes the tension per length as lambda/l_ij = C (l_ij - l_ij0) / (l_ij0 l_ij)."""
    trig = rhs_trig(x[0], x[1], x[2])
    pull = rhs_pull(trig, x[3], q[0], (q[5], q[6], q[7], q[8], q[9], q[10], q[11], q[12]))
    return rhs_accel(trig, x, (q[1], q[2], q[3], q[4]), pull, orb)


@jit(inline=True)
def rhs_trig(a1, a2, b):
    """Part 1 of :func:`rhs_point`: (sin, cos) of alpha1, alpha2 and beta."""
    sa1, ca1 = sincos(a1)
    sa2, ca2 = sincos(a2)
    sb, cb = sincos(b)
    return sa1, ca1, sa2, ca2, sb, cb


@jit(inline=True)
def rhs_pull(trig, l, C, geom):
    """Part 2 of :func:`rhs_point`: the tether sums M1, M2 (moments) and N (pull along l) from the
    trigonometry ``trig`` (:func:`rhs_trig`), the separation ``l``, the stiffness ``C`` and the
    geometry tuple ``geom = (a11, a12, a21, a22, l110, l120, l210, l220)``."""
    sa1, ca1, sa2, ca2, sb, cb = trig
    s1 = sa1 * cb - ca1 * sb  # sin(alpha1 - beta)
    s2 = sa2 * cb - ca2 * sb
    m11, n11 = _tether_pull(geom[0], geom[4], l, s1, -1.0, C)
    m12, n12 = _tether_pull(geom[1], geom[5], l, s1, 1.0, C)
    m21, n21 = _tether_pull(geom[2], geom[6], l, s2, -1.0, C)
    m22, n22 = _tether_pull(geom[3], geom[7], l, s2, 1.0, C)
    return m11 + m12, m21 + m22, ((n11 + n12) + n21) + n22


@jit(inline=True)
def rhs_accel(trig, x, par, pull, orb):
    """Part 3 of :func:`rhs_point`: the 8 derivatives from the trigonometry ``trig``, the state
    tuple ``x``, ``par = (k, g, Ir1, Ir2)``, the tether sums ``pull = (M1, M2, N)`` and the orbit
    factors ``orb = (psi, 1/kappa, w)`` (:func:`orbit_factors`). With :data:`CIRCULAR` every product
    by 1/kappa or w is exact and every psi term a zero, so the circular equations are evaluated
    with the same operations as without the factors."""
    sa1, ca1, sa2, ca2, sb, cb = trig
    l = x[3]
    dl = x[7]
    k, g, Ir1, Ir2 = par
    M1, M2, N = pull
    psi, ik, wt = orb
    M1 = wt * M1
    M2 = wt * M2
    c1 = ca1 * cb + sa1 * sb  # cos(alpha1 - beta)
    c2 = ca2 * cb + sa2 * sb
    inv_l = 1.0 / l
    w = 1.0 + x[6]
    return (x[4], x[5], x[6], dl,
            3.0 * Ir1 * sa1 * ca1 * ik - M1 * l * c1 - psi * (1.0 + x[4]),
            3.0 * Ir2 * sa2 * ca2 * ik - g * M2 * l * c2 - psi * (1.0 + x[5]),
            -3.0 * sb * cb * ik - 2.0 * w * dl * inv_l + k * (M1 * c1 + M2 * c2) * inv_l - psi * w,
            (w * w - (1.0 - 3.0 * cb * cb) * ik) * l - k * (wt * N) - psi * dl)


#: rows of the ``work`` field of the lanes that :func:`rhs_lanes` uses: 6 sin/cos, then M1, M2, N
RHS_WORK_ROWS = 9


def _rhs_lanes_for(elliptic):
    """The lane form of the right-hand side on the circular orbit (``elliptic`` False: the orbit
    factors are the constants :data:`CIRCULAR`) or on an elliptic one (True: they are read from the
    lanes' field ``orb`` (3, TILE), which the input function
    :func:`~twinsat_gym.dynamics.inputs.ramp_orbit_lanes` fills at each stage). One source, two
    compiled variants: the circular one does no work for the orbit."""

    @jit(nrt=False, variant="orbit" if elliptic else "circular")
    def rhs_lanes(lanes, nl):
        """The right-hand side dy = f(y, u, p) of many systems at once, laid out as lanes (one row of
        TILE lanes per quantity) in the integrator's tile record
        (:data:`twinsat_gym.dynamics.integrators.LANES`): reads the states ``ys`` (8, TILE), the input
        ``geom`` (8, TILE), i.e. the geometry (a11, a12, a21, a22, l110, l120, l210, l220), ``par``
        (6, TILE), the entries C, k, g, Ir1, Ir2, e of ``p``, and (elliptic variant) the orbit factors
        ``orb`` (3, TILE); writes the derivatives of lanes 0..nl-1 into
        ``k`` (8, TILE), with intermediates in ``work`` (:data:`RHS_WORK_ROWS`, TILE).

        :func:`rhs_point`, as three loops over the lanes (its three parts), which LLVM vectorizes. The
        split is for speed: one loop over the whole right-hand side is a ~300-instruction dependency
        chain per 4 lanes that the out-of-order core cannot overlap with the next 4 (``docs/performance.md``);
        results are bit-identical to :func:`rhs_point` lane by lane. The row-by-row stores of each part's
        tuple keep the loops vectorizable, and so does the layout: the fields of one record sit at
        constant offsets from one pointer, which is what lets LLVM prove the loops' stores and loads
        independent and vectorize them (separate arrays are several times slower; ``docs/performance.md``)."""
        y = lanes.ys
        geom = lanes.geom
        par = lanes.par
        work = lanes.work
        dy = lanes.k
        orb = lanes.orb
        for e in range(nl):
            t = rhs_trig(y[0, e], y[1, e], y[2, e])
            work[0, e] = t[0]  # row by row, not a loop over a tuple: a tuple indexed by a variable
            work[1, e] = t[1]  # is spilled to memory, and the lane loop no longer vectorizes
            work[2, e] = t[2]
            work[3, e] = t[3]
            work[4, e] = t[4]
            work[5, e] = t[5]
        for e in range(nl):
            m = rhs_pull((work[0, e], work[1, e], work[2, e], work[3, e], work[4, e], work[5, e]), y[3, e], par[0, e],
                         (geom[0, e], geom[1, e], geom[2, e], geom[3, e], geom[4, e], geom[5, e], geom[6, e],
                          geom[7, e]))
            work[6, e] = m[0]
            work[7, e] = m[1]
            work[8, e] = m[2]
        for e in range(nl):
            r = rhs_accel((work[0, e], work[1, e], work[2, e], work[3, e], work[4, e], work[5, e]),
                          (y[0, e], y[1, e], y[2, e], y[3, e], y[4, e], y[5, e], y[6, e], y[7, e]),
                          (par[1, e], par[2, e], par[3, e], par[4, e]), (work[6, e], work[7, e], work[8, e]),
                          (orb[0, e], orb[1, e], orb[2, e]) if elliptic else CIRCULAR)
            dy[0, e] = r[0]
            dy[1, e] = r[1]
            dy[2, e] = r[2]
            dy[3, e] = r[3]
            dy[4, e] = r[4]
            dy[5, e] = r[5]
            dy[6, e] = r[6]
            dy[7, e] = r[7]

    return rhs_lanes


#: the right-hand side on lanes, circular orbit (the environment's and the batched RK4's model)
rhs_lanes = _rhs_lanes_for(False)
#: the right-hand side on lanes with the orbit factors of each lane (elliptic orbits)
rhs_lanes_orbit = _rhs_lanes_for(True)


@jit
def rhs(theta, y, p, dy):
    """dy/dtheta of the full nonlinear model into ``dy`` (8,) (:func:`rhs_point` on arrays) at
    ``theta`` (rad; the true anomaly from perigee, which matters only on an elliptic orbit,
    ``p[13] > 0``; the circular model is autonomous)."""
    e = p[13]
    orb = CIRCULAR if e == 0.0 else orbit_factors(theta, e)
    r = rhs_point((y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7]),
                  (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12]), orb)
    for i in range(8):
        dy[i] = r[i]


@jit
def rhs_variational(theta, z, p, dz):
    """The model with its variational equations: ``z`` (72,) holds the state y (8) and the
    state-transition matrix Phi (8, 8) row-major; writes dy = f(theta, y) (the same operations as
    :func:`rhs`) and dPhi = J(theta, y) Phi (the analytic Jacobian of :func:`jacobian_at`, its
    trigonometry taken from the right-hand side's by the addition theorems, so equal to it within
    rounding) into ``dz`` (72,). Integrated from Phi = I over one orbit it gives the monodromy matrix
    of a periodic orbit. The upper half of J is [0 I] (the rates), so the upper half of dPhi is the
    lower half of Phi."""
    e = p[13]
    orb = CIRCULAR if e == 0.0 else orbit_factors(theta, e)
    x = (z[0], z[1], z[2], z[3], z[4], z[5], z[6], z[7])
    trig = rhs_trig(x[0], x[1], x[2])
    pull = rhs_pull(trig, x[3], p[0], (p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12]))
    r = rhs_accel(trig, x, (p[1], p[2], p[3], p[4]), pull, orb)
    for i in range(8):
        dz[i] = r[i]
    sa1, ca1, sa2, ca2, sb, cb = trig
    tr = (sa1 * cb - ca1 * sb, ca1 * cb + sa1 * sb, sa2 * cb - ca2 * sb, ca2 * cb + sa2 * sb,
          ca1 * ca1 - sa1 * sa1, ca2 * ca2 - sa2 * sa2, cb * cb - sb * sb, sb, cb)
    rows = _jacobian_rows(z, p, orb, tr)
    for i in range(4):
        for j in range(8):
            dz[8 + 8 * i + j] = z[8 + 8 * (i + 4) + j]
    for i in range(4):
        row = rows[i]
        for j in range(8):
            acc = 0.0
            for m in range(8):
                acc += row[m] * z[8 + 8 * m + j]
            dz[40 + 8 * i + j] = acc


@jit(inline=True)
def _energy_parts(y, p):
    """The Jacobi integral's three parts in units of Ix1 Omega^2: the rate terms
    T2 = 1/2 m* (l'^2 + l^2 beta'^2) + 1/2 alpha1'^2 + 1/2 alpha2'^2 / g, the gravity-gradient and
    centrifugal potential Vg = 3/4 Ir1 cos 2 alpha1 + 3/4 (Ir2/g) cos 2 alpha2
    + 1/2 m* (1 - 3 cos^2 beta) l^2 and the elastic energy Vt = 1/2 C sum l_ij0 eps_ij^2 (taut)."""
    a1 = y[0]
    a2 = y[1]
    b = y[2]
    l = y[3]
    g = p[2]
    ms = 1.0 / p[1]
    t2 = 0.5 * ms * (y[7] ** 2 + l * l * y[6] ** 2) + 0.5 * y[4] ** 2 + 0.5 * y[5] ** 2 / g
    vg = 0.75 * p[3] * math.cos(2.0 * a1) + 0.75 * (p[4] / g) * math.cos(2.0 * a2)
    vg += 0.5 * ms * (1.0 - 3.0 * math.cos(b) ** 2) * l * l
    C = p[0]
    vt = 0.0
    for i in range(2):
        s = math.sin(y[i] - b)
        for j in range(2):
            sg = -1.0 if j == 0 else 1.0
            l0 = p[9 + 2 * i + j]
            e = tether_length(p[5 + 2 * i + j], l, s, sg) / l0 - 1.0
            if e > 0.0:
                vt += 0.5 * C * l0 * e * e
    return t2, vg, vt


@jit(nrt=False)
def jacobi(y, p):
    """Jacobi integral h = T2 - T0 + V in units of Ix1 Omega^2 (EQUATIONS.md), constant for the
    passive system with constant parameters on the circular orbit (the eccentricity ``p[13]`` is
    not read; :func:`energy` is the elliptic generalization)."""
    t2, vg, vt = _energy_parts(y, p)
    return t2 - 0.5 * y[3] * y[3] / p[1] + vg + vt


@jit(nrt=False)
def energy(theta, y, p):
    """The energy function h = sum_q q' dL/dq' - L of the model in the independent variable
    ``theta`` (rad; the true anomaly on an elliptic orbit), in units of Ix1 n^2 (n the mean
    motion), shifted by the constant 1/2 (1 + 1/g) so that on the circular orbit it is
    :func:`jacobi` exactly. With L(q, q', nu) = phi T(q, q') - V(q, nu) / phi, phi = nu'(t)/n =
    kappa^2 / (1 - e^2)^(3/2) (``docs/equations.md``):

        h = phi (T2 - 1/2 m* l^2 - 1/2 (1 + 1/g)) + kappa / (1 - e^2)^(3/2) Vg + Vt / phi + 1/2 (1 + 1/g)

    (parts as in :func:`_energy_parts`). It is not conserved at e > 0: dh/dnu = -dL/dnu, the
    energy balance the tests check along trajectories."""
    e = p[13]
    if e == 0.0:
        return jacobi(y, p)
    t2, vg, vt = _energy_parts(y, p)
    c0 = 0.5 * (1.0 + 1.0 / p[2])
    kap = 1.0 + e * math.cos(theta)
    r = (1.0 - e * e) ** 1.5
    phi = kap * kap / r
    return phi * (t2 - 0.5 * y[3] * y[3] / p[1] - c0) + (kap / r) * vg + vt / phi + c0


@jit(inline=True)
def _phase_trig(y):
    """(sin phi_1, cos phi_1, sin phi_2, cos phi_2) of phi_i = alpha_i - beta, by the library's
    sin and cos (the Jacobians' own evaluation)."""
    return math.sin(y[0] - y[2]), math.cos(y[0] - y[2]), math.sin(y[1] - y[2]), math.cos(y[1] - y[2])


@jit
def _tether_partials(y, p, out):
    """Per-satellite sums and their partial derivatives, for the analytic Jacobians.

    ``out`` (2, 13): for satellite i, columns
    0 M_i, 1 dM_i/dl, 2 dM_i/dphi_i, 3 N_i (its share of N), 4 dN_i/dl, 5 dN_i/dphi_i,
    6-7 dM_i/da_ij (j=1,2), 8-9 dN_i/da_ij, 10-11 dM_i/dl_ij0, 12 unused.
    dN_i/dl_ij0 is returned in a separate pass (``_dn_dl0``) to keep the layout small.
    """
    _tether_partials_trig(y, p, out, _phase_trig(y))


@jit(inline=True)
def _tether_terms(a, l0, l, s, c, sg, C):
    """One tether's terms of the partial sums (:func:`_tether_partials`): (M, dM/dl, dM/dphi, N,
    dN/dl, dN/dphi, dM/da, dN/da, dM/dl0) of satellite i's sums from tether ij, zeros if it is slack."""
    r = tether_length(a, l, s, sg)
    e = r / l0 - 1.0
    if e <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    T = C * (1.0 / l0 - 1.0 / r)  # lambda / l_ij
    dT_dr = C / (r * r)
    dT_dl0 = -C / (l0 * l0)
    dr_dl = (l + sg * a * s) / r
    dr_dphi = sg * a * l * c / r
    dr_da = (a + sg * l * s) / r
    w = l + sg * a * s  # N contribution factor
    return (sg * a * T, sg * a * dT_dr * dr_dl, sg * a * dT_dr * dr_dphi, T * w, dT_dr * dr_dl * w + T,
            dT_dr * dr_dphi * w + T * sg * a * c, sg * (a * dT_dr * dr_da + T), dT_dr * dr_da * w + T * sg * s,
            sg * a * dT_dl0)


@jit(inline=True)
def _satellite_partials(i, y, p, s, c):
    """Satellite i's row of :func:`_tether_partials` (13 values) from sin and cos of phi_i."""
    l = y[3]
    C = p[0]
    t1 = _tether_terms(p[5 + 2 * i], p[9 + 2 * i], l, s, c, -1.0, C)
    t2 = _tether_terms(p[6 + 2 * i], p[10 + 2 * i], l, s, c, 1.0, C)
    return ((0.0 + t1[0]) + t2[0], (0.0 + t1[1]) + t2[1], (0.0 + t1[2]) + t2[2], (0.0 + t1[3]) + t2[3],
            (0.0 + t1[4]) + t2[4], (0.0 + t1[5]) + t2[5], t1[6], t2[6], t1[7], t2[7], t1[8], t2[8], 0.0)


@jit(inline=True)
def _tether_partials_trig(y, p, out, sc):
    """:func:`_tether_partials` with ``sc`` = (sin phi_1, cos phi_1, sin phi_2, cos phi_2) given."""
    r0 = _satellite_partials(0, y, p, sc[0], sc[1])
    r1 = _satellite_partials(1, y, p, sc[2], sc[3])
    for col in range(13):
        out[0, col] = r0[col]
        out[1, col] = r1[col]


@jit
def _dn_dl0(y, p, out):
    """dN/dl_ij0 into out (4,)."""
    l = y[3]
    C = p[0]
    for i in range(2):
        s = math.sin(y[i] - y[2])
        for j in range(2):
            sg = -1.0 if j == 0 else 1.0
            a = p[5 + 2 * i + j]
            l0 = p[9 + 2 * i + j]
            e = tether_length(a, l, s, sg) / l0 - 1.0
            out[2 * i + j] = (-C / (l0 * l0)) * (l + sg * a * s) if e > 0.0 else 0.0


@jit
def jacobian(y, p, J):
    """Analytic state Jacobian d(dy/dtheta)/dy into ``J`` (8, 8) on the circular orbit (the
    eccentricity ``p[13]`` is not read: this is the linearization of the paper's autonomous model;
    :func:`jacobian_at` is the elliptic one). Exact where all tethers are strictly taut or strictly
    slack (the tension has a kink at eps = 0)."""
    _jacobian(y, p, J, CIRCULAR)


@jit
def jacobian_at(theta, y, p, J):
    """:func:`jacobian` of the model at ``theta`` (the true anomaly, rad from perigee) on the orbit
    of eccentricity ``p[13]``: the matrix of the variational equations of the periodic orbit."""
    e = p[13]
    _jacobian(y, p, J, CIRCULAR if e == 0.0 else orbit_factors(theta, e))


@jit
def _jacobian(y, p, J, orb):
    b = y[2]
    sc = _phase_trig(y)
    tr = (sc[0], sc[1], sc[2], sc[3], math.cos(2.0 * y[0]), math.cos(2.0 * y[1]), math.cos(2.0 * b), math.sin(b),
          math.cos(b))
    _jacobian_trig(y, p, J, orb, tr)


@jit(inline=True)
def _jacobian_trig(y, p, J, orb, tr):
    """The analytic Jacobian (:func:`jacobian_at`) into ``J`` with the trigonometry given: ``tr`` =
    (sin phi_1, cos phi_1, sin phi_2, cos phi_2, cos 2 alpha1, cos 2 alpha2, cos 2 beta, sin beta,
    cos beta), phi_i = alpha_i - beta."""
    rows = _jacobian_rows(y, p, orb, tr)
    for r_ in range(4):
        for c_ in range(8):
            J[r_, c_] = 1.0 if c_ == r_ + 4 else 0.0
    for c_ in range(8):
        J[4, c_] = rows[0][c_]
        J[5, c_] = rows[1][c_]
        J[6, c_] = rows[2][c_]
        J[7, c_] = rows[3][c_]


@jit(inline=True)
def _jacobian_rows(y, p, orb, tr):
    """Rows 4-7 of the analytic Jacobian (the accelerations'; rows 0-3 are [0 I]) as four 8-tuples,
    with the trigonometry ``tr`` of :func:`_jacobian_trig`."""
    P0 = _satellite_partials(0, y, p, tr[0], tr[1])
    P1 = _satellite_partials(1, y, p, tr[2], tr[3])
    psi, ik, w = orb
    l = y[3]
    db = y[6]
    dl = y[7]
    k = p[1]
    g = p[2]
    s1, c1, s2, c2 = tr[0], tr[1], tr[2], tr[3]
    M1, M1l, M1p = w * P0[0], w * P0[1], w * P0[2]
    M2, M2l, M2p = w * P1[0], w * P1[1], w * P1[2]
    N1l, N1p = w * P0[4], w * P0[5]
    N2l, N2p = w * P1[4], w * P1[5]
    # alpha1'' = 3 Ir1 s c / kappa - w M1 l c1 - psi (1 + alpha1')
    d1 = l * (M1p * c1 - M1 * s1)  # d(w M1 l c1)/dphi1
    row4 = (3.0 * p[3] * tr[4] * ik - d1, 0.0, d1, -(M1l * l + M1) * c1, 0.0 - psi, 0.0, 0.0, 0.0)
    d2 = g * l * (M2p * c2 - M2 * s2)
    row5 = (0.0, 3.0 * p[4] * tr[5] * ik - d2, d2, -g * (M2l * l + M2) * c2, 0.0, 0.0 - psi, 0.0, 0.0)
    # beta''
    e1 = k * (M1p * c1 - M1 * s1) / l
    e2 = k * (M2p * c2 - M2 * s2) / l
    row6 = (e1, e2, -3.0 * tr[6] * ik - e1 - e2,
            2.0 * (1.0 + db) * dl / (l * l) + k * (M1l * c1 + M2l * c2) / l - k * (M1 * c1 + M2 * c2) / (l * l),
            0.0, 0.0, -2.0 * dl / l - psi, -2.0 * (1.0 + db) / l)
    # l''
    cb = tr[8]
    row7 = (-k * N1p, -k * N2p, -6.0 * cb * tr[7] * l * ik + k * (N1p + N2p),
            (1.0 + db) ** 2 - (1.0 - 3.0 * cb * cb) * ik - k * (N1l + N2l), 0.0, 0.0, 2.0 * (1.0 + db) * l, 0.0 - psi)
    return row4, row5, row6, row7


@jit
def input_jacobian(y, p, B):
    """Analytic d(dy/dtheta)/d(geometry) into ``B`` (8, 8) on the circular orbit (``p[13]`` not
    read; :func:`input_jacobian_at` is the elliptic one): columns 0-3 the offsets a_11, a_12, a_21,
    a_22, columns 4-7 the unstretched lengths l_110, l_120, l_210, l_220."""
    _input_jacobian(y, p, B, 1.0)


@jit
def input_jacobian_at(theta, y, p, B):
    """:func:`input_jacobian` at ``theta`` (the true anomaly, rad from perigee) on the orbit of
    eccentricity ``p[13]``: the tether forces scale with w = (1 - e^2)^3 / kappa^4."""
    e = p[13]
    _input_jacobian(y, p, B, 1.0 if e == 0.0 else orbit_factors(theta, e)[2])


@jit
def _input_jacobian(y, p, B, w):
    P = np.empty((2, 13))
    _tether_partials(y, p, P)
    dNl0 = np.empty(4)
    _dn_dl0(y, p, dNl0)
    b = y[2]
    l = y[3]
    k = p[1]
    g = p[2]
    for r_ in range(8):
        for c_ in range(8):
            B[r_, c_] = 0.0
    c = np.empty(2)
    c[0] = math.cos(y[0] - b)
    c[1] = math.cos(y[1] - b)
    for i in range(2):
        gi = 1.0 if i == 0 else g
        for j in range(2):
            col_a = 2 * i + j
            col_l = 4 + 2 * i + j
            dMa = w * P[i, 6 + j]
            dNa = w * P[i, 8 + j]
            dMl0 = w * P[i, 10 + j]
            B[4 + i, col_a] = -gi * dMa * l * c[i]
            B[4 + i, col_l] = -gi * dMl0 * l * c[i]
            B[6, col_a] = k * dMa * c[i] / l
            B[6, col_l] = k * dMl0 * c[i] / l
            B[7, col_a] = -k * dNa
            B[7, col_l] = -k * (w * dNl0[2 * i + j])


@jit
def _static_residual(q, p, res):
    """The accelerations at rest in the configuration ``q`` (4,) on the circular orbit of the
    parameters' mean motion (the eccentricity is not read: the equilibrium of an elliptic orbit's
    parameters is that of the circular orbit, the centre of its forced periodic orbit)."""
    r = rhs_point((q[0], q[1], q[2], q[3], 0.0, 0.0, 0.0, 0.0),
                  (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12]), CIRCULAR)
    for i in range(4):
        res[i] = r[4 + i]


@jit
def solve_into(A, B, X):
    """X = A^-1 B for A (n, n), B and X (n, m), by Gaussian elimination with partial pivoting (A and B
    are not changed). Returns False when a pivot is zero or not finite (A singular)."""
    n = A.shape[0]
    m = B.shape[1]
    a = np.empty((n, n + m))
    for i in range(n):
        for j in range(n):
            a[i, j] = A[i, j]
        for j in range(m):
            a[i, n + j] = B[i, j]
    for c in range(n):
        piv = c
        for i in range(c + 1, n):
            if abs(a[i, c]) > abs(a[piv, c]):
                piv = i
        if not (abs(a[piv, c]) > 0.0 and math.isfinite(a[piv, c])):
            return False
        if piv != c:
            for j in range(n + m):
                a[c, j], a[piv, j] = a[piv, j], a[c, j]
        for i in range(c + 1, n):
            f = a[i, c] / a[c, c]
            for j in range(c, n + m):
                a[i, j] -= f * a[c, j]
    for k in range(m):
        for i in range(n - 1, -1, -1):
            t = a[i, n + k]
            for j in range(i + 1, n):
                t -= a[i, j] * X[j, k]
            X[i, k] = t / a[i, i]
    return True


@jit
def _solve4(J, res):
    """The Newton step dq = -A^-1 res of :func:`equilibrium`, A = J[4:8, 0:4] (the accelerations'
    dependence on the coordinates), by :func:`solve_into` (``np.linalg.solve`` cost most of the
    cold compile of the env's first reset). Returns dq as a tuple (4 floats); A singular gives NaN,
    which :func:`equilibrium` reports as not converged."""
    A = np.empty((4, 4))
    b = np.empty((4, 1))
    x = np.empty((4, 1))
    for i in range(4):
        for j in range(4):
            A[i, j] = J[4 + i, j]
        b[i, 0] = -res[i]
    if not solve_into(A, b, x):
        return math.nan, math.nan, math.nan, math.nan
    return x[0, 0], x[1, 0], x[2, 0], x[3, 0]


@jit
def equilibrium(p, l_guess):
    """Exact equilibrium (alpha1, alpha2, beta, l) with all rates zero, by Newton's method with the
    analytic Jacobian, starting from alpha = beta = 0, l = ``l_guess``.

    For the paper's symmetric geometry the angles are exactly zero and l solves
    3 = k sum lambda_ij/l_ij; asymmetric offsets or lengths tilt it. Returns ``(q, ok)`` with
    q (4,) and ok True when the residual fell below 1e-12 relative and all tethers are taut.
    """
    q = np.zeros(4)
    q[3] = l_guess
    y = np.zeros(8)
    res = np.empty(4)
    J = np.empty((8, 8))
    ok = False
    for _ in range(100):
        _static_residual(q, p, res)
        for i in range(4):
            y[i] = q[i]
        nrm = 0.0
        for i in range(4):
            nrm = max(nrm, abs(res[i]))
        # lambda = C (r/l0 - 1) carries a rounding error of about C * 1e-16
        tol = 1e-12 * (3.0 * q[3] + 1.0) + 1e-14 * p[0]
        if nrm <= tol:
            ok = True
            break
        jacobian(y, p, J)
        dq = _solve4(J, res)
        # damp large steps in l to stay in the taut region
        lim = 0.1 * q[3]
        mx = abs(dq[3])
        fac = 1.0 if mx <= lim else lim / mx
        for i in range(4):
            q[i] += fac * dq[i]
    if ok:
        lij = np.empty(4)
        eps = np.empty(4)
        lam = np.empty(4)
        for i in range(4):
            y[i] = q[i]
        tether_geometry(y, p, lij, eps, lam)
        for i in range(4):
            if eps[i] <= 0.0:
                ok = False
    return q, ok


@jit(parallel=True)
def rhs_batch(Y, P, dY):
    """Batched right-hand side: ``Y`` (n, 8), ``P`` (n, 14) -> ``dY`` (n, 8)."""
    for m in prange(Y.shape[0]):
        rhs(0.0, Y[m], P[m], dY[m])


@jit
def jacobi_batch(Y, P, out):
    """Jacobi integral for each row: ``Y`` (n, 8), ``P`` (n, 14) or (1, 14) -> ``out`` (n,).
    Serial: for one trajectory this is cheaper than waking a thread pool."""
    single = P.shape[0] == 1
    for m in range(Y.shape[0]):
        out[m] = jacobi(Y[m], P[0] if single else P[m])


@jit
def energy_batch(T, Y, P, out):
    """:func:`energy` for each row at ``T`` (n,) (rad): ``Y`` (n, 8), ``P`` (n, 14) or (1, 14) ->
    ``out`` (n,) (serial). On the circular orbit this is :func:`jacobi_batch`."""
    single = P.shape[0] == 1
    for m in range(Y.shape[0]):
        out[m] = energy(T[m], Y[m], P[0] if single else P[m])


@jit
def geometry_batch(Y, P, L, E, LAM):
    """Tether geometry for each row: ``Y`` (n, 8), ``P`` (n, 14) or (1, 14) -> (n, 4) arrays (serial)."""
    single = P.shape[0] == 1
    for m in range(Y.shape[0]):
        tether_geometry(Y[m], P[0] if single else P[m], L[m], E[m], LAM[m])
