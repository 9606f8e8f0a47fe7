"""TwinSat3D-v0 (the three-axis env) and its LQR: API checks, zero action = spatial.simulate, the
planar subspace = TwinSat-v0, batched rows = single env bit for bit, seeding, bad inputs, every
termination reason, rendering; agents.make("lqr3d") refuses uncontrollable loops and holds
episodes that the passive system loses."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import agents
import twinsat_gym  # noqa: F401  (registers the envs)
from twinsat_gym import spatial
from twinsat_gym.envs.config3d import ENV3D_SCHEMA, TERMINATION_REASONS3D, observation_layout3d
from twinsat_gym.envs.twinsat3d_env import TwinSat3DEnv
from twinsat_gym.envs.twinsat_env import TwinSatEnv
from twinsat_gym.envs.vector3d_env import TwinSat3DVectorEnv
from twinsat_gym.spatial import model
from twinsat_gym.spatial.params import P_D, P_L0

PITCH = [0, 1, 2, 3, 9, 10, 11, 12]  # the planar model's state inside the spatial one
OOP = [4, 5, 6, 7, 8, 13, 14, 15, 16, 17]
ANGLES = [0, 1, 2, 4, 5, 6, 7, 8]


def rollout(env, actions, seed, options=None):
    obs, info = env.reset(seed=seed, options=options)
    O, R, S, infos = [obs], [], [info["state"]], []
    for a in actions:
        obs, r, te, tr, info = env.step(a)
        O.append(obs)
        R.append(r)
        S.append(info["state"])
        infos.append(info)
        if te or tr:
            break
    return np.array(O), np.array(R), np.array(S), infos


# --------------------------------------------------------------------------- API
@pytest.mark.parametrize("kwargs", [dict(action_mode="length"), dict(action_mode="offset", offset_axis="pitch"),
                                    dict(action_mode="length+offset", offset_axis="yaw", render_mode="rgb_array")])
def test_check_env_without_warnings(kwargs):
    env = gym.make("TwinSat3D-v0", **kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert not caught, [str(w.message) for w in caught]


def test_registered_spaces_and_layout():
    env = gym.make("TwinSat3D-v0", action_mode="length+offset")
    assert env.action_space.shape == (8,) and env.observation_space.shape == (26,)
    layout = observation_layout3d("length+offset")
    assert [r[0] for r in layout[:18]] == ["alpha1", "alpha2", "beta", "dl_rel", "roll1", "yaw1", "roll2", "yaw2",
                                           "gamma", "dalpha1", "dalpha2", "dbeta", "dl_rate_rel", "droll1", "dyaw1",
                                           "droll2", "dyaw2", "dgamma"]
    venv = gym.make_vec("TwinSat3D-v0", num_envs=3, vectorization_mode="vector_entry_point")
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (3, 22)
    # the observation inverts to the state
    u = env.unwrapped
    obs, info = env.reset(seed=3)
    state, frac = u.obs_to_state(obs)
    np.testing.assert_allclose(state, info["state"], rtol=1e-6, atol=1e-9)
    np.testing.assert_array_equal(frac, 0.0)
    # the signatures show the schema
    import inspect

    names = [p for p in inspect.signature(TwinSat3DEnv).parameters]
    assert names == [a.name for a in ENV3D_SCHEMA]


# --------------------------------------------------------------------------- physics
def test_zero_action_equals_spatial_simulate():
    """A zero-action episode is the passive spatial model: within 1e-5 of each angle's excursion and
    1e-6 l_e on l of spatial.simulate (DOP853, rtol 1e-12) over half an orbit (RK4 at omega_h = 0.5;
    roll is unstable, so the out-of-plane kick is small)."""
    env = TwinSat3DEnv(rate_range=0.02, out_of_plane_rate_range=1e-3)
    _, _, S, _ = rollout(env, np.zeros((50, 4)), seed=1)
    assert S.shape == (51, 18)
    tr = spatial.simulate(env.params, state0=S[0], orbits=0.5, samples_per_orbit=100, rtol=1e-12, atol=1e-14)
    assert tr.status == 0 and tr.state.shape == S.shape
    amp = np.max(np.abs(tr.state - tr.state[0]), axis=0)
    err = np.max(np.abs(S - tr.state), axis=0)
    assert np.all(err[ANGLES] <= 1e-5 * amp[ANGLES]), (err[ANGLES], amp[ANGLES])
    assert err[3] <= 1e-6 * env.l_e
    assert np.max(np.abs(S[:, [4, 6]])) > 1e-3  # the out-of-plane motion is really there
    # the zero action keeps the nominal geometry exactly
    np.testing.assert_array_equal(env.engine.systems["p"][0], env.params.as_array())


@pytest.mark.parametrize("mode", ["length", "offset", "length+offset"])
def test_planar_subspace_is_twinsat_v0(mode):
    """Without an out-of-plane kick and with actions on the roll-axis offsets and the lengths, the
    pitch coordinates follow TwinSat-v0 for the same params, seed (kick) and actions to 1e-9, the
    out-of-plane ones stay exactly zero, and with the same weights the rewards agree."""
    e3 = TwinSat3DEnv(action_mode=mode, out_of_plane_rate_range=0.0, reward_weights={"pitch": 0.8, "roll_yaw": 0.0})
    e2 = TwinSatEnv(action_mode=mode)
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, (30, e3.action_dim))
    _, R3, S3, I3 = rollout(e3, actions, seed=5)
    O2, R2, S2, I2 = rollout(e2, actions, seed=5)
    assert len(S3) == len(S2) == 31
    assert e3.nsub == e2.nsub
    np.testing.assert_array_equal(S3[:, OOP], 0.0)
    np.testing.assert_allclose(S3[:, PITCH], S2, rtol=0, atol=1e-9)
    np.testing.assert_allclose(R3, R2, rtol=0, atol=1e-9)
    signs = np.array([-1.0, 1.0, 1.0, -1.0])  # d_ij,z = sigma a_ij (the roll-axis offsets)
    for i3, i2 in zip(I3, I2, strict=True):
        np.testing.assert_allclose(i3["strain"], i2["strain"].ravel(), rtol=0, atol=1e-10)
        want = ([i2["actuator"]["lengths"].ravel()] if "length" in mode else []) + \
            ([signs * i2["actuator"]["offsets"].ravel()] if "offset" in mode else [])
        np.testing.assert_allclose(i3["actuator"], np.concatenate(want), rtol=0, atol=1e-12)


def test_cross_track_attachment_pushes_out_of_the_plane():
    """An attachment point off the orbit plane gives out-of-plane forces at a planar state (the rhs's
    planar shortcut must not zero them): continuous with the states next to it."""
    sp = spatial.SpatialParams()
    d = sp.d
    d[0, 0] = 0.02
    p = spatial.SpatialParams(sp.planar, attachments=d).as_array()
    y = spatial.equilibrium_state(sp)
    f0 = model.derivative(0.0, y, p)
    y1 = y.copy()
    y1[4] = 1e-12
    f1 = model.derivative(0.0, y1, p)
    assert np.max(np.abs(f0[13:])) > 1e-3
    np.testing.assert_allclose(f0[13:], f1[13:], rtol=1e-6, atol=1e-9)


def test_reward_is_survival_minus_the_weighted_cost():
    w = {"pitch": 0.3, "roll_yaw": 0.5, "effort": 0.1, "slew": 0.1, "survival": 2.0}
    env = TwinSat3DEnv(action_mode="offset", offset_axis="pitch", reward_weights=w)
    env.reset(seed=0)
    for a in (np.zeros(4), np.full(4, 0.5), np.array([1.0, -1.0, 0.2, 0.0])):
        _, r, te, _, info = env.step(a)
        ri = info["reward_info"]
        cost = (0.3 * ri["pitch"] + 0.5 * ri["roll_yaw"] + 0.1 * ri["effort"] + 0.1 * ri["slew"]) / 1.0
        assert not te
        assert r == pytest.approx(2.0 - cost, abs=1e-12) and ri["cost"] == pytest.approx(cost, abs=1e-12)
        assert ri["effort"] == pytest.approx(np.mean(np.clip(a, -1, 1) ** 2))
        x0 = np.radians(3.0)
        st = info["state"]
        assert ri["roll_yaw"] == pytest.approx(np.mean(1 - np.exp(-(st[[4, 5, 6, 7, 8]] / x0) ** 2)))
        assert 0.0 <= ri["slew"] <= 1.0


def test_actuator_slew_and_offset_axis():
    env = TwinSat3DEnv(action_mode="offset", offset_axis="pitch", slew_orbits=0.5)
    env.reset(seed=0)
    p0 = env.params.as_array()
    idx = env.parameter_index
    _, _, _, _, info = env.step(np.ones(4))
    move = info["actuator"] - p0[idx]
    np.testing.assert_allclose(move, 2 * 0.05 / (0.5 * 2 * np.pi) * env.dt, rtol=1e-12)  # slew-limited
    np.testing.assert_array_equal((idx - P_D) % 3, 0)  # the x (pitch-axis) components of d_ij
    np.testing.assert_array_equal((TwinSat3DEnv(action_mode="offset").parameter_index - P_D) % 3, 2)


# --------------------------------------------------------------------------- batching and seeding
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_batched_rows_equal_single_envs_bit_for_bit(mode):
    n = 20  # >= PARALLEL_MIN_ROWS3D: the threaded kernel
    kw = dict(action_mode="length+offset", offset_axis="pitch", max_orbits=0.3)
    venv = TwinSat3DVectorEnv(n, autoreset_mode=mode, **kw)
    obs_v, _ = venv.reset(seed=10)
    A = np.random.default_rng(1).uniform(-1, 1, (45, n, 8))
    OV, RV, DV = [obs_v], [], []
    for a in A:
        o, r, te, tr, info = venv.step(a)
        OV.append(o)
        RV.append(r)
        DV.append(te | tr)
    OV, RV, DV = np.array(OV), np.array(RV), np.array(DV)
    assert DV[:40].any()  # episodes ended and were reset inside the run
    for i in (0, 7, 19):
        env = TwinSat3DEnv(**kw)
        obs, _ = env.reset(seed=10 + i)
        np.testing.assert_array_equal(obs, OV[0, i])
        for k in range(45):
            obs, r, te, tr, _ = env.step(A[k, i])
            assert r == RV[k, i]
            if te or tr:
                assert DV[k, i]
                break
            np.testing.assert_array_equal(obs, OV[k + 1, i])


def test_seeding_is_reproducible():
    a = [TwinSat3DEnv().reset(seed=s)[0] for s in (4, 4, 5)]
    np.testing.assert_array_equal(a[0], a[1])
    assert not np.array_equal(a[0], a[2])
    obs, info = TwinSat3DEnv(rate_range=0.05, out_of_plane_rate_range=0.02).reset(seed=4)
    rates = info["state"][9:]
    assert rates[3] == 0.0 and np.all(np.abs(rates[:3]) <= 0.05) and np.all(np.abs(rates[4:]) <= 0.02)
    assert np.all(rates[4:] != 0.0)  # the kick is in all axes
    # the pitch kick is TwinSat-v0's for the same seed
    np.testing.assert_array_equal(rates[:3], TwinSatEnv().reset(seed=4)[1]["state"][4:7])
    e1, e2 = TwinSat3DEnv(), TwinSat3DEnv()
    e1.reset(seed=9)
    e2.reset(seed=9)
    for _ in range(5):
        o1 = e1.step(np.full(4, 0.3))[0]
        o2 = e2.step(np.full(4, 0.3))[0]
        np.testing.assert_array_equal(o1, o2)


def test_truncation_at_max_orbits():
    env = TwinSat3DEnv(params=spatial.radial_attachments(spatial.SpatialParams(), 0.8), max_orbits=0.25,
                       rate_range=0.01, out_of_plane_rate_range=0.01)
    _, _, S, infos = rollout(env, np.zeros((100, 4)), seed=0)
    assert len(infos) == 25 and "termination_reason" not in infos[-1]
    assert infos[-1]["theta"] == pytest.approx(0.5 * np.pi)
    with pytest.raises(RuntimeError, match="ended episode"):
        env.step(np.zeros(4))


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("kwargs,match", [
    (dict(action_mode="pitch"), "action_mode"), (dict(offset_axis="x"), "offset_axis"),
    (dict(steps_per_orbit=2), "steps_per_orbit"), (dict(max_orbits=-1), "max_orbits"),
    (dict(rate_range=20), "rate_range"), (dict(out_of_plane_rate_range=-0.1), "out_of_plane_rate_range"),
    (dict(angle_limit_deg=90), "angle_limit_deg"), (dict(omega_h=3.0), "omega_h"),
    (dict(reward_weights={"angle": 1.0}), "reward_weights"), (dict(reward_weights={"pitch": -1}), "pitch"),
    (dict(render_mode="human"), "render_mode"), (dict(bogus=1), "bogus"), (dict(min_separation=6.0), "min_separation"),
    (dict(params={"eccentricity": 0.1}), "eccentricity"), (dict(max_strain=1e-5), "max_strain"),
    (dict(length_range=0.5), "length_range"), (dict(offset_range=2.0), "offset_range")])
def test_bad_constructor_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TwinSat3DEnv(**kwargs)


def test_bad_actions_and_options():
    env = TwinSat3DEnv()
    env.reset(seed=0)
    for bad in (np.array([np.nan, 0, 0, 0]), np.zeros(3), "x"):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    before = env.state
    with pytest.raises(ValueError, match="NaN"):
        env.step([0, np.inf, 0, 0])
    np.testing.assert_array_equal(env.state, before)  # nothing changed
    for options, match in ((dict(rates0=[0] * 8), "rates0"), (dict(angles0=[0] * 7 + [2.0]), "angles0"),
                           (dict(foo=1), "foo"), (dict(angles0=[0.9] + [0] * 7), "angle_limit_deg")):
        with pytest.raises(ValueError, match=match):
            env.reset(options=options)
    venv = TwinSat3DVectorEnv(2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions\[1\]"):
        venv.step(np.array([[0, 0, 0, 0], [0, np.nan, 0, 0]]))
    with pytest.raises(ValueError, match="num_envs"):
        TwinSat3DVectorEnv(0)


# --------------------------------------------------------------------------- terminations
def _end(env, action, options=None, steps=200):
    env.reset(seed=0, options=options)
    for _ in range(steps):
        obs, r, te, tr, info = env.step(action)
        assert np.all(np.isfinite(obs)) and np.isfinite(r)
        if te or tr:
            return info.get("termination_reason", "truncated"), info
    return "running", info


def test_every_termination_reason_is_reachable():
    reasons = {}
    # the paper's geometry and default inertias: roll is unstable, the passive system tumbles
    reasons["tumbling"] = _end(TwinSat3DEnv(), np.zeros(4))
    env = TwinSat3DEnv(rate_range=0.0, out_of_plane_rate_range=0.0)
    env.reset(seed=0)
    strain = env.step(np.zeros(4))[4]["strain"]
    reasons["tether_break"] = _end(TwinSat3DEnv(max_strain=1.05 * strain.max(), rate_range=0.0,
                                                out_of_plane_rate_range=0.0), -np.ones(4))
    reasons["collision"] = _end(TwinSat3DEnv(min_separation=0.999 * env.l_e, rate_range=0.0,
                                             out_of_plane_rate_range=0.0), np.zeros(4),
                                {"rates0": [0, 0, 0, -2.0, 0, 0, 0, 0, 0]})
    # a coarse step across the coordinates' singularity (roll1 at 90 deg) blows the integration up
    nf_env = TwinSat3DEnv(angle_limit_deg=85, steps_per_orbit=4, omega_h=2.7)
    reasons["nonfinite"] = _end(nf_env, np.zeros(4), {"angles0": [0, 0, 0, 1.45, 0, 0, 0, 0],
                                                       "rates0": [0, 0, 0, 0, 10, 0, 0, 0, 0]})
    for name, (got, info) in reasons.items():
        assert got == name, (name, got)
        assert np.all(np.isfinite(info["state"]))
    assert set(reasons) == set(TERMINATION_REASONS3D.values())
    np.testing.assert_array_equal(nf_env.state[:9], nf_env.q_eq + [0, 0, 0, 0, 1.45, 0, 0, 0, 0])  # step undone


def test_vector_env_reports_termination_reason_and_final_obs():
    venv = TwinSat3DVectorEnv(3, autoreset_mode=AutoresetMode.SAME_STEP)
    venv.reset(seed=0)
    for _ in range(100):
        obs, r, te, tr, info = venv.step(np.zeros((3, 4)))
        if te.any():
            break
    assert te.any() and set(info["termination_reason"][te]) == {"tumbling"}
    assert info["_final_obs"].tolist() == te.tolist()
    i = int(np.flatnonzero(te)[0])
    assert not np.array_equal(info["final_obs"][i], obs[i])  # the new episode's first observation
    np.testing.assert_array_equal(info["state"][i], venv.state[i])  # info holds the new episode's state
    assert info["final_info"]["termination_reason"][i] == "tumbling"
    assert np.degrees(np.max(np.abs(info["final_info"]["state"][i][ANGLES]))) > 45.0
    assert np.all(venv.engine.systems["k"][te] == 0)


# --------------------------------------------------------------------------- rendering
def test_render_shows_both_planes():
    env = TwinSat3DEnv(render_mode="rgb_array")
    env.reset(seed=0, options={"angles0": [0, 0, 0, 0.5, 0.3, -0.4, 0, 0.2]})
    frame = env.render()
    assert frame.shape == (360, 720, 3) and frame.dtype == np.uint8
    left, right = frame[:, :360], frame[:, 360:]
    assert left.std() > 5 and right.std() > 5  # both views are drawn
    env.reset(seed=0, options={"angles0": [0] * 8})
    assert not np.array_equal(env.render()[:, 360:], right)  # the cross-track view shows roll/yaw
    assert TwinSat3DVectorEnv(2, render_mode="rgb_array").render()[1].shape == (360, 720, 3)


# --------------------------------------------------------------------------- LQR
def test_lqr3d_refuses_a_loop_without_roll_authority():
    """The paper's geometry with actions symmetric about the orbit plane: roll unstable and uncontrollable."""
    for kw in (dict(action_mode="length"), dict(action_mode="offset"), dict(action_mode="offset", offset_axis="yaw")):
        with pytest.raises(ValueError, match=r"not stabilizable.*roll1.*uncontrollable"):
            agents.make("lqr3d", TwinSat3DEnv(**kw))
    with pytest.raises(ValueError, match="TwinSat3D-v0"):
        agents.make("lqr3d", TwinSatEnv())


