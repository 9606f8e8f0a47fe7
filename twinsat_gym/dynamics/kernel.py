"""Compiled right-hand side, tether geometry, Jacobi integral, Jacobians and equilibrium.

All functions are numba ``njit(cache=True, error_model="numpy")`` over plain float64 arrays. The
numpy error model makes a float division by zero give inf/NaN instead of raising; under the
default ("python") every division carries a zero test that costs up to 8x in small kernels. No
NaN escapes unnoticed this way: every integrator and environment step checks the state for
finiteness and stops with a stated reason. Kernels that allocate nothing and are called per row
or per stage are compiled with ``_nrt=False``: without numba's runtime their array arguments are
not reference-counted, which saves an atomic increment/decrement pair per array and call.

State ``y`` (8,): ``[alpha1, alpha2, beta, l, alpha1', alpha2', beta', l']`` -- angles in rad,
``l = L/L_ref`` dimensionless, ``' = d/dtheta`` with theta = Omega t (rad of orbit).

Parameter vector ``p`` (13,): ``[C, k, g, Ir1, Ir2, a11, a12, a21, a22, l110, l120, l210, l220]``
(see :meth:`twinsat_gym.SystemParams.as_array`). Tether geometry (offsets ``a_ij`` and unstretched
lengths ``l_ij0``) is read from ``p`` on every call, so a caller may change it between steps (the
actuated schemes) without recompiling.

Equations (EQUATIONS.md, Eqs. 4-8 and 14), with s_i = sin(alpha_i - beta), c_i = cos(...),
sigma_j = (-1)^j (j = 1: -1, j = 2: +1):

    l_ij   = sqrt(a_ij^2 + l^2 + 2 sigma_j a_ij l s_i)
    eps_ij = l_ij / l_ij0 - 1,     lambda_ij = C eps_ij if eps_ij > 0 else 0
    M_i = sum_j sigma_j a_ij lambda_ij / l_ij,    N = sum_ij lambda_ij (l + sigma_j a_ij s_i) / l_ij
    alpha1'' =  3 Ir1 sin(a1) cos(a1) - M_1 l c_1
    alpha2'' =  3 Ir2 sin(a2) cos(a2) - g M_2 l c_2
    beta''   = -3 sin(b) cos(b) - 2 (1 + beta') l'/l + k (M_1 c_1 + M_2 c_2) / l
    l''      =  [(1 + beta')^2 - (1 - 3 cos^2 b)] l - k N
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .vecmath import sincos, sqrt

NSTATE = 8


@njit(inline="always", cache=True, error_model="numpy")
def tether_stretch(a, l0, l, s, sg):
    """One tether's stretched length l_ij and strain eps_ij = l_ij / l_ij0 - 1 (Eq. 14) for offset
    ``a``, rest length ``l0``, separation ``l``, ``s`` = sin(alpha_i - beta) and sign ``sg``
    (sigma_j = -1, +1); l_ij = 0 where the law of cosines gives no positive square. Branch-free
    (vectorizable sqrt, bit-identical to ``math.sqrt``), so the step kernels' tile loops use it too."""
    q = a * a + l * l + 2.0 * sg * a * l * s
    r = sqrt(q) if q > 0.0 else 0.0
    return r, r / l0 - 1.0


@njit(cache=True, error_model="numpy", _nrt=False)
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


@njit(inline="always", cache=True, error_model="numpy")
def _tether_pull(a, l0, ll, l, s, sg, C):
    """One tether's contributions (sigma_j a_ij lambda_ij / l_ij, lambda_ij (l + sigma_j a_ij s_i) / l_ij)
    to M_i and N, with lambda_ij / l_ij = C (l_ij - l_ij0) / (l_ij0 l_ij) when taut and 0 when slack
    (one division, and l_ij - l_ij0 is exact near the slack point where 1/l_ij0 - 1/l_ij cancels)."""
    r = sqrt(max(a * a + ll + 2.0 * sg * a * l * s, 0.0))
    T = C * (r - l0) / (l0 * r)
    T = T if r > l0 else 0.0  # taut: eps = r/l0 - 1 > 0
    return sg * a * T, T * (l + sg * a * s)


