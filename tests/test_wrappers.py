"""The perturbation wrappers (twinsat_gym.wrappers): Gymnasium's checker, seeding, what each
perturbation does to the loop, and bad input."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import agents
from agents.base import ControlSpec
from twinsat_gym import SystemParams
from twinsat_gym.wrappers import ActionDelay, ActuatorBias, DisturbanceTorque, ObservationNoise, ParameterMismatch


def _env(**kw):
    return gym.make("TwinSat-v0", scenario="nominal", max_orbits=1, **kw)


WRAPPED = {
    "noise": lambda: ObservationNoise(_env(), angle_std=0.002, rate_std=0.001),
    "delay": lambda: ActionDelay(_env(), steps=2),
    "bias": lambda: ActuatorBias(_env(), bias=0.1),
    "torque": lambda: DisturbanceTorque(_env(), impulse=(0.01, 0.0, 0.0), impulse_steps=(5,), constant=(1e-4, 0, 0)),
    "mismatch": lambda: ParameterMismatch(_env(), C=8e3, lt0=4.9),
}


@pytest.mark.parametrize("name", sorted(WRAPPED))
def test_wrappers_pass_the_checker_and_are_deterministic(name):
    env = WRAPPED[name]()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        check_env(env, skip_render_check=True)
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=3)
        out = [obs]
        rng = np.random.default_rng(0)
        for _ in range(20):
            obs, r, te, tr, _ = env.step(rng.uniform(-0.2, 0.2, env.action_space.shape).astype(np.float32))
            out.append(np.r_[obs, r])
        runs.append(np.concatenate(out))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_each_perturbation_does_what_it_says():
    base = _env()
    obs0, _ = base.reset(seed=1)
    # noise: only angles and rates change, by about the stated sigma
    noisy = ObservationNoise(_env(), angle_std=0.01, rate_std=0.0)
    o, _ = noisy.reset(seed=1)
    u = base.unwrapped
    d = (o - obs0) * u.obs_scale
    assert np.all(d[3:] == 0.0) and 0.0 < np.max(np.abs(d[:3])) < 0.05
    # delay: the first `steps` steps are passive, then the actions arrive in order
    delayed = ActionDelay(_env(), steps=2)
    delayed.reset(seed=1)
    a1 = np.full(4, 0.5, np.float32)
    _, _, _, _, i1 = delayed.step(a1)
    _, _, _, _, i2 = delayed.step(np.zeros(4, np.float32))
    _, _, _, _, i3 = delayed.step(np.zeros(4, np.float32))
    nominal = u.actuator["lengths"]
    assert np.allclose(i1["actuator"]["lengths"], nominal) and np.allclose(i2["actuator"]["lengths"], nominal)
    assert not np.allclose(i3["actuator"]["lengths"], nominal)
    # bias: a zero action moves the actuators by bias x range
    biased = ActuatorBias(_env(), bias=0.1)
    biased.reset(seed=1)
    b = biased.unwrapped
    for _ in range(5):
        _, _, _, _, info = biased.step(np.zeros(4, np.float32))
    np.testing.assert_allclose(info["actuator"]["lengths"].ravel() - b.nominal_params.l0.ravel(), 0.1 * b.action_scale,
                               rtol=1e-7)  # the action is float32
    # torque: the impulse adds to the rate at the step it is listed for
    kicked = DisturbanceTorque(_env(), impulse=(0.02, 0.0, 0.0), impulse_steps=(3,))
    plain = _env()
    kicked.reset(seed=2)
    plain.reset(seed=2)
    for _ in range(3):
        _, _, _, _, ik = kicked.step(np.zeros(4, np.float32))
        _, _, _, _, ip = plain.step(np.zeros(4, np.float32))
    assert ik["state"][4] == pytest.approx(ip["state"][4])  # info is the state before the kick
    assert kicked.unwrapped.state[4] == pytest.approx(ip["state"][4] + 0.02)
    assert ik["disturbance"][0] == 0.02
    # mismatch: the env runs the perturbed parameters, controllers see the nominal ones
    mm = ParameterMismatch(_env(), C=8e3)
    assert mm.unwrapped.params.C == 8e3 and ControlSpec.from_env(mm).params == SystemParams()
    lqr = agents.make("lqr", mm)
    obs, _ = mm.reset(seed=0)
    for _ in range(100):
        obs, _, te, tr, _ = mm.step(lqr.predict(obs)[0])
        assert not te


def test_wrapper_arguments_out_of_range_raise_naming_them():
    with pytest.raises(ValueError, match="angle_std"):
        ObservationNoise(_env(), angle_std=-1.0)
    with pytest.raises(ValueError, match="rate_std"):
        ObservationNoise(_env(), rate_std=float("nan"))
    with pytest.raises(ValueError, match="steps"):
        ActionDelay(_env(), steps=-1)
    with pytest.raises(ValueError, match="bias"):
        ActuatorBias(_env(), bias=1.5)
    with pytest.raises(ValueError, match="bias"):
        ActuatorBias(_env(), bias=(0.1, 0.2))
    with pytest.raises(ValueError, match="impulse"):
        DisturbanceTorque(_env(), impulse=(5.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="impulse_steps"):
        DisturbanceTorque(_env(), impulse_steps=(0,))
    with pytest.raises(ValueError, match="unknown parameter"):
        ParameterMismatch(_env(), stiffness=3.0)
    with pytest.raises(ValueError, match="randomizes"):
        ParameterMismatch(gym.make("TwinSat-v0", scenario="nominal-dr"), C=8e3)
    with pytest.raises(ValueError, match="TwinSat"):
        ObservationNoise(gym.make("Pendulum-v1"), angle_std=0.1)
