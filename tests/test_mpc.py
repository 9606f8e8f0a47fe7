"""The model-predictive controller (agents.mpc): it is the LQR where no constraint binds, it keeps
the linearized strains of its plan above the floor it is given, it falls back and says so when
OSQP fails, and bad input or a missing solver give clear errors."""

from __future__ import annotations

import sys

import gymnasium as gym
import numpy as np
import pytest

import agents

pytest.importorskip("osqp")


def _z(policy, obs):
    x, u = policy.deviations(obs[None])
    return np.concatenate([x, u], axis=1)[0]


def test_unconstrained_mpc_is_the_lqr():
    env = gym.make("TwinSat-v0", scenario="nominal")
    mpc = agents.make("mpc", env)
    obs, _ = env.reset(seed=0)
    for _ in range(30):
        a_mpc, _ = mpc.predict(obs)
        a_lqr = np.clip(-mpc.lqr.K @ _z(mpc, obs), -1, 1)
        assert mpc.last_info["status"] in ("solved", "solved inaccurate") and mpc.last_info["fallback"] is None
        np.testing.assert_allclose(a_mpc, a_lqr, atol=2e-3)
        obs, *_ = env.step(a_mpc)


def test_the_plan_keeps_the_strain_floor_and_the_actuator_limits():
    env = gym.make("TwinSat-v0", scenario="short-tether")
    mpc = agents.make("mpc", env, strain_margin=0.9)
    obs, _ = env.reset(seed=1)
    for _ in range(40):
        mpc.predict(obs)
        z = _z(mpc, obs)
        sol = mpc._prev
        N, m = mpc.horizon, mpc.m
        v, slack = sol[:N * m], sol[N * m:]
        c = mpc.plan(z, v)
        assert np.all(np.abs(c) <= 1 + 1e-4)
        steps = np.diff(np.concatenate([z[8:8 + m], c]).reshape(-1, m), axis=0)
        assert np.all(np.abs(steps) <= mpc._rate + 1e-4)
        # the plan's predicted strains stay above the floor (up to the penalized slack, ~0 here)
        assert np.all(mpc.predicted_strain(z, v) + slack >= mpc._strain_lo - 1e-7)
        assert np.max(slack) < 1e-6
        obs, _, te, tr, _ = env.step(mpc.predict(obs)[0])
        if te or tr:
            break


def test_solver_failure_falls_back_to_the_lqr_and_says_so():
    env = gym.make("TwinSat-v0", scenario="short-tether")
    mpc = agents.make("mpc", env, max_iter=1)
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
    with pytest.raises(ValueError, match="eccentricity"):
        agents.make("mpc", gym.make("TwinSat-v0", scenario="eccentric"))
    monkeypatch.setitem(sys.modules, "osqp", None)
    with pytest.raises(ImportError, match=r"twinsat_gym\[control\]"):
        agents.make("mpc", env)