@njit(inline="always", cache=True, error_model="numpy")
def rhs_point(a1, a2, b, l, da1, da2, db, dl, C, k, g, Ir1, Ir2, a11, a12, a21, a22, l110, l120, l210, l220):
    """The equations of motion on scalars: returns the 8 derivatives d/dtheta of
    ``(alpha1, alpha2, beta, l, alpha1', alpha2', beta', l')``.

    This is the single implementation of the model's right-hand side: :func:`rhs` calls it on
    arrays, and the tile kernels of :mod:`.integrators` call its three parts (:func:`rhs_trig`,
    :func:`rhs_pull`, :func:`rhs_accel`) in three loops over many systems, which LLVM vectorizes
    (branch-free arithmetic, :mod:`.vecmath` sin/cos/sqrt), with the same operations. It uses three
    sin/cos pairs (of alpha1, alpha2, beta; the differences alpha_i - beta by the addition theorems)
    and writes the tension per length as lambda/l_ij = C (l_ij - l_ij0) / (l_ij0 l_ij)."""
    sa1, ca1, sa2, ca2, sb, cb = rhs_trig(a1, a2, b)
    M1, M2, N = rhs_pull(sa1, ca1, sa2, ca2, sb, cb, l, C, a11, a12, a21, a22, l110, l120, l210, l220)
    return rhs_accel(sa1, ca1, sa2, ca2, sb, cb, l, da1, da2, db, dl, k, g, Ir1, Ir2, M1, M2, N)


@njit(inline="always", cache=True, error_model="numpy")
def rhs_trig(a1, a2, b):
    """Part 1 of :func:`rhs_point`: (sin, cos) of alpha1, alpha2 and beta."""
    sa1, ca1 = sincos(a1)
    sa2, ca2 = sincos(a2)
    sb, cb = sincos(b)
    return sa1, ca1, sa2, ca2, sb, cb


@njit(inline="always", cache=True, error_model="numpy")
def rhs_pull(sa1, ca1, sa2, ca2, sb, cb, l, C, a11, a12, a21, a22, l110, l120, l210, l220):
    """Part 2 of :func:`rhs_point`: the tether sums M1, M2 (moments) and N (pull along l)."""
    s1 = sa1 * cb - ca1 * sb  # sin(alpha1 - beta)
    s2 = sa2 * cb - ca2 * sb
    ll = l * l
    m11, n11 = _tether_pull(a11, l110, ll, l, s1, -1.0, C)
    m12, n12 = _tether_pull(a12, l120, ll, l, s1, 1.0, C)
    m21, n21 = _tether_pull(a21, l210, ll, l, s2, -1.0, C)
    m22, n22 = _tether_pull(a22, l220, ll, l, s2, 1.0, C)
    return m11 + m12, m21 + m22, ((n11 + n12) + n21) + n22


@njit(inline="always", cache=True, error_model="numpy")
def rhs_accel(sa1, ca1, sa2, ca2, sb, cb, l, da1, da2, db, dl, k, g, Ir1, Ir2, M1, M2, N):
    """Part 3 of :func:`rhs_point`: the 8 derivatives from the trigonometry and the tether sums."""
    c1 = ca1 * cb + sa1 * sb  # cos(alpha1 - beta)
    c2 = ca2 * cb + sa2 * sb
    inv_l = 1.0 / l
    w = 1.0 + db
    return (da1, da2, db, dl,
            3.0 * Ir1 * sa1 * ca1 - M1 * l * c1,
            3.0 * Ir2 * sa2 * ca2 - g * M2 * l * c2,
            -3.0 * sb * cb - 2.0 * w * dl * inv_l + k * (M1 * c1 + M2 * c2) * inv_l,
            (w * w - (1.0 - 3.0 * cb * cb)) * l - k * N)


@njit(cache=True, error_model="numpy")
def rhs(theta, y, p, dy):
    """dy/dtheta of the full nonlinear model into ``dy`` (8,) (:func:`rhs_point` on arrays).
    ``theta`` (rad) is unused (autonomous model) but kept for the integrator interface."""
    r = rhs_point(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], p[0], p[1], p[2], p[3], p[4],
                  p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12])
    for i in range(8):
        dy[i] = r[i]


