"""The attitude-hold agent at any stiffness, and the floor on the peak pitch of any internal-force controller."""

from __future__ import annotations

import math

import numpy as np
import pytest

import agents
from agents.gated import rigid_pitch_model
from agents.hold import AttitudeHoldPolicy, held_rigid_poles, peak_pitch_floor
from agents.rollout import run_episodes
from twinsat_gym import SystemParams
from twinsat_gym.envs.twinsat_env import TwinSatEnv
from twinsat_gym.envs.vector_env import TwinSatVectorEnv

STIFF = SystemParams(C=1e8, lt0=1.8)  # passively unstable (l_t0 below critical), real stiffness
BOX = 0.003  # the length box, passed explicitly


def _whole_system(ep, params):
    """theta_c and theta_c' at the start of each episode, and each episode's peak pitch, rad."""
    y = ep.state[0]
    i_d = y[:, 3] ** 2 / params.k
    i_t = 1.0 + 1.0 / params.g + i_d
    th = (y[:, 0] + y[:, 1] / params.g + i_d * y[:, 2]) / i_t
    thd = (y[:, 4] + y[:, 5] / params.g + i_d * y[:, 6]) / i_t
    peak = np.where(ep.valid(), np.abs(ep.state[..., :3]).max(axis=2), 0.0).max(axis=0)
    return th, thd, peak


@pytest.mark.parametrize("C", [1e4, 1e8])
def test_hold_keeps_an_unstable_system_that_tumbles_passively(C):
    params = STIFF.replace(C=C)
    venv = TwinSatVectorEnv(4, params=params, action_mode="length", max_orbits=1.5, length_range=BOX)
    assert run_episodes(agents.make("passive", venv), venv, seed=0).terminated.all()
    ep = run_episodes(agents.make("hold", venv), venv, seed=0)
    assert not ep.terminated.any()
    assert np.degrees(_whole_system(ep, params)[2]).max() < 3.5


def test_hold_command_tilts_each_satellite_toward_the_vertical():
    env = TwinSatEnv(params=STIFF, action_mode="length", length_range=BOX)
    pol = AttitudeHoldPolicy(env, line_gain=0.7, rate_gain=0.0)
    env.reset(seed=0)
    # the line pitched +0.5 deg, the satellites with it, at rest: both tilts are -0.7 * 0.5 deg
    state = pol.x_eq.copy()
    state[:3] = np.radians(0.5)
    obs = np.concatenate([state[:3] / 0.05, [0.0], state[4:7] / 0.1, [0.0], np.zeros(4)])
    a, _ = pol.predict(obs)
    unit = 0.1 * pol.x_eq[3] / (1.8 * env.unwrapped.action_scale[0])  # a l / (l0 s)
    assert a[1] == pytest.approx(math.sin(np.radians(-0.35)) * unit, rel=1e-5)
    assert a[0] == pytest.approx(-a[1]) and a[2] == pytest.approx(a[0]) and a[3] == pytest.approx(a[1])
    # satellite 1 turning at +0.01 rad/rad: only its own tilt gains the rate term
    obs2 = obs.copy()
    obs2[4] = 0.01 / 0.1
    a2, _ = AttitudeHoldPolicy(env, line_gain=0.7, rate_gain=0.3).predict(obs2)
    assert a2[1] < a[1] and a2[3] == pytest.approx(a[3])


