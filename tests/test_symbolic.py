"""Independent truth for the right-hand side: sympy derives the Euler-Lagrange equations from the
paper's dimensional T and V (Eqs. 2-3, per-tether offsets and unstretched lengths, the strains
eliminated through the constraints Eq. 1), converts them to theta = Omega t and L = L_ref l, and
they must equal the compiled kernel at random states and parameter sets."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import sympy as sp

from twinsat_gym import SystemParams
from twinsat_gym.dynamics import kernel


@functools.lru_cache(maxsize=1)
def _symbolic_accelerations():
    t = sp.symbols("t", real=True)
    m1, m2, Ix1, Ix2, Iy1, Iy2, Iz1, Iz2, EA, R, mu = sp.symbols(
        "m1 m2 Ix1 Ix2 Iy1 Iy2 Iz1 Iz2 EA R mu", positive=True)
    a = sp.symbols("a11 a12 a21 a22", real=True)
    L0 = sp.symbols("L110 L120 L210 L220", positive=True)
    U = sp.symbols("U11 U12 U21 U22", nonnegative=True)  # unit step U(eps_ij), constant off the kink
    al1, al2, be, L = (sp.Function(n)(t) for n in ("alpha1", "alpha2", "beta", "L"))
    q = [al1, al2, be, L]
    Om = sp.sqrt(mu / R**3)
    f = m1 / m2
    mred = m2 / (1 + 1 / f)
    # Eq. 2 (theta_dot = Omega on the circular orbit)
    T = (sp.Rational(1, 2) * (m1 + m2) * Om**2 * R**2
         + sp.Rational(1, 2) * mred * (L.diff(t) ** 2 + L**2 * (Om + be.diff(t)) ** 2)
         + sp.Rational(1, 2) * Ix1 * (Om + al1.diff(t)) ** 2 + sp.Rational(1, 2) * Ix2 * (Om + al2.diff(t)) ** 2)
    # Eq. 3, with the strains from the constraints Eq. 1
    V = 0
    for Ix, Iy, Iz, m, alpha in ((Ix1, Iy1, Iz1, m1, al1), (Ix2, Iy2, Iz2, m2, al2)):
        V += -mu / R * m + sp.Rational(1, 4) * mu / R**3 * ((Ix + Iy + Iz) - 3 * (Ix + (Iz - Iy) * sp.cos(2 * alpha)))
    strain_energy = 0
    for i, alpha in enumerate((al1, al2)):
        for j in range(2):
            idx = 2 * i + j
            sign = -1 if j == 0 else 1
            Lij = sp.sqrt(a[idx] ** 2 + L**2 + sign * 2 * a[idx] * L * sp.sin(alpha - be))
            eps = Lij / L0[idx] - 1
            strain_energy += EA * L0[idx] * eps**2 * U[idx]
    V += sp.Rational(1, 2) * (mu / R**3 * mred * (1 - 3 * sp.cos(be) ** 2) * L**2 + strain_energy)
    Lag = T - V
    qdd = [qi.diff(t, 2) for qi in q]
    eqs = [sp.diff(Lag.diff(qi.diff(t)), t) - Lag.diff(qi) for qi in q]
    sol = sp.solve(eqs, qdd, dict=True)[0]
    # replace functions by plain symbols
    y = sp.symbols("y0:8", real=True)
    subs = {}
    for k_, qi in enumerate(q):
        subs[qi.diff(t)] = y[4 + k_]
    acc = []
    for qd in qdd:
        e = sol[qd].subs(subs)
        e = e.subs({al1: y[0], al2: y[1], be: y[2], L: y[3]})
        acc.append(e)
    args = (m1, m2, Ix1, Ix2, Iy1, Iy2, Iz1, Iz2, EA, R, mu, *a, *L0, *U, *y)
    return sp.lambdify(args, acc, modules="math")


def _random_case(rng):
    """Random physical system and a state; returns (phys dict, SystemParams, dimensional state,
    dimensionless state)."""
    m1, m2 = rng.uniform(100.0, 5000.0, 2)
    Ix1, Ix2 = rng.uniform(50.0, 2000.0, 2)
    Ir1, Ir2 = rng.uniform(-1.0, 1.0, 2)
    Iz1, Iz2 = rng.uniform(10.0, 500.0, 2)
    Iy1, Iy2 = Iz1 + Ir1 * Ix1, Iz2 + Ir2 * Ix2
    if Iy1 <= 0 or Iy2 <= 0:
        Iz1, Iz2 = Iz1 + Ix1, Iz2 + Ix2
        Iy1, Iy2 = Iz1 + Ir1 * Ix1, Iz2 + Ir2 * Ix2
    R = rng.uniform(6.6e6, 4.3e7)
    mu = 3.986004418e14
    Om2 = mu / R**3
    L_ref = np.sqrt(Ix1 / m2)
    C = 10 ** rng.uniform(3.0, 6.0)
    EA = C * m2 * L_ref * Om2
    a_hat = rng.uniform(0.05, 0.3, 4)
    lt0 = rng.uniform(2.0, 8.0)
    # unstretched lengths slightly below the zero-tilt stretched length, so that all four are taut
    # at the (tilted) equilibrium while offsets differ from tether to tether
    eps_eq = 3.0 * lt0 / (4.0 * (1.0 + m2 / m1) * C)  # equilibrium strain, EQUATIONS.md
    l_hat0 = np.sqrt(a_hat**2 + lt0**2) * (1.0 - eps_eq * rng.uniform(0.0, 0.05, 4))
    params = SystemParams(C=C, f=m1 / m2, g=Ix1 / Ix2, Ir1=Ir1, Ir2=Ir2,
                          offsets=a_hat.reshape(2, 2), lengths=l_hat0.reshape(2, 2))
    ang = rng.uniform(-0.3, 0.3, 3)
    rates = rng.uniform(-0.05, 0.05, 4)
    l = lt0 * (1.0 + rng.uniform(-0.002, 0.004))
    y_dimless = np.array([*ang, l, *rates])
    phys = dict(m1=m1, m2=m2, Ix1=Ix1, Ix2=Ix2, Iy1=Iy1, Iy2=Iy2, Iz1=Iz1, Iz2=Iz2, EA=EA, R=R, mu=mu,
                a=a_hat * L_ref, L0=l_hat0 * L_ref, Om=np.sqrt(Om2), L_ref=L_ref)
    return phys, params, y_dimless


@pytest.mark.slow
def test_rhs_equals_euler_lagrange_from_paper_t_and_v():
    acc_fn = _symbolic_accelerations()
    rng = np.random.default_rng(20240611)
    n_cases = 0
    n_slack = 0
    for _ in range(30):
        phys, params, y = _random_case(rng)
        p = params.as_array()
        lij, eps, lam = np.empty(4), np.empty(4), np.empty(4)
        kernel.tether_geometry(y, p, lij, eps, lam)
        U = (eps > 0).astype(float)
        n_slack += int(np.sum(U == 0))
        Om, L_ref = phys["Om"], phys["L_ref"]
        # dimensional state: angles, L = L_ref l, rates d/dt = Omega d/dtheta
        ydim = [y[0], y[1], y[2], y[3] * L_ref, Om * y[4], Om * y[5], Om * y[6], Om * L_ref * y[7]]
        qdd = acc_fn(phys["m1"], phys["m2"], phys["Ix1"], phys["Ix2"], phys["Iy1"], phys["Iy2"], phys["Iz1"],
                     phys["Iz2"], phys["EA"], phys["R"], phys["mu"], *phys["a"], *phys["L0"], *U, *ydim)
        expected = np.array([qdd[0] / Om**2, qdd[1] / Om**2, qdd[2] / Om**2, qdd[3] / (Om**2 * L_ref)])
        dy = np.empty(8)
        kernel.rhs(0.0, y, p, dy)
        np.testing.assert_allclose(dy[:4], y[4:])
        scale = np.maximum(np.abs(expected), 1.0)
        np.testing.assert_array_less(np.abs(dy[4:] - expected) / scale, 1e-10)
        n_cases += 1
    assert n_cases >= 20
    assert n_slack > 0, "the random states should include slack tethers"


def test_jacobi_integral_matches_symbolic_energy():
    """h = T2 - T0 + V in units of Ix1 Omega^2, compared with a direct evaluation."""
    rng = np.random.default_rng(3)
    _, params, y = _random_case(rng)
    p = params.as_array()
    k, g = params.k, params.g
    ms = 1 / k
    lij, eps, lam = np.empty(4), np.empty(4), np.empty(4)
    kernel.tether_geometry(y, p, lij, eps, lam)
    l0 = params.l0.ravel()
    h = (0.5 * ms * (y[7] ** 2 + y[3] ** 2 * y[6] ** 2) + 0.5 * y[4] ** 2 + 0.5 * y[5] ** 2 / g
         - 0.5 * ms * y[3] ** 2 + 0.75 * params.Ir1 * np.cos(2 * y[0]) + 0.75 * params.Ir2 / g * np.cos(2 * y[1])
         + 0.5 * ms * (1 - 3 * np.cos(y[2]) ** 2) * y[3] ** 2
         + 0.5 * params.C * np.sum(l0 * eps**2 * (eps > 0)))
    assert kernel.jacobi(y, p) == pytest.approx(h, rel=1e-13, abs=1e-13)
