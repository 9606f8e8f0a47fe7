"""The compiled half-orbit shooting of the reversible model (twinsat_gym.dynamics.shooting) and the
batched Floquet charts built on it, checked against the full-orbit computation and against
numpy/scipy."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from twinsat_gym import SystemParams
from twinsat_gym.analysis import floquet, floquet_batch, forced_response, periodic_orbit
from twinsat_gym.analysis.periodic import _flow
from twinsat_gym.dynamics import equilibrium_state, kernel, shooting

R = np.diag(shooting.SIGNS)


def test_the_model_is_reversible_with_symmetric_tethers_only():
    """The premise of the half-orbit shooting: f(-nu, R y) = -R f(nu, y), evaluated on the compiled
    right-hand side at random states and anomalies; it fails once a pair's offsets differ."""
    rng = np.random.default_rng(3)
    p = SystemParams(eccentricity=0.05).as_array()
    assert shooting.symmetric(p)
    f1, f2 = np.empty(8), np.empty(8)
    for _ in range(20):
        y = equilibrium_state(SystemParams()) + rng.normal(scale=[0.2, 0.2, 0.2, 0.01, 0.1, 0.1, 0.1, 0.01])
        nu = rng.uniform(-math.pi, math.pi)
        kernel.rhs(nu, y, p, f1)
        kernel.rhs(-nu, R @ y, p, f2)
        assert np.allclose(f2, -R @ f1, rtol=1e-13, atol=1e-12)
    q = SystemParams(eccentricity=0.05, offsets=((0.1, 0.12), (0.1, 0.1))).as_array()
    assert not shooting.symmetric(q)
    kernel.rhs(0.3, y, q, f1)
    kernel.rhs(-0.3, R @ y, q, f2)
    assert not np.allclose(f2, -R @ f1, rtol=1e-6)


def test_linear_start_and_expm_match_numpy_and_scipy():
    params = SystemParams(eccentricity=0.01, C=3e3)
    y_eq = equilibrium_state(params.replace(eccentricity=0.0))
    X, phi0 = np.empty((2, 8)), np.empty((8, 8))
    assert shooting.linear_start(y_eq, params.as_array(), X, phi0)
    A = np.empty((8, 8))
    kernel.jacobian(y_eq, params.replace(eccentricity=0.0).as_array(), A)
    assert np.allclose(phi0, scipy.linalg.expm(math.pi * A), rtol=1e-9, atol=1e-9)
    # the amplitude solves (i I - A) X = b_c - i b_s (forced_response wraps the same kernel; here
    # the residual of the complex system, with b by a numpy central difference)
    p = params.as_array()
    b = []
    for nu in (0.0, 0.5 * math.pi):
        fp, fm = np.empty(8), np.empty(8)
        pp, pm = p.copy(), p.copy()
        pp[13], pm[13] = 1e-6, -1e-6
        kernel.rhs(nu, y_eq, pp, fp)
        kernel.rhs(nu, y_eq, pm, fm)
        b.append((fp - fm) / 2e-6)
    Xc = X[0] + 1j * X[1]
    assert np.allclose((1j * np.eye(8) - A) @ Xc, b[0] - 1j * b[1], rtol=1e-9, atol=1e-9)
    assert np.allclose(forced_response(params)[1], Xc)
    B = np.random.default_rng(0).normal(size=(5, 5))
    E = np.empty((5, 5))
    shooting.expm_into(B, 2.0, E)
    assert np.allclose(E, scipy.linalg.expm(2.0 * B), rtol=1e-11)


@pytest.mark.parametrize("base", [SystemParams(), SystemParams(f=2.0, g=5.0, Ir1=1.0, Ir2=1.0)],
                         ids=["class1", "class2"])