@njit(cache=True, error_model="numpy", _nrt=False)
def jacobi(y, p):
    """Jacobi integral h = T2 - T0 + V in units of Ix1 Omega^2 (EQUATIONS.md), constant for the
    passive system with constant parameters."""
    a1 = y[0]
    a2 = y[1]
    b = y[2]
    l = y[3]
    k = p[1]
    g = p[2]
    ms = 1.0 / k
    h = 0.5 * ms * (y[7] ** 2 + l * l * y[6] ** 2) + 0.5 * y[4] ** 2 + 0.5 * y[5] ** 2 / g
    h += -0.5 * ms * l * l + 0.75 * p[3] * math.cos(2.0 * a1) + 0.75 * (p[4] / g) * math.cos(2.0 * a2)
    h += 0.5 * ms * (1.0 - 3.0 * math.cos(b) ** 2) * l * l
    C = p[0]
    for i in range(2):
        s = math.sin(y[i] - b)
        for j in range(2):
            sg = -1.0 if j == 0 else 1.0
            a = p[5 + 2 * i + j]
            l0 = p[9 + 2 * i + j]
            q = a * a + l * l + 2.0 * sg * a * l * s
            r = math.sqrt(q) if q > 0.0 else 0.0
            e = r / l0 - 1.0
            if e > 0.0:
                h += 0.5 * C * l0 * e * e
    return h


@njit(cache=True, error_model="numpy")
def _tether_partials(y, p, out):
    """Per-satellite sums and their partial derivatives, for the analytic Jacobians.

    ``out`` (2, 13): for satellite i, columns
    0 M_i, 1 dM_i/dl, 2 dM_i/dphi_i, 3 N_i (its share of N), 4 dN_i/dl, 5 dN_i/dphi_i,
    6-7 dM_i/da_ij (j=1,2), 8-9 dN_i/da_ij, 10-11 dM_i/dl_ij0, 12 unused.
    dN_i/dl_ij0 is returned in a separate pass (``_dn_dl0``) to keep the layout small.
    """
    l = y[3]
    C = p[0]
    for i in range(2):
        for col in range(13):
            out[i, col] = 0.0
        phi = y[i] - y[2]
        s = math.sin(phi)
        c = math.cos(phi)
        for j in range(2):
            sg = -1.0 if j == 0 else 1.0
            a = p[5 + 2 * i + j]
            l0 = p[9 + 2 * i + j]
            r = math.sqrt(a * a + l * l + 2.0 * sg * a * l * s)
            e = r / l0 - 1.0
            if e <= 0.0:
                continue
            T = C * (1.0 / l0 - 1.0 / r)  # lambda / l_ij
            dT_dr = C / (r * r)
            dT_dl0 = -C / (l0 * l0)
            dr_dl = (l + sg * a * s) / r
            dr_dphi = sg * a * l * c / r
            dr_da = (a + sg * l * s) / r
            w = l + sg * a * s  # N contribution factor
            out[i, 0] += sg * a * T
            out[i, 1] += sg * a * dT_dr * dr_dl
            out[i, 2] += sg * a * dT_dr * dr_dphi
            out[i, 3] += T * w
            out[i, 4] += dT_dr * dr_dl * w + T
            out[i, 5] += dT_dr * dr_dphi * w + T * sg * a * c
            out[i, 6 + j] = sg * (a * dT_dr * dr_da + T)
            out[i, 8 + j] = dT_dr * dr_da * w + T * sg * s
            out[i, 10 + j] = sg * a * dT_dl0


@njit(cache=True, error_model="numpy")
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
            r = math.sqrt(a * a + l * l + 2.0 * sg * a * l * s)
            e = r / l0 - 1.0
            out[2 * i + j] = (-C / (l0 * l0)) * (l + sg * a * s) if e > 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def jacobian(y, p, J):
    """Analytic state Jacobian d(dy/dtheta)/dy into ``J`` (8, 8). Exact where all tethers are
    strictly taut or strictly slack (the tension has a kink at eps = 0)."""
    P = np.empty((2, 13))
    _tether_partials(y, p, P)
    a1 = y[0]
    a2 = y[1]
    b = y[2]
    l = y[3]
    db = y[6]
    dl = y[7]
    k = p[1]
    g = p[2]
    for r_ in range(8):
        for c_ in range(8):
            J[r_, c_] = 0.0
    for r_ in range(4):
        J[r_, r_ + 4] = 1.0
    s1 = math.sin(a1 - b)
    c1 = math.cos(a1 - b)
    s2 = math.sin(a2 - b)
    c2 = math.cos(a2 - b)
    M1, M1l, M1p = P[0, 0], P[0, 1], P[0, 2]
    M2, M2l, M2p = P[1, 0], P[1, 1], P[1, 2]
    N1l, N1p = P[0, 4], P[0, 5]
    N2l, N2p = P[1, 4], P[1, 5]
    # alpha1'' = 3 Ir1 s c - M1 l c1
    d1 = l * (M1p * c1 - M1 * s1)  # d(M1 l c1)/dphi1
    J[4, 0] = 3.0 * p[3] * math.cos(2.0 * a1) - d1
    J[4, 2] = d1
    J[4, 3] = -(M1l * l + M1) * c1
    d2 = g * l * (M2p * c2 - M2 * s2)
    J[5, 1] = 3.0 * p[4] * math.cos(2.0 * a2) - d2
    J[5, 2] = d2
    J[5, 3] = -g * (M2l * l + M2) * c2
    # beta''
    e1 = k * (M1p * c1 - M1 * s1) / l
    e2 = k * (M2p * c2 - M2 * s2) / l
    J[6, 0] = e1
    J[6, 1] = e2
    J[6, 2] = -3.0 * math.cos(2.0 * b) - e1 - e2
    J[6, 3] = 2.0 * (1.0 + db) * dl / (l * l) + k * (M1l * c1 + M2l * c2) / l - k * (M1 * c1 + M2 * c2) / (l * l)
    J[6, 6] = -2.0 * dl / l
    J[6, 7] = -2.0 * (1.0 + db) / l
    # l''
    cb = math.cos(b)
    J[7, 0] = -k * N1p
    J[7, 1] = -k * N2p
    J[7, 2] = -6.0 * cb * math.sin(b) * l + k * (N1p + N2p)
    J[7, 3] = (1.0 + db) ** 2 - (1.0 - 3.0 * cb * cb) - k * (N1l + N2l)
    J[7, 6] = 2.0 * (1.0 + db) * l


