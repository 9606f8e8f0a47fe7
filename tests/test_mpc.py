"""The model-predictive controller (agents.mpc): it is the LQR where no constraint binds, its plan
keeps the actuator range, the slew limit and the strain floor it is given, the strain envelope
bounds the linear model's strain between samples, it falls back and says so when the solver
fails, and bad input or a missing solver give clear errors."""

from __future__ import annotations

import sys

import gymnasium as gym
import numpy as np
import pytest
from scipy.linalg import expm

import agents
from agents.mpc import SOLVERS, strain_envelope_rows

pytest.importorskip("daqp")
pytest.importorskip("osqp")


def _z(policy, obs):
    x, u = policy.deviations(obs[None])
    return np.concatenate([x, u], axis=1)[0]


@pytest.mark.parametrize("solver", SOLVERS)
def test_unconstrained_mpc_is_the_lqr(solver):
    env = gym.make("TwinSat-v0", scenario="nominal")
    mpc = agents.make("mpc", env, solver=solver)
    obs, _ = env.reset(seed=0)
    for _ in range(30):
        a_mpc, _ = mpc.predict(obs)
        a_lqr = np.clip(-mpc.lqr.K @ _z(mpc, obs), -1, 1)
        assert mpc.last_info["fallback"] is None
        np.testing.assert_allclose(a_mpc, a_lqr, atol=2e-3)
        obs, *_ = env.step(a_mpc)


@pytest.mark.parametrize("solver", SOLVERS)
def test_the_plan_keeps_the_strain_floor_and_the_actuator_limits(solver):
    env = gym.make("TwinSat-v0", scenario="short-tether")
    mpc = agents.make("mpc", env, solver=solver, strain_margin=0.5, slack_weight=1e3)
    obs, _ = env.reset(seed=1)
    N, m = mpc.horizon, mpc.m
    bound = 1e-4 if solver == "osqp" else 1e-8  # OSQP's feasibility is to its tolerance
    for _ in range(30):
        z = _z(mpc, obs)
        a, _ = mpc.predict(obs)
        if mpc.last_info["fallback"] is not None:
            obs, *_ = env.step(a)
            continue
        v, slack = mpc._prev[:N * m], mpc._prev[N * m:]
        c = mpc.plan(z, v)
        assert np.all(np.abs(c) <= 1 + bound)
        steps = np.diff(np.concatenate([z[8:8 + m], c]).reshape(-1, m), axis=0)
        assert np.all(np.abs(steps) <= mpc._rate + bound)
        # every strain row of the plan is above the floor, up to its tether's slack
        rows = mpc.predicted_strain(z, v).reshape(-1, 4)
        assert np.all(rows + slack[None, :] >= mpc._strain_lo.reshape(-1, 4) - bound)
        assert np.all(slack >= -bound)
        obs, _, te, tr, _ = env.step(a)
        if te or tr:
            break


def test_strain_envelope_bounds_the_stretch_modes_strain_between_samples():
    """For states of the stretch mode (the fast pair), the envelope rows lie below the linear model's
    strain at every instant of the mode's cycle, and by no more than the polygon's factor sec(pi/8)."""
    env = gym.make("TwinSat-v0", scenario="short-tether")
    mpc = agents.make("mpc", env, envelope=False)
    from agents.lqr import normalized_model
    from twinsat_gym.analysis import strain_linearization

    sp = mpc.spec
    A, _ = normalized_model(sp)
    eps, Gx, Gu = strain_linearization(sp.params, sp.action_mode)
    E = np.hstack([Gx, Gu * sp.action_scale[None, :]]) / eps[:, None]
    rows = strain_envelope_rows(E, A)
    lam, V = np.linalg.eig(A)
    k = int(np.argmax(lam.imag))
    ts = np.linspace(0.0, 2 * np.pi / lam[k].imag, 400)
    rng = np.random.default_rng(0)
    for _ in range(10):
        c = complex(*rng.standard_normal(2)) * 1e-4
        z = np.zeros(E.shape[1])
        z[:8] = 2.0 * np.real(V[:, k] * c)
        bound = (rows @ z).reshape(-1, 4).min(axis=0)
        lowest = np.array([E[:, :8] @ (expm(A * t) @ z[:8]) for t in ts]).min(axis=0)
        assert np.all(bound <= lowest + 1e-9 * np.abs(lowest).max())
        assert np.all(bound >= 1.0 / np.cos(np.pi / 8) * lowest - 1e-9 * np.abs(lowest).max())


def test_solver_failure_falls_back_to_the_lqr_and_says_so():
    env = gym.make("TwinSat-v0", scenario="short-tether")
    mpc = agents.make("mpc", env, solver="osqp", max_iter=1)
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        obs, *_ = env.step(np.zeros(4, np.float32))
    a, _ = mpc.predict(obs)
    assert mpc.last_info["fallback"] == "lqr" and mpc.last_info["status"] not in ("solved",)
    np.testing.assert_allclose(a, np.clip(-mpc.lqr.K @ _z(mpc, obs), -1, 1), atol=1e-6)


def test_bad_input_and_missing_solver(monkeypatch):
    env = gym.make("TwinSat-v0", scenario="nominal")
    with pytest.raises(ValueError, match="horizon"):
        agents.make("mpc", env, horizon=1)
    with pytest.raises(ValueError, match="strain_margin"):
        agents.make("mpc", env, strain_margin=1.5)
    with pytest.raises(ValueError, match="solver"):
        agents.make("mpc", env, solver="cplex")
    with pytest.raises(ValueError, match="eccentricity"):
        agents.make("mpc", gym.make("TwinSat-v0", scenario="eccentric"))
    for name in SOLVERS:
        monkeypatch.setitem(sys.modules, name, None)
        with pytest.raises(ImportError, match=r"twinsat_gym\[control\]"):
            agents.make("mpc", env, solver=name)