def test_quadratic_start_is_the_second_order_term_of_the_periodic_orbit(base):
    """Newton's start y_eq + e y1(0) + e^2 y2(0) against the converged orbit (tight tolerances): the
    first-order start is off by O(e^2) (doubling e multiplies its error by 4), the second-order one
    by O(e^3) (by 8), and it is ten or more times closer for e <= 0.02."""
    err1, err2 = [], []
    for e in (0.005, 0.01, 0.02):
        params = base.replace(eccentricity=e)
        y_eq, Xc = forced_response(params)
        X = np.stack([Xc.real, Xc.imag])
        d2 = np.empty(8)
        assert shooting.quadratic_start(y_eq, params.as_array(), X, d2)
        orbit = periodic_orbit(params)
        assert orbit.ok
        lin = y_eq + e * X[0]
        err1.append(np.abs(orbit.state0 - lin)[shooting.EVEN].max())
        err2.append(np.abs(orbit.state0 - lin - d2)[shooting.EVEN].max())
    assert all(b < 0.1 * a for a, b in zip(err1, err2, strict=True))
    for k in range(2):
        assert 3.0 < err1[k + 1] / err1[k] < 5.0
        assert 6.0 < err2[k + 1] / err2[k] < 10.0


def test_half_orbit_monodromy_equals_the_full_orbit_one():
    """M = R Phi_h^-1 R Phi_h against the variational equations integrated over the whole orbit from
    the same state (independent of the reversibility argument)."""
    params = SystemParams(eccentricity=0.02)
    f = floquet(params)
    o = f.orbit
    assert o.method == "symmetric" and o.ok and o.residual <= 1e-9
    Y, M_full, status = _flow(params, o.state0, 1e-12, 8)
    assert status == 0
    assert np.allclose(o.monodromy, M_full, rtol=1e-7, atol=1e-7 * np.abs(M_full).max())
    mu_full = np.linalg.eigvals(M_full)
    assert np.allclose(np.sort(np.angle(f.multipliers)), np.sort(np.angle(mu_full)), atol=1e-6)


def test_multipliers_stay_on_the_unit_circle_at_any_tolerance():
    """The reversible construction pairs the multipliers exactly: at a loose tolerance the phases
    move (by about 1e3 rtol) but every modulus of a stable orbit stays 1 to rounding."""
    params = SystemParams(eccentricity=0.015)
    ref = floquet(params).multipliers
    for rtol in (1e-4, 1e-6):
        r = floquet_batch([params], rtol=rtol, tol=10 * rtol)
        assert r["stable"][0] and abs(r["max_modulus"][0] - 1.0) < 1e-10
        start = np.full((2, 8), np.nan)
        start[0] = equilibrium_state(SystemParams())
        out = (np.empty(8), np.empty((8, 8)), np.empty((8, 8)), np.empty(len(shooting.INFO_FIELDS)))
        assert shooting.shoot(start, params.as_array(), (rtol, 10 * rtol, 8, 10_000, 32, 1.0, 1e-4), out) == shooting.OK
        mu = np.linalg.eigvals(out[2])
        assert np.allclose(np.abs(mu), 1.0, atol=1e-10)
        assert np.max(np.abs(np.sort(np.angle(mu)) - np.sort(np.angle(ref)))) < 3e3 * rtol