@njit(cache=True, error_model="numpy")
def input_jacobian(y, p, B):
    """Analytic d(dy/dtheta)/d(geometry) into ``B`` (8, 8): columns 0-3 the offsets a_11, a_12,
    a_21, a_22, columns 4-7 the unstretched lengths l_110, l_120, l_210, l_220."""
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
            dMa = P[i, 6 + j]
            dNa = P[i, 8 + j]
            dMl0 = P[i, 10 + j]
            B[4 + i, col_a] = -gi * dMa * l * c[i]
            B[4 + i, col_l] = -gi * dMl0 * l * c[i]
            B[6, col_a] = k * dMa * c[i] / l
            B[6, col_l] = k * dMl0 * c[i] / l
            B[7, col_a] = -k * dNa
            B[7, col_l] = -k * dNl0[2 * i + j]


@njit(cache=True, error_model="numpy")
def _static_residual(q, p, res, work_y, work_dy):
    for i in range(4):
        work_y[i] = q[i]
        work_y[4 + i] = 0.0
    rhs(0.0, work_y, p, work_dy)
    for i in range(4):
        res[i] = work_dy[4 + i]


@njit(cache=True, error_model="numpy")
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
    dy = np.empty(8)
    res = np.empty(4)
    J = np.empty((8, 8))
    ok = False
    for _ in range(100):
        _static_residual(q, p, res, y, dy)
        nrm = 0.0
        for i in range(4):
            nrm = max(nrm, abs(res[i]))
        # lambda = C (r/l0 - 1) carries a rounding error of about C * 1e-16
        tol = 1e-12 * (3.0 * q[3] + 1.0) + 1e-14 * p[0]
        if nrm <= tol:
            ok = True
            break
        jacobian(y, p, J)
        A = J[4:8, 0:4].copy()
        dq = np.linalg.solve(A, -res)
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


@njit(cache=True, parallel=True, error_model="numpy")
def rhs_batch(Y, P, dY):
    """Batched right-hand side: ``Y`` (n, 8), ``P`` (n, 13) -> ``dY`` (n, 8)."""
    for m in prange(Y.shape[0]):
        rhs(0.0, Y[m], P[m], dY[m])


@njit(cache=True, error_model="numpy")
def jacobi_batch(Y, P, out):
    """Jacobi integral for each row: ``Y`` (n, 8), ``P`` (n, 13) or (1, 13) -> ``out`` (n,).
    Serial: for one trajectory this is cheaper than waking a thread pool."""
    single = P.shape[0] == 1
    for m in range(Y.shape[0]):
        out[m] = jacobi(Y[m], P[0] if single else P[m])


@njit(cache=True, error_model="numpy")
def geometry_batch(Y, P, L, E, LAM):
    """Tether geometry for each row: ``Y`` (n, 8), ``P`` (n, 13) or (1, 13) -> (n, 4) arrays (serial)."""
    single = P.shape[0] == 1
    for m in range(Y.shape[0]):
        tether_geometry(Y[m], P[0] if single else P[m], L[m], E[m], LAM[m])
