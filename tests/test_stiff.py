"""Correctness of the stiff-tether path (:mod:`twinsat_gym.dynamics.stiff`, ETDRK4): matrix
functions, error against the full DOP853 model where both run, convergence order, the slack
monitor, the automatic method choice, batched == scalar. No timings here (see ``twinsat
benchmark``, section 4)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sl

from twinsat_gym import SystemParams, simulate
from twinsat_gym.dynamics import equilibrium_state, kernel, stiff
from twinsat_gym.simulate import initial_state

#: a common pitch rate on all three angles: the tethers stay taut at any C
TAUT = (0.01, 0.01, 0.01, 0.0)
FIG2 = (0.01, 0.0, 0.0, 0.0)
NOSTOP = np.array([math.inf, math.inf, 0.0])


def rel_angle_error(state, ref):
    """max |angle - ref| over the grid and alpha1, alpha2, beta / the largest reference amplitude."""
    return float(np.max(np.abs(state[:, :3] - ref[:, :3])) / np.max(np.abs(ref[:, :3])))


def run_grid(params, rates, spo, nsub, orbits=1.0):
    """ETDRK4 with exactly ``nsub`` steps per output interval (no resonance-avoiding choice)."""
    p = params.as_array()
    y0, _ = initial_state(params, rates)
    theta = np.linspace(0.0, 2 * math.pi * orbits, int(round(spo * orbits)) + 1)
    yref, ops, mon = stiff.setup(p, (theta[1] - theta[0]) / nsub)
    Y = np.empty((len(theta), 8))
    n, status, nfev, nsteps, _ = stiff.etd4_grid(y0, p, (yref, ops, mon), theta, nsub, NOSTOP, Y)
    assert status == 0 and n == len(theta)
    assert nfev == 4 * nsub * (len(theta) - 1)
    return Y


# ------------------------------------------------------------------------------ matrix functions
def test_expm_matches_scipy_on_a_mild_operator():
    J = np.empty((8, 8))
    kernel.jacobian(equilibrium_state(SystemParams()), SystemParams().as_array(), J)
    for h in (1e-3, 0.03):
        Es = sl.expm(J * h)
        assert np.max(np.abs(stiff.expm(J * h) - Es)) / np.max(np.abs(Es)) < 1e-12, h


@pytest.mark.parametrize("C", [1e7, 1e9, 1e11])
def test_operators_against_40_digit_reference(C):
    """e^{hA} and h f1(hA) of the (balanced) set-up against mpmath at 40 digits, h = 2 pi / 200:
    measured 1e-14 .. 2e-12 relative (SciPy's expm on the unbalanced matrix: 7e-13 .. 4e-11)."""
    import mpmath as mp  # sympy's dependency (test extra)
    mp.mp.dps = 40
    h = 2 * math.pi / 200
    _, ops, _ = stiff.setup(SystemParams(C=C).as_array(), h)
    Z = ops[0] * h
    W = np.zeros((32, 32))
    W[:8, :8] = Z
    for b in range(3):
        W[8 * b: 8 * b + 8, 8 * b + 8: 8 * b + 16] = np.eye(8)
    EW = np.array(mp.expm(mp.matrix(W.tolist())).tolist(), dtype=float)
    E, F1 = EW[:8, :8], h * (EW[:8, 8:16] - 3 * EW[:8, 16:24] + 4 * EW[:8, 24:32])
    assert np.max(np.abs(ops[3] - E)) / np.max(np.abs(E)) < 2e-11
    assert np.max(np.abs(ops[4] - F1)) / np.max(np.abs(F1)) < 2e-11
    # an undamped oscillator's exponential keeps its size: no spurious growth at |lambda| h ~ 1e3
    assert np.max(np.abs(np.linalg.eigvals(ops[3]))) < 1 + 1e-9


def test_phi_functions_closed_form():
    lam = np.array([0.0, 1e-9, -2.0, 3.0])
    Z = np.diag(lam)
    ph = stiff.phi_functions(Z, 3)
    for z, d1, d2, d3 in zip(lam, np.diag(ph[1]), np.diag(ph[2]), np.diag(ph[3]), strict=True):
        if abs(z) < 1e-6:
            ex = (1.0, 0.5, 1.0 / 6.0)
        else:
            ex = ((math.exp(z) - 1) / z, (math.exp(z) - 1 - z) / z**2, (math.exp(z) - 1 - z - z * z / 2) / z**3)
        assert d1 == pytest.approx(ex[0], rel=1e-9)
        assert d2 == pytest.approx(ex[1], rel=1e-9)
        assert d3 == pytest.approx(ex[2], rel=1e-9)
    # a rotation block (undamped oscillator, omega = 50): phi_1 = (e^Z - I) Z^-1
    w = 50.0
    R = np.array([[0.0, w], [-w, 0.0]])
    ph = stiff.phi_functions(R, 1)
    assert np.allclose(ph[1], (sl.expm(R) - np.eye(2)) @ np.linalg.inv(R), atol=1e-12)


def test_small_motion_follows_the_linear_flow_to_second_order():
    """ETDRK4 is exact for the linearized system: a small common-rate motion differs from the
    linear flow e^{hA}^k x0 only by the quadratic terms, so the relative gap falls ~100x per 10x
    in amplitude (measured 1.1e-6 at rate 1e-3, 1.1e-8 at 1e-4; below that the equilibrium's
    residual force, ~1e-14 C, sets a floor)."""
    params = SystemParams(C=1e6)
    p = params.as_array()
    yref, ops, mon = stiff.setup(p, 2 * math.pi / 200)
    theta = np.linspace(0.0, 2 * math.pi, 201)
    gaps = []
    for r in (1e-3, 1e-4):
        y0, _ = initial_state(params, (r, r, r, 0.0))
        Y = np.empty((201, 8))
        assert stiff.etd4_grid(y0, p, (yref, ops, mon), theta, 1, NOSTOP, Y)[1] == 0
        x = y0 - yref
        lin = [x]
        for _ in range(200):
            x = ops[3] @ x  # the exact linear flow over one step, e^{hA}
            lin.append(x)
        gaps.append(rel_angle_error(Y, np.array(lin) + yref))
    assert gaps[1] < 1e-7
    assert gaps[0] / gaps[1] > 30
    # and the linear flow is what SciPy gives over a short span (where its expm is accurate)
    x0 = initial_state(params, (1e-4, 1e-4, 1e-4, 0.0))[0] - yref
    np.testing.assert_allclose(np.linalg.matrix_power(ops[3], 5) @ x0, sl.expm(ops[0] * theta[5]) @ x0, rtol=0,
                               atol=1e-15)


# ------------------------------------------------------------------------------ error vs the full model
@pytest.mark.parametrize("C", [1e5, 1e6, 1e7])
@pytest.mark.parametrize("rates", [TAUT, (1e-4, 0.0, 0.0, 0.0)], ids=["common-rate", "small-fig2-rate"])
def test_error_against_full_model(C, rates):
    """ETDRK4 at 200 steps per orbit against DOP853 (rtol 1e-10; it agrees with rtol 1e-11 to
    ~4e-11 of the amplitude here) over one orbit. Measured: 1e-8 .. 5.3e-7 of the amplitude; the
    issue's target is 1e-2."""
    params = SystemParams(C=C)
    ref = simulate(params, rates0=rates, orbits=1, rtol=1e-10, atol=1e-13, method="dop853")
    tr = simulate(params, rates0=rates, orbits=1, method="etd4")
    assert tr.completed and tr.method == "etd4"
    err = rel_angle_error(tr.state, ref.state)
    assert err < 3e-6, err
    # the separation l and the Jacobi integral come out right too
    assert np.max(np.abs(tr.state[:, 3] - ref.state[:, 3])) < 1e-9
    assert np.ptp(tr.jacobi) < 1e-8


def test_convergence_order_four_when_the_fast_modes_are_resolved():
    """C = 1e4, 25 samples per orbit, 8/16/32/64 steps per sample (h omega_l = 4.0 .. 0.5):
    measured orders 4.7, 4.2, 4.1 (the classical order of ETDRK4)."""
    params = SystemParams(C=1e4)
    ref = simulate(params, rates0=TAUT, orbits=1, samples_per_orbit=25, rtol=1e-12, atol=1e-15, method="dop853")
    errs = np.array([rel_angle_error(run_grid(params, TAUT, 25, n), ref.state) for n in (8, 16, 32, 64)])
    orders = np.log2(errs[:-1] / errs[1:])
    assert np.all(orders > 3.5), (errs, orders)
    assert errs[-1] < 1e-9


def test_error_stays_small_and_falls_when_the_step_overshoots_the_fast_modes():
    """C = 4.4e7: h omega_l / 2 pi = 336 at 25 steps per orbit. The error does not follow a power of
    h there (aliasing of the fast stretch oscillation through the explicit Coriolis terms sets a
    plateau), but it is uniformly small and decreases once the fast mode is resolved. Measured:
    4.0e-7 at 1 step per sample, 1.0e-8 at 32."""
    params = SystemParams(C=4.4e7)
    ref = simulate(params, rates0=TAUT, orbits=0.4, samples_per_orbit=25, rtol=1e-10, atol=1e-13, method="dop853")
    e1 = rel_angle_error(run_grid(params, TAUT, 25, 1, orbits=0.4), ref.state)
    e32 = rel_angle_error(run_grid(params, TAUT, 25, 32, orbits=0.4), ref.state)
    assert e1 < 5e-6
    assert e32 < e1 / 5


# ------------------------------------------------------------------------------ step choice
def test_substeps_avoid_step_resonance():
    dt = 1.0
    om = [2 * math.pi * 20.0]  # n = 1: h omega / 2 pi = 20 (resonant), n = 2: 10, n = 3: 6.67
    assert stiff.etd4_substeps(dt, 1.0, om) == 3
    assert stiff.etd4_substeps(dt, 1.0, ()) == 1
    assert stiff.etd4_substeps(dt, 1.0, [2 * math.pi * 20.5]) == 1  # already half way between resonances
    assert stiff.etd4_substeps(2 * math.pi / 200, 200.0) == 1
    assert stiff.etd4_substeps(2 * math.pi / 200, 400.0) == 2


def test_resonant_round_c_is_accurate_through_the_step_choice():
    """C = 1e7 with 200 steps per orbit puts h omega_l / 2 pi at 20.0 exactly: the raw step gives
    ~1e-5 of the amplitude, the resonance-avoiding step of ``simulate`` ~2e-8."""
    params = SystemParams(C=1e7)
    ref = simulate(params, rates0=TAUT, orbits=1, rtol=1e-10, atol=1e-13, method="dop853")
    raw = rel_angle_error(run_grid(params, TAUT, 200, 1), ref.state)
    chosen = rel_angle_error(simulate(params, rates0=TAUT, orbits=1, method="etd4").state, ref.state)
    assert raw > 3e-6
    assert chosen < raw / 10


# ------------------------------------------------------------------------------ slack monitor
def test_strain_bound_is_a_lower_bound_of_the_strain_of_the_full_model():
    params = SystemParams(C=1e7)
    rates = (1e-4, 0.0, 0.0, 0.0)
    p = params.as_array()
    yref, ops, mon = stiff.setup(p, 2 * math.pi / 200)
    y0, _ = initial_state(params, rates)
    bound = stiff.min_strain_bound(y0 - yref, mon)
    ref = simulate(params, rates0=rates, orbits=0.1, samples_per_orbit=40000, rtol=1e-10, atol=1e-13,
                   method="dop853")
    actual = float(ref.strain.min())
    eps_e = float(ref.strain[0].min())
    assert 0.0 < bound <= actual * (1 + 1e-3)
    assert bound > actual - 0.05 * (eps_e - actual)  # and a tight one


def test_slack_tethers_stop_etd4_and_auto_falls_back():
    params = SystemParams(C=1e7)  # Fig. 2 rate: the tethers go slack in the full model too
    tr = simulate(params, rates0=FIG2, orbits=0.1, method="etd4")
    assert tr.status == stiff.SLACK and not tr.completed
    assert tr.message.startswith("tether slack")
    assert np.all(np.isfinite(tr.state))
    full = simulate(params, rates0=FIG2, orbits=0.05, method="dop853")
    assert full.slack.any()
    auto = simulate(params, rates0=FIG2, orbits=0.05)
    assert auto.method == "dop853" and auto.completed
    assert "fell back to dop853" in auto.settings["auto"]
    np.testing.assert_allclose(auto.state, full.state, rtol=0, atol=1e-14)


# ------------------------------------------------------------------------------ method choice, API
def test_auto_chooses_from_c():
    lo = simulate(SystemParams(C=1e4), orbits=0.2)
    assert lo.method == "dop853" and "dop853" in lo.settings["auto"]
    hi = simulate(SystemParams(C=1e9), rates0=TAUT, orbits=0.2)
    assert hi.method == "etd4" and hi.completed
    assert hi.settings["auto"].startswith("C=1e+09 >=")
    assert stiff.auto_method(stiff.AUTO_C_THRESHOLD) == "etd4"
    assert stiff.auto_method(stiff.AUTO_C_THRESHOLD * 0.999) == "dop853"
    # C = 1e11 (geosynchronous upper end) runs at the same cost per step and stays consistent with 1e9
    g = simulate(SystemParams(C=1e11), rates0=TAUT, orbits=0.2)
    assert g.method == "etd4" and g.completed
    assert rel_angle_error(g.state, hi.state) < 1e-3  # rigid-like: C barely matters up there


def test_batched_equals_scalar():
    Ps = np.array([SystemParams(C=C, a_hat=a).as_array() for C, a in [(1e6, 0.1), (1e8, 0.15), (3e9, 0.08)]])
    h = 2 * math.pi / 100
    n = len(Ps)
    YREF = np.empty((n, 8))
    OPS = np.empty((n, stiff.N_OPS, 8, 8))
    MON = np.empty((n, 17, 8), np.complex128)
    ok = np.zeros(n, np.bool_)
    stiff.etd4_setup_batch(Ps, h, YREF, OPS, MON, ok)
    assert ok.all()
    Y0 = YREF.copy()
    Y0[:, 4:7] = 0.01
    theta = np.linspace(0.0, 2 * math.pi * 0.5, 51)
    Yout = np.empty((n, len(theta), 8))
    info = np.empty((n, 5), np.int64)
    stiff.etd4_grid_batch(Y0, Ps, (YREF, OPS, MON), theta, 2, NOSTOP, (Yout, info))
    Yadv = Y0.copy()
    status = np.empty(n, np.int64)
    stiff.etd4_advance_batch(Yadv, Ps, YREF, OPS, MON, np.full(n, 100, np.int64), status)
    for m in range(n):
        yr, ops, mon = stiff.setup(Ps[m], h)
        np.testing.assert_array_equal(yr, YREF[m])
        Y = np.empty((len(theta), 8))
        r = stiff.etd4_grid(Y0[m], Ps[m], (yr, ops, mon), theta, 2, NOSTOP, Y)
        assert r[1] == 0 and info[m, 1] == 0
        np.testing.assert_allclose(Yout[m], Y, rtol=0, atol=1e-15)
        assert status[m] == 0
        np.testing.assert_allclose(Yadv[m], Y[-1], rtol=0, atol=1e-15)


def test_bad_input_raises_value_error():
    with pytest.raises(ValueError, match="dt="):
        stiff.etd4_substeps(-1.0)
    with pytest.raises(ValueError, match="steps_per_orbit="):
        stiff.etd4_substeps(0.1, 0.0)
    with pytest.raises(ValueError, match="h="):
        stiff.setup(SystemParams().as_array(), 0.0)
    with pytest.raises(ValueError, match="h="):
        stiff.setup(SystemParams().as_array(), float("nan"))
    with pytest.raises(ValueError, match="C="):
        stiff.auto_method(-1.0)
    with pytest.raises(ValueError, match="steps_per_orbit="):
        simulate(orbits=0.1, method="etd4", etd4_steps_per_orbit=0)
    p = SystemParams().as_array()
    yref, ops, mon = stiff.setup(p, 0.01)
    with pytest.raises(ValueError, match="nsub"):
        stiff.etd4_grid(yref, p, (yref, ops, mon), np.array([0.0, 0.01]), 0, NOSTOP, np.empty((2, 8)))
    with pytest.raises(ValueError, match="uniformly spaced"):
        stiff.etd4_grid(yref, p, (yref, ops, mon), np.array([0.0, 0.01, 0.03]), 1, NOSTOP, np.empty((3, 8)))
