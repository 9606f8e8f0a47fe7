"""Section 10 of ``twinsat benchmark``: the three-axis environment ``TwinSat3D-v0`` against
``TwinSat-v0``, single env and batched, timed interleaved in the same process (µs per env step
and the ratio of the two)."""

from __future__ import annotations

import time

import numpy as np

from twinsat_gym.plugins import BenchmarkSection

from .harness import Bench, alternate_rates, env_available, not_available

#: the batch size of the batched rows
BATCH = 256


def _single_rate(env, actions) -> float:
    """Steps/s of a single env over the rows of ``actions``, resetting on episode end."""
    env.reset(seed=0)
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return len(actions) / (time.perf_counter() - t0)


def _batched_rate(venv, actions) -> float:
    """Env-steps/s of a vector env over the rows of ``actions`` (autoreset)."""
    venv.reset(seed=0)
    t0 = time.perf_counter()
    for a in actions:
        venv.step(a)
    return len(actions) * venv.num_envs / (time.perf_counter() - t0)


def spatial_env_speed(b: Bench) -> None:
    """Section 10: µs per step of ``TwinSat3D-v0`` and ``TwinSat-v0``, single and batched (N = 256).

    Both with their default arguments (length mode, 100 steps per orbit, RK4 substeps from the
    fastest linear mode), random actions in [-1, 1], all of numba's threads for the batches.

    Parameters
    ----------
    b : Bench
        The run; the section adds its rows to it.
    """
    why = env_available()
    if why:
        not_available(b, 10, "TwinSat3D-v0 us/step", "us", "TwinSat3D-v0 / TwinSat-v0", "x", "", why)
        return
    from twinsat_gym.envs.twinsat3d_env import TwinSat3DEnv
    from twinsat_gym.envs.twinsat_env import TwinSatEnv
    from twinsat_gym.envs.vector3d_env import TwinSat3DVectorEnv
    from twinsat_gym.envs.vector_env import TwinSatVectorEnv

    rng = np.random.default_rng(b.seed)
    n_single = 300 if b.quick else 2000
    n_batch = 10 if b.quick else 40
    a_single = rng.uniform(-1, 1, (n_single, 4))
    a_batch = rng.uniform(-1, 1, (n_batch, BATCH, 4))
    e2, e3 = TwinSatEnv(), TwinSat3DEnv()
    v2, v3 = TwinSatVectorEnv(BATCH), TwinSat3DVectorEnv(BATCH)
    med = alternate_rates({"2d": lambda: _single_rate(e2, a_single), "3d": lambda: _single_rate(e3, a_single),
                           "2d_batch": lambda: _batched_rate(v2, a_batch),
                           "3d_batch": lambda: _batched_rate(v3, a_batch)}, max(1, b.repeats))
    note = (f"default kwargs, random actions; RK4 substeps/step: TwinSat-v0 {e2.nsub}, TwinSat3D-v0 {e3.nsub}; "
            f"median of {max(1, b.repeats)}")
    for name, key in (("single env", ""), (f"batched N={BATCH}, per env step", "_batch")):
        t2, t3 = 1e6 / med["2d" + key], 1e6 / med["3d" + key]
        b.add(10, f"TwinSat-v0 {name}", t2, "us", note=note)
        b.add(10, f"TwinSat3D-v0 {name}", t3, "us", baseline=f"TwinSat-v0 {name}", ratio=t2 / t3, note=note)


SECTION = BenchmarkSection(10, "three-axis TwinSat3D-v0 against TwinSat-v0", spatial_env_speed)

__all__ = ["BATCH", "SECTION", "spatial_env_speed"]