@pytest.mark.parametrize("params", [None, "radial"])
def test_lqr3d_holds_episodes_the_passive_system_loses(params):
    """Lengths plus cross-track offsets: the LQR holds all three axes for 5 orbits from seeded kicks
    in every axis, where the passive system tumbles in roll (the paper's geometry, and radial offsets
    below the critical one)."""
    sp = spatial.SpatialParams()
    if params == "radial":
        sp = spatial.radial_attachments(sp, 0.5 * spatial.critical_radial_offset(sp))
        assert not spatial.linear_modes(sp).stable
    env = TwinSat3DEnv(params=sp, action_mode="length+offset", offset_axis="pitch")
    lqr = agents.make("lqr3d", env)
    assert lqr.design.rho < 1.0
    passive = agents.make("passive", env)
    for seed in range(3):
        for policy, holds in ((lqr, True), (passive, False)):
            obs, _ = env.reset(seed=seed)
            for _ in range(env.max_steps):
                obs, _, te, tr, info = env.step(policy.predict(obs)[0])
                if te or tr:
                    break
            assert tr == holds and te != holds, (policy.name, seed, info.get("termination_reason"))
            if holds:
                assert np.degrees(np.max(np.abs(info["state"][ANGLES]))) < 1.0
    # the batched env takes the same policy
    venv = TwinSat3DVectorEnv(4, params=sp, action_mode="length+offset", offset_axis="pitch")
    obs, _ = venv.reset(seed=0)
    for _ in range(50):
        obs, _, te, _, _ = venv.step(lqr.predict(obs)[0])
        assert not te.any()