def test_batch_agrees_with_floquet_on_stable_unstable_failing_and_asymmetric_rows():
    rows = [SystemParams(eccentricity=0.01),  # stable
            SystemParams(eccentricity=0.005, C=1e3),  # inside an instability tongue (|mu| ~ 1.08)
            SystemParams(eccentricity=0.06),  # no taut orbit
            SystemParams(eccentricity=0.01, offsets=((0.1, 0.1), (0.1, 0.1 + 1e-9)))]  # asymmetric
    r = floquet_batch(rows)
    refs = [floquet(p) for p in rows]
    assert [bool(v) for v in r["stable"]] == [f.stable for f in refs] == [True, False, False, True]
    # the charts keep the matrix of an iterate within 1e-4 of the orbit: moduli to ~1e-4
    assert r["max_modulus"][1] == pytest.approx(refs[1].max_modulus, rel=1e-4) and r["max_modulus"][1] > 1.05
    assert r["exists"][1] and r["taut"][1] and not r["exists"][2]
    assert r["message"][2].startswith("no taut periodic orbit") and r["status"][2] == shooting.SLACK
    assert r["status"][3] == -1 and r["message"][3] == "converged"  # the full-orbit path
    assert r["min_strain"][0] == pytest.approx(refs[0].orbit.min_strain, rel=1e-3)
    # near a resonance the first (circular-matrix) step can raise the residual: not a verdict (a
    # point of the class 2 (e, C) chart that was once reported as "Newton did not converge")
    near = SystemParams(f=2.0, g=5.0, eccentricity=0.006464646464646465, C=15556.761439304722)
    rn = floquet_batch([near])
    assert rn["stable"][0] and rn["exists"][0] and floquet(near).stable
    with pytest.raises(ValueError, match="samples=30"):
        floquet_batch(rows[:1], samples=30)
    with pytest.raises(ValueError, match="rtol"):
        floquet_batch(rows[:1], rtol=0.0)


def test_sweep_engine_runs_a_chunk_of_floquet_tasks_as_one_batch_with_the_same_results():
    from twinsat_gym.sweep.backends import execute_chunk
    from twinsat_gym.sweep.tasks import floquet_task, floquet_tasks

    calls = [{"params": {"eccentricity": e, "C": c}} for e in (0.0, 0.01, 0.05) for c in (3e3, 1e4)]
    batch = execute_chunk("twinsat_gym.sweep.tasks:floquet_task", list(enumerate(calls)))
    assert [b["status"] for b in batch] == ["ok"] * len(calls)
    for b, kw in zip(batch, calls, strict=True):
        assert b["metrics"] == pytest.approx(floquet_task(**kw), nan_ok=True)
    # one bad task in a chunk: the batch fails, the chunk reruns one by one and only it is an error
    bad = execute_chunk("twinsat_gym.sweep.tasks:floquet_task",
                        list(enumerate(calls[:2] + [{"params": {"eccentricity": -0.1}}])))
    assert [b["status"] for b in bad] == ["ok", "ok", "error"] and "eccentricity" in bad[2]["error"]
    with pytest.raises(ValueError, match="unknown argument"):
        floquet_tasks([{"params": {}, "bogus": 1}])


def test_threaded_and_row_by_row_batches_agree_bit_for_bit(monkeypatch):
    import twinsat_gym.analysis.periodic as per

    rows = [SystemParams(eccentricity=e, C=c) for e in (0.004, 0.02, 0.05) for c in (1.2e3, 1e4)]
    serial = floquet_batch(rows)
    monkeypatch.setattr(per, "PARALLEL_FROM", 1)
    threaded = floquet_batch(rows)
    for k in ("stable", "status", "iterations"):
        assert np.array_equal(serial[k], threaded[k])
    for k in ("max_modulus", "min_strain", "amplitude_deg"):
        assert np.array_equal(serial[k], threaded[k], equal_nan=True)


