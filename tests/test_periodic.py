"""Elliptic orbits (beyond the paper): the model's circular limit, the forced periodic orbit and
its Floquet multipliers, each against an independent reference -- the circular eigenvalues, the
linear forced solution of the linearization, and the classical rigid-dumbbell pitch equation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from twinsat_gym import SystemParams, simulate
from twinsat_gym.analysis import analyze_stability, linearize
from twinsat_gym.analysis.periodic import FLOQUET_TOL, critical_eccentricity, floquet, periodic_orbit
from twinsat_gym.dynamics import equilibrium, equilibrium_state, kernel


def test_eccentricity_is_validated_and_named():
    for bad in (-0.01, 0.9, 1.2, math.nan, math.inf):
        with pytest.raises(ValueError, match="eccentricity"):
            SystemParams(eccentricity=bad)
    assert SystemParams(eccentricity=0.3).as_array()[13] == 0.3
    assert SystemParams().as_array()[13] == 0.0
    p = SystemParams.from_physical(1000, 1000, 100, 60, 40, 100, 60, 40, 1e6, 0.1, 0.1, 5.0, eccentricity=0.02)
    assert p.eccentricity == 0.02
    assert SystemParams.from_dict(p.to_dict()) == p


def test_circular_limit_of_the_elliptic_model():
    """At e = 0 the elliptic code path gives the circular model; a tiny e changes it by O(e)."""
    rng = np.random.default_rng(1)
    p0 = SystemParams().as_array()
    for _ in range(20):
        y = equilibrium_state(SystemParams()) + rng.normal(0, [0.1, 0.1, 0.1, 1e-4, 0.01, 0.01, 0.01, 1e-3])
        nu = rng.uniform(0, 2 * np.pi)
        d0, d1 = np.empty(8), np.empty(8)
        kernel.rhs(nu, y, p0, d0)
        pe = p0.copy()
        pe[13] = 1e-9
        kernel.rhs(nu, y, pe, d1)
        assert np.max(np.abs(d1 - d0)) < 1e-7 * max(1.0, np.max(np.abs(d0)))
        J0, J1 = np.empty((8, 8)), np.empty((8, 8))
        kernel.jacobian(y, p0, J0)
        kernel.jacobian_at(nu, y, p0, J1)
        np.testing.assert_array_equal(J0, J1)
        assert kernel.energy(nu, y, p0) == kernel.jacobi(y, p0)


def test_jacobian_at_matches_finite_differences_on_an_elliptic_orbit():
    params = SystemParams(C=3e3, eccentricity=0.2)
    p = params.as_array()
    y = equilibrium_state(params) + np.array([0.02, -0.01, 0.005, 1e-5, 0.01, -0.02, 0.003, 1e-4])
    nu = 1.1
    J = np.empty((8, 8))
    kernel.jacobian_at(nu, y, p, J)
    Jfd = np.empty((8, 8))
    for j in range(8):
        h = 1e-7 * max(1.0, abs(y[j]))
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        fp, fm = np.empty(8), np.empty(8)
        kernel.rhs(nu, yp, p, fp)
        kernel.rhs(nu, ym, p, fm)
        Jfd[:, j] = (fp - fm) / (2 * h)
    np.testing.assert_allclose(J, Jfd, rtol=1e-5, atol=1e-5 * np.max(np.abs(J)))


def test_simulate_on_an_elliptic_orbit_reports_the_anomaly_and_paths_agree():
    params = SystemParams(eccentricity=0.01)
    tr = simulate(params, rates0=(0.0, 0.0, 0.0, 0.0), orbits=2, method="dop853", rtol=1e-12, atol=1e-14)
    assert tr.completed and tr.anomaly == "true anomaly from perigee"
    # the independent model quoted by the issue: about 2 deg of pitch at e = 0.01, from rest
    assert tr.max_amplitudes_deg()["alpha1"] == pytest.approx(2.0, abs=0.5)
    rk = simulate(params, rates0=(0.0, 0.0, 0.0, 0.0), orbits=1, method="rk4", rk4_omega_h=0.1)
    assert np.max(np.abs(rk.state[:, :3] - tr.state[:201, :3])) < 1e-5
    auto = simulate(params.replace(C=1e7), rates0=(0.0, 0.0, 0.0, 0.0), orbits=0.01, method="auto")
    assert auto.method == "dop853" and "circular orbit" in auto.settings["auto"]
    with pytest.raises(ValueError, match="etd4"):
        simulate(params, method="etd4")
    # e >= 0.03: the tethers go slack within about 1.5 orbits and the satellites tumble
    tr3 = simulate(params.replace(eccentricity=0.03), rates0=(0.0, 0.0, 0.0, 0.0), orbits=3, angle_limit_deg=90)
    assert tr3.status == 1 and tr3.orbits[-1] < 2.0
    assert tr3.slack.any(axis=(1, 2)).argmax() < 1.5 * 200


# ------------------------------------------------------------------------------ periodic orbit, Floquet
def test_periodic_orbit_returns_to_its_start_and_is_stable_at_small_e():
    f = floquet(SystemParams(eccentricity=0.01))
    o = f.orbit
    assert o.ok and o.residual <= 1e-10
    # integrated independently over one orbit (simulate's DOP853, no variational equations)
    tr = simulate(o.params, rates0=o.state0[4:], angles0=o.state0[:3], l0=o.state0[3], orbits=1, method="dop853",
                  rtol=1e-12, atol=1e-14)
    assert np.max(np.abs(tr.state[-1] - o.state0)) <= 1e-9
    # conservative: multipliers on the unit circle within the stated tolerance, in reciprocal pairs
    assert f.stable and abs(f.max_modulus - 1.0) < 1e-8 < FLOQUET_TOL
    assert np.allclose(np.sort(np.abs(f.multipliers)), 1.0, atol=1e-8)
    assert abs(np.prod(f.multipliers) - 1.0) < 1e-8  # Liouville: the flow preserves volume


def test_multipliers_tend_to_the_circular_exponentials():
    """e -> 0: the multipliers tend to exp(2 pi lambda_k) of the circular eigenvalues, at O(e)."""
    ev = analyze_stability(SystemParams()).eigenvalues
    ref = np.exp(2 * np.pi * ev)
    errs = []
    for e in (0.0, 1e-3, 1e-4):
        mu = floquet(SystemParams(eccentricity=e)).multipliers
        err = max(np.min(np.abs(mu - r)) for r in ref)
        errs.append(err)
    assert errs[0] < 1e-9
    assert errs[2] < errs[1] / 5 and errs[2] < 1e-3


def _linear_forced_response(params):
    """The linear forced solution derived by hand: y = y_eq + e Re[X e^{i nu}] with
    (iI - A) X = b_c - i b_s, A the linearization (:func:`analysis.linearize`) and the forcing
    b = d f / d e at the symmetric equilibrium (alpha = beta = 0, M_i = 0, k N = 3 l_e) from the
    equations of ``docs/equations.md``: the psi terms give 2 sin nu in the three angle equations,
    and in the length equation 2 l_e d(1/kappa)/de + k N dw/de = (-2 + 12) l_e cos nu."""
    A, _ = linearize(params.replace(eccentricity=0.0))
    y = equilibrium_state(params)
    bs = np.array([0, 0, 0, 0, 2.0, 2.0, 2.0, 0])
    bc = np.zeros(8)
    bc[7] = 10.0 * y[3]
    X = np.linalg.solve(1j * np.eye(8) - A, bc - 1j * bs)
    return y, X


def test_small_e_forced_response_matches_the_linear_forced_solution_to_second_order():
    gaps = []
    for e in (1e-3, 2e-3):
        params = SystemParams(eccentricity=e)
        o = periodic_orbit(params)
        y, X = _linear_forced_response(params)
        nu = np.linspace(0.0, 2 * np.pi, o.trajectory.shape[0])
        lin = y[None, :] + e * (X[None, :] * np.exp(1j * nu)[:, None]).real
        # angles and rates over the whole orbit (l is dominated by its equilibrium value)
        cols = [0, 1, 2, 4, 5, 6]
        gaps.append(np.max(np.abs(o.trajectory[:, cols] - lin[:, cols])) / np.max(np.abs(lin[:, cols] - y[cols])))
    # relative gap O(e): it doubles when e doubles
    print("forced response, relative gap to the linear solution:", gaps)
    assert gaps[0] < 1e-2 and 1.6 < gaps[1] / gaps[0] < 2.4, gaps


def _dumbbell_periodic_amplitude(K, e):
    """Classical rigid dumbbell in an elliptic orbit (Beletsky 1966; Modi & Brereton 1969):
    (1 + e cos nu) a'' - 2 e sin nu (1 + a') + 3 K sin a cos a = 0. Its odd 2 pi-periodic solution
    (a(0) = 0 at perigee) by shooting on a'(0) with SciPy; returns max |a| (deg)."""

    def f(nu, z):
        a, da = z
        return [da, (2 * e * np.sin(nu) * (1 + da) - 3 * K * np.sin(a) * np.cos(a)) / (1 + e * np.cos(nu))]

    def miss(da0):
        s = solve_ivp(f, (0, np.pi), [0.0, da0[0]], rtol=1e-12, atol=1e-14)
        return [s.y[0, -1]]  # odd solution: a(pi) = 0

    da0 = fsolve(miss, [2 * e / (3 * K - 1)], xtol=1e-13)[0]
    s = solve_ivp(f, (0, 2 * np.pi), [0.0, da0], rtol=1e-12, atol=1e-14, dense_output=True)
    nu = np.linspace(0, 2 * np.pi, 2001)
    return float(np.degrees(np.max(np.abs(s.sol(nu)[0]))))


def test_rigid_tether_limit_matches_the_rigid_dumbbell_pitch_equation():
    """C -> infinity: the three angles move together as one rigid body whose pitch obeys the
    classical elliptic-orbit equation with K = (l^2/k - Ir1 - Ir2/g) / (1 + 1/g + l^2/k) (the
    composite body's inertia ratio). At C = 1e6, e = 0.01 the periodic orbit's amplitude agrees
    with the dumbbell's to 0.1 % (measured), and the gap shrinks with C."""
    e = 0.01
    amps = {}
    for C in (1e5, 1e6):
        params = SystemParams(C=C, eccentricity=e)
        l = equilibrium(params)[3]
        K = (l * l / params.k - params.Ir1 - params.Ir2 / params.g) / (1 + 1 / params.g + l * l / params.k)
        ref = _dumbbell_periodic_amplitude(K, e)
        o = periodic_orbit(params, samples=90, rtol=1e-9, tol=1e-8)
        assert o.ok
        amps[C] = (max(o.amplitude_deg), ref)
    gap6 = abs(amps[1e6][0] / amps[1e6][1] - 1)
    gap5 = abs(amps[1e5][0] / amps[1e5][1] - 1)
    assert gap6 < 2e-3 and gap6 < gap5 / 5, amps
    # and the dumbbell solution itself has the classical first-order amplitude 2 e / (3 K - 1)
    assert _dumbbell_periodic_amplitude(0.7, 1e-4) == pytest.approx(np.degrees(2e-4 / 1.1), rel=1e-3)


def test_shooting_failure_says_why_and_returns_no_state():
    o = periodic_orbit(SystemParams(eccentricity=0.2), max_iter=3)
    assert o.state0 is None and not o.ok and o.message.startswith("no periodic orbit")
    f = floquet(SystemParams(eccentricity=0.2), max_iter=3)
    assert not f.stable and np.all(np.isnan(f.multipliers))
    with pytest.raises(ValueError, match="tol"):
        periodic_orbit(SystemParams(eccentricity=0.01), tol=-1)


@pytest.mark.slow
def test_critical_eccentricity_of_the_nominal_system():
    """Nominal class 1: the taut periodic orbit is stable up to e_cr; the issue's independent model
    says 'up to at least 0.025'. Measured e_cr = see docs/elliptic.md."""
    ecr = critical_eccentricity(SystemParams(), bracket=(0.025, 0.06), step=0.005, rtol=1e-2)
    assert 0.025 <= ecr < 0.06
    assert floquet(SystemParams(eccentricity=0.9 * ecr)).stable
    assert not floquet(SystemParams(eccentricity=min(1.1 * ecr, 0.06))).stable


def test_critical_value_routes_eccentricity_and_the_sweep_task_reports_floquet():
    from twinsat_gym.analysis import critical_value
    from twinsat_gym.sweep.tasks import floquet_task

    e = critical_value(SystemParams(), "eccentricity", bracket=(0.03, 0.04), rtol=1e-2)
    assert 0.03 < e < 0.04
    ok = floquet_task(params={"eccentricity": 0.01})
    assert ok["stable"] and ok["exists"] and ok["taut"] and abs(ok["max_modulus"] - 1.0) < 1e-6
    bad = floquet_task(params={"eccentricity": 0.06})
    assert not bad["stable"] and bad["message"].startswith(("no periodic orbit", "no taut periodic orbit"))
    with pytest.raises(ValueError, match="bracket"):
        critical_eccentricity(SystemParams(), bracket=(0.1, 0.05))


def test_cli_stability_and_simulate_accept_eccentricity(tmp_path, capsys):
    import json

    from twinsat_gym import cli

    assert cli.main(["stability", "--eccentricity", "0.01", "--no-critical", "--json", str(tmp_path / "s.json")]) == 0
    out = json.loads((tmp_path / "s.json").read_text())
    assert out["params"]["eccentricity"] == 0.01 and out["floquet"]["stable"]
    assert len(out["floquet"]["multipliers"]) == 8
    assert "Floquet" in capsys.readouterr().out
    assert cli.main(["stability", "--eccentricity", "0.95"]) == 2
    assert "eccentricity=0.95 is outside the allowed range [0, 0.9)" in capsys.readouterr().err
    assert cli.main(["simulate", "--eccentricity", "0.01", "--orbits", "0.2", "--out", str(tmp_path / "sim"),
                     "--no-plot"]) == 0
