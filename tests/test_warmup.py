"""``twinsat warmup``: after it, a fresh process's first environment calls compile nothing."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from twinsat_gym.commands import warmup

#: a user's first calls, written independently of the warmup's own groups: what ``gym.make``,
#: ``reset``, a random ``step`` and the vector env compile, recorded in a fresh interpreter
FIRST_STEP = r"""
import json, sys
import numpy as np
from numba.core.event import install_recorder
with install_recorder("numba:compile") as rec:
    import gymnasium as gym
    import twinsat_gym
    env = gym.make("TwinSat-v0")
    env.reset(seed=3)
    env.action_space.seed(3)
    env.step(env.action_space.sample())
    venv = gym.make_vec("TwinSat-v0", num_envs=3, vectorization_mode="vector_entry_point")
    venv.reset(seed=1)
    venv.step(venv.action_space.sample())
names = sorted({ev.data["dispatcher"].py_func.__module__ + "." + ev.data["dispatcher"].py_func.__qualname__
                for _, ev in rec.buffer if ev.is_start})
print(json.dumps([n for n in names if n.startswith("twinsat_gym")]))
"""


def test_unknown_group_is_named():
    with pytest.raises(ValueError, match=r"--groups='env,envs': \['envs'\], choose from env, simulate"):
        warmup.parse_groups("env,envs")
    with pytest.raises(ValueError, match="--groups=' , ': empty"):
        warmup.parse_groups(" , ")
    assert warmup.parse_groups("all") == list(warmup.GROUPS)
    with pytest.raises(ValueError, match="workers=0"):
        warmup.warmup(["env"], workers=0)


def test_after_the_env_group_a_fresh_process_compiles_nothing_for_its_first_step(tmp_path):
    """From an empty cache (``NUMBA_CACHE_DIR``, so that what other tests compiled cannot hide a
    kernel the group misses): the warmup compiles, then a user's first calls compile nothing."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")}
    run = subprocess.run([sys.executable, "-m", "twinsat_gym.cli", "warmup", "--groups", "env", "--workers", "1",
                          "--no-progress"], capture_output=True, text=True, timeout=900, env=env)
    assert run.returncode == 0, run.stderr
    assert "| env |" in run.stdout and "check pass: a fresh process compiled nothing." in run.stdout, run.stdout
    probe = subprocess.run([sys.executable, "-c", FIRST_STEP], capture_output=True, text=True, timeout=900, env=env)
    assert probe.returncode == 0, probe.stderr
    assert json.loads(probe.stdout.strip().splitlines()[-1]) == []


def test_run_group_reports_the_package_functions_it_compiled(monkeypatch):
    """run_group records what numba compiled (not what it loaded from the disk cache), and only the
    package's own functions: an uncached function of a package module is reported, another not."""
    import numba

    def twice(x):
        return 2 * x

    def thrice(x):
        return 3 * x

    twice.__module__ = "twinsat_gym.uncached_probe"
    thrice.__module__ = "someone_else"
    ours, theirs = numba.njit(cache=False)(twice), numba.njit(cache=False)(thrice)

    def group():
        assert ours(2) + theirs(2) == 10

    monkeypatch.setitem(warmup.GROUPS, "probe", (group, "test"))
    name, seconds, compiled = warmup.run_group("probe")
    assert name == "probe" and seconds >= 0.0
    assert [c.rsplit(".", 1)[-1] for c in compiled] == ["twice"]
    assert compiled[0].startswith("twinsat_gym.uncached_probe.")
    assert warmup.run_group("probe")[2] == []  # compiled once per process