def test_newton_integrates_the_variational_equations_once_at_typical_points():
    # the circular matrix with Broyden's update carries Newton until the next iterate is predicted within
    # m_below of the orbit: one integration of the 72 variational equations per point (before: two or
    # three: after the first step and again while the residual was above m_below)
    b = floquet_batch([SystemParams(eccentricity=e, C=c) for e in (0.005, 0.02) for c in (3e3, 1e4, 1e5)])
    assert b["stable"].all()
    assert (b["variational"] == 1).all()
    assert (b["iterations"] <= 3).all()
    # the work counts: a 72-state evaluation per step of the one variational half orbit, and the state's
    # half orbits take fewer steps (no stiff stretch motion to resolve), but there are more of them
    assert (b["fevals_variational"] > 0).all() and (b["fevals"] > b["fevals_variational"] / 10).all()
    slack = floquet_batch([SystemParams(eccentricity=0.07)])  # goes slack on the first iterate: no variational work
    assert slack["variational"][0] == 0 and slack["fevals_variational"][0] == 0 and slack["fevals"][0] > 0
    with pytest.raises(ValueError, match="info"):  # the kernel writes every field: a short array is refused
        out = (np.empty(8), np.empty((8, 8)), np.empty((8, 8)), np.empty(7))
        start = np.stack([equilibrium_state(SystemParams()), np.full(8, np.nan)])
        shooting.shoot(start, SystemParams(eccentricity=0.01).as_array(), (1e-6, 1e-5, 8, 10_000, 32, 0.0, 1e-4), out)


def test_batch_finds_the_taut_orbits_close_to_the_slack_boundary():
    # class 2 chart cells (configs/sweeps/floquet_e_C_class2.yaml) whose orbit, continued from e = 0,
    # stays taut by only 1e-6..1e-4 of strain. Newton with the variational equations after its first
    # step went slack on the way there and called them "no taut periodic orbit"; so did the first
    # iterate from the first-order start in the last two (e = 0.064, 0.066), which the second-order
    # start (shooting.quadratic_start) keeps taut
    es, cs = np.linspace(0.0, 0.08, 100), np.geomspace(1e3, 1e5, 100)
    base = SystemParams(C=1e4, f=2.0, g=5.0, Ir1=1.0, Ir2=1.0, a_hat=0.1, lt0=5.0)
    cells = ((24, 10), (37, 21), (64, 33), (77, 98), (79, 90), (81, 65))
    rows = [base.replace(eccentricity=float(es[i]), C=float(cs[j])) for i, j in cells]
    b = floquet_batch(rows)
    assert b["stable"].all()
    for k, q in enumerate(rows):
        ref = _continued(q)
        assert ref.stable and 0.0 < ref.orbit.min_strain < 2e-4
        # the batch samples the strain at 33 points per half orbit: its minimum is within ~2e-6 of the orbit's
        assert b["min_strain"][k] == pytest.approx(ref.orbit.min_strain, abs=3e-6)


def _continued(q, steps=12):
    """The periodic orbit of ``q`` continued from the circular equilibrium (e = 0) in ``steps`` steps,
    each orbit the next one's Newton guess: the chart's orbit by definition."""
    guess = None
    for e in np.linspace(0.0, q.eccentricity, steps + 1)[1:]:
        f = floquet(q.replace(eccentricity=float(e)), guess=guess)
        assert f.orbit.state0 is not None, f"continuation lost the orbit at e = {e}"
        guess = f.orbit.state0
    return f


def test_batch_keeps_the_continued_orbit_near_resonance():
    # class 2 cells next to the C ~ 2e3-3e3 resonance bands (amplitude ~6 deg): a step on the approximate
    # matrix raises the residual there; stepping on from it led Newton to a slack orbit, so the
    # variational equations start from that iterate instead and Newton reaches the continued orbit
    es, cs = np.linspace(0.0, 0.08, 100), np.geomspace(1e3, 1e5, 100)
    base = SystemParams(C=1e4, f=2.0, g=5.0, Ir1=1.0, Ir2=1.0, a_hat=0.1, lt0=5.0)
    rows = [base.replace(eccentricity=float(es[i]), C=float(cs[j])) for i, j in ((33, 14), (52, 25))]
    b = floquet_batch(rows)
    for k, q in enumerate(rows):
        ref = _continued(q)
        assert ref.stable and b["stable"][k]
        assert b["min_strain"][k] == pytest.approx(ref.orbit.min_strain, rel=0.02)
        assert b["amplitude_deg"][k] == pytest.approx(max(ref.orbit.amplitude_deg), rel=0.01)  # 33 samples