def test_hold_refuses_what_it_cannot_do():
    env = TwinSatEnv(params=STIFF, action_mode="length", length_range=BOX)
    i_d = STIFF.lt0**2 / STIFF.k
    with pytest.raises(ValueError, match="line_gain"):  # the held system still unstable
        AttitudeHoldPolicy(env, line_gain=0.9 * (1.0 - i_d / 2.0))
    for bad in ({"line_gain": 2.0}, {"rate_gain": -0.1}, {"hold_deg": float("nan")}, {"max_tilt_rate": 0.0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            AttitudeHoldPolicy(env, **bad)
    with pytest.raises(ValueError, match="action_mode"):
        AttitudeHoldPolicy(TwinSatEnv(params=STIFF, action_mode="offset"))
    with pytest.raises(ValueError, match="length_range"):  # a box scaled down with C cannot tilt enough
        AttitudeHoldPolicy(TwinSatEnv(params=STIFF, action_mode="length", length_range=3e-7))
    with pytest.raises(ValueError, match="slew_orbits"):  # an actuator twice as fast as the default
        AttitudeHoldPolicy(TwinSatEnv(params=STIFF, action_mode="length", length_range=2 * BOX))
    with pytest.raises(ValueError, match="eccentricity"):
        AttitudeHoldPolicy(TwinSatEnv(params=STIFF.replace(eccentricity=0.01), action_mode="length",
                                      length_range=BOX))


def test_held_stiffness_is_the_gravity_gradient_of_the_tilted_satellites():
    env = TwinSatEnv(params=STIFF, action_mode="length", length_range=BOX)
    pol = AttitudeHoldPolicy(env, line_gain=0.7)
    _, kappa, _ = rigid_pitch_model(STIFF, float(pol.x_eq[3]))
    i_d = float(pol.x_eq[3]) ** 2 / STIFF.k
    assert kappa > 0.0  # passively unstable
    assert pol.kappa_hold == pytest.approx(3.0 * (0.3 * 2.0 - i_d))
    assert pol.kappa_hold < 0.0  # held: restoring


def test_peak_pitch_floor_closed_forms():
    p = SystemParams(C=1e8, lt0=5.0)
    l = 5.0
    i_t, kappa, _ = rigid_pitch_model(p, l)
    s_plus_d = 2.0 + l * l / p.k  # S + I_d, S = Ir1 + Ir2 / g = 2 for the paper's satellites
    assert kappa / 3.0 + 2.0 * l * l / p.k == pytest.approx(s_plus_d)
    w = 0.03
    assert peak_pitch_floor(p, l, 0.0, w) == pytest.approx(w * math.sqrt(i_t / (6.0 * s_plus_d)))
    # against the stiff-limit passive peak w / omega_p: the ratio sqrt((I_d - S) / (2 (I_d + S))) < 1/sqrt(2)
    passive = w / math.sqrt(-kappa / i_t)
    i_d = l * l / p.k
    assert peak_pitch_floor(p, l, 0.0, w) / passive == pytest.approx(math.sqrt((i_d - 2.0) / (2 * (i_d + 2.0))))
    assert peak_pitch_floor(p, l, 0.01, -w) == 0.01  # moving back toward zero: the start is the floor
    assert peak_pitch_floor(p, l, 0.01, w) > 0.01
    with pytest.raises(ValueError, match="rate0"):
        peak_pitch_floor(p, l, 0.0, float("nan"))


def test_no_agent_goes_below_the_floor_and_passive_sits_near_its_stiff_limit():
    """The floor holds episode by episode for every agent (the env's kicks start at zero angle), and the
    passive peak of a stable stiff system is at least the stiff-limit value the floor is compared with."""
    params = SystemParams(C=1e8, lt0=5.0)
    venv = TwinSatVectorEnv(8, params=params, action_mode="length", max_orbits=1.0, length_range=BOX)
    i_t, kappa, _ = rigid_pitch_model(params, 5.0)
    for name, kw in (("passive", {}), ("hold", {"max_tilt_rate": 3.0}),
                     ("gated", {"allow_stable": True, "max_tilt_rate": 3.0})):
        ep = run_episodes(agents.make(name, venv, **kw), venv, seed=0)
        th, thd, peak = _whole_system(ep, params)
        floor = np.array([peak_pitch_floor(params, float(ep.state[0, i, 3]), th[i], thd[i]) for i in range(8)])
        assert np.all(peak >= floor), (name, peak / floor)
        if name == "passive":
            assert np.all(peak >= 0.98 * np.abs(thd) / math.sqrt(-kappa / i_t))


def test_held_rigid_model_closed_forms():
    i_d = 1.8**2 / STIFF.k
    # line_gain = 1: the satellites level, the dumbbell librates undamped at sqrt(3)
    ev = held_rigid_poles(STIFF, 1.8, 1.0, 0.3)
    assert np.allclose(sorted(ev[np.abs(ev.imag) > 0].imag), [-math.sqrt(3.0), math.sqrt(3.0)])
    assert np.allclose(ev[np.abs(ev.imag) > 0].real, 0.0, atol=1e-12)
    # rate_gain -> 0: alpha = (1 - k) beta held rigidly, undamped at omega^2 = 3 (I_d - S (1 - k)) / (I_d + 2 (1 - k))
    ev = held_rigid_poles(STIFF, 1.8, 0.7, 1e-6)
    slow = ev[np.abs(ev.imag) > 0]
    assert abs(slow[0].imag) == pytest.approx(math.sqrt(3 * (i_d - 2 * 0.3) / (i_d + 2 * 0.3)), rel=1e-3)
    assert np.all(np.abs(slow.real) < 1e-4)
    # the defaults: a damped slow pair, every pole stable
    ev = AttitudeHoldPolicy(TwinSatEnv(params=STIFF, action_mode="length", length_range=BOX)).rigid_poles
    assert np.all(ev.real < 0.0) and np.any(np.abs(ev.imag) > 1.0)
    with pytest.raises(ValueError, match="rate_gain"):
        held_rigid_poles(STIFF, 1.8, 0.7, 0.0)


def test_held_rigid_model_predicts_the_closed_loop_at_the_papers_stiffness():
    """A small line kick at C = 1e4 (the tethers stay taut): the whole-system pitch of the env under
    the law rings down at the rigid model's slow pair (decay within 15 %, frequency within 5 %)."""
    params = STIFF.replace(C=1e4)
    env = TwinSatEnv(params=params, action_mode="length", length_range=BOX, max_orbits=6.0)
    pol = AttitudeHoldPolicy(env)
    obs, _ = env.reset(seed=0, options={"rates0": [0.0, 0.0, 0.003, 0.0]})
    th = []
    for _ in range(600):
        obs, _, term, trunc, info = env.step(pol.predict(obs)[0])
        y = info["state"]
        i_d = y[3] ** 2 / params.k
        th.append((y[0] + y[1] / params.g + i_d * y[2]) / (1.0 + 1.0 / params.g + i_d))
        assert not term
    th = np.array(th)
    t = np.arange(1, th.size + 1) * env.unwrapped.dt
    pk = np.array([i for i in range(1, th.size - 1) if abs(th[i]) >= max(abs(th[i - 1]), abs(th[i + 1]))])
    pk = pk[t[pk] > 1.0]
    decay = np.polyfit(t[pk], np.log(np.abs(th[pk])), 1)[0]
    zc = np.flatnonzero(np.diff(np.sign(th)) != 0)
    freq = math.pi / np.mean(np.diff(t[zc]))
    slow = pol.rigid_poles[np.argmax(np.abs(pol.rigid_poles.imag))]
    assert decay == pytest.approx(slow.real, rel=0.15)
    assert freq == pytest.approx(abs(slow.imag), rel=0.05)