def test_the_paper_geometry_holds_pitch_but_not_roll():
    """The RL-benchmark case of issue 28 (default params, length actions): passively, a pitch-only kick
    is held for 5 orbits, and any out-of-plane kick ends in a roll tumble."""
    for oop, held in ((0.0, True), (1e-6, False)):
        env = TwinSat3DEnv(out_of_plane_rate_range=oop)
        for seed in range(2):
            env.reset(seed=seed)
            peak = np.zeros(9)
            for _ in range(env.max_steps):
                _, _, te, tr, info = env.step(np.zeros(4))
                peak = np.maximum(peak, np.abs(info["state"][:9]))
                if te or tr:
                    break
            assert tr == held and te != held
            if not held:
                assert info["termination_reason"] == "tumbling"
                assert max(peak[4], peak[6]) > np.radians(45.0)  # roll1 or roll2 crossed the limit


def test_batched_rk4_equals_one_system_at_a_time():
    """spatial.rk4.rk4_rows (threads over rows) gives each row's rk4_ramp bit for bit, and the zero
    command keeps the parameters exactly."""
    from twinsat_gym.spatial import rk4

    sp = spatial.SpatialParams()
    p = sp.as_array()
    rng = np.random.default_rng(3)
    n = 5
    Y = np.tile(spatial.equilibrium_state(sp), (n, 1))
    Y[:, 9:] += rng.uniform(-0.05, 0.05, (n, 18 - 9))
    Y[:, 12] = 0.0
    idx = np.arange(P_L0, P_L0 + 4)  # the four rest lengths
    P0 = np.tile(p, (n, 1))
    CMD = P0[:, idx] * (1.0 + rng.uniform(-3e-3, 3e-3, (n, 4)))
    CMD[0] = p[idx]  # row 0: the zero action
    RATE = np.full((n, 4), 0.2)
    nsub = np.array([16, 16, 8, 4, 16])
    Yb, Pb = Y.copy(), np.empty_like(P0)
    rk4.rk4_rows(Yb, P0, idx, CMD, RATE, np.zeros(n), 2 * np.pi / 100, nsub, Pb)
    for r in range(n):
        y, pr = Y[r].copy(), np.empty(p.size)
        rk4.rk4_ramp(y, P0[r], idx, CMD[r], RATE[r], 0.0, 2 * np.pi / 100, int(nsub[r]), pr)
        np.testing.assert_array_equal(Yb[r], y)
        np.testing.assert_array_equal(Pb[r], pr)
    np.testing.assert_array_equal(Pb[0], p)
    assert not np.array_equal(Pb[1], p)
