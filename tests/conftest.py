"""Fixtures shared by several test modules, and the test process's own settings.

The test process is an entry point like the ``twinsat`` command, so it makes the same process
settings (:func:`twinsat_gym.cli.configure_process`) before any test runs: ``OMP_WAIT_POLICY=PASSIVE``
(numba's idle OpenMP threads sleep instead of spinning on this shared machine) and the refresh of
stale numba caches after a kernel source changed (numba issue 6845; ``twinsat_gym._kernel_cache``).
"""

from __future__ import annotations

import pytest

from twinsat_gym.cli import configure_process

configure_process()

#: a PPO config small enough for a smoke training of a few seconds (LQR warm start included)
TINY_PPO_YAML = """
TwinSat-v0:
  env_kwargs: {scenario: small-offset, action_mode: offset, max_orbits: 0.5}
  n_envs: 4
  n_timesteps: 512
  eval_freq: 256
  eval_episodes: 4
  pretrain: {expert: lqr, episodes: 4, noisy_passes: 1, epochs: 3}
  n_steps: 64
  batch_size: 128
  n_epochs: 2
  policy_kwargs: {net_arch: [16, 16]}
"""


#: test modules that start a local Ray instance: pytest-xdist runs them on one worker, one after
#: another (two Ray instances at once would contend for the machine's two cores and ports)
RAY_MODULES = ("test_multiseed", "test_reproduce_sweep", "test_sweep")


def pytest_collection_modifyitems(config, items):
    """Parallel runs (pytest-xdist, ``-n``; ``--dist loadgroup`` in pyproject.toml): each test
    module is one group, so its module-scoped fixtures (a quick reproduction, a training run) are
    computed once, on one worker; the modules that use Ray share one group."""
    for item in items:
        mod = item.module.__name__.rsplit(".", 1)[-1]
        item.add_marker(pytest.mark.xdist_group("ray" if mod in RAY_MODULES else mod))


@pytest.fixture(scope="session")
def tiny_ppo_yaml() -> str:
    return TINY_PPO_YAML


@pytest.fixture(scope="module")
def one_numba_thread():
    """The batched env's prange kernels are ~10x slower with 2 threads on a busy 2-core machine."""
    import numba

    from agents.config import limit_threads

    before = numba.get_num_threads()
    limit_threads(1)
    yield
    numba.set_num_threads(before)


@pytest.fixture(scope="module")
def ray_local():
    """A local Ray instance with 2 CPUs for one test module (Ray is in the ``ray`` extra)."""
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}})
    yield ray
    ray.shutdown()
