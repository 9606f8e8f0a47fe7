"""A built wheel works as well as a clone: configs and shipped models are package data.

The slow test builds the wheel from a copy of the checkout, installs it (``pip install --no-deps
--target``) into a temporary folder, and runs ``twinsat reproduce`` (reads ``configs/paper``) and
``twinsat compare`` (reads the shipped PPO models) from a folder outside the checkout, with only
that folder on ``PYTHONPATH`` in front of the dependencies.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import agents
from twinsat_gym import resources

ROOT = Path(__file__).resolve().parents[1]
#: what the wheel needs of the checkout (the rest -- tests, docs, CI, caches -- is left out of the copy)
_IGNORE = shutil.ignore_patterns(".git", ".ci", "build", "dist", "*.egg-info", "__pycache__", "*.pyc", "*.nbi",
                                 "*.nbc", ".ruff_cache", ".pytest_cache", ".hypothesis", "tests", "docs")


def test_resources_are_found_in_the_checkout():
    assert resources.config_dir() == ROOT / "configs"
    assert (resources.config_dir("paper") / "fig2.yaml").is_file()
    assert resources.config_file("rl-zoo", "ppo.yml").is_file()
    assert sorted(p.name for p in agents.models_dir().glob("*.zip"))  # the shipped PPO models
    with pytest.raises(ValueError, match="kind='papers'"):
        resources.config_dir("papers")
    with pytest.raises(ValueError, match="fig9.yaml does not exist"):
        resources.config_file("paper", "fig9.yaml")


def _run(cmd, **kw):
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600, **kw)
    assert out.returncode == 0, f"{cmd}\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"
    return out


@pytest.mark.slow
def test_wheel_installs_and_runs_outside_the_checkout(tmp_path):
    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=_IGNORE)
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--quiet", "-w",
          str(tmp_path / "dist"), str(src)])
    (wheel,) = (tmp_path / "dist").glob("twinsat_gym-*.whl")
    site = tmp_path / "site"
    _run([sys.executable, "-m", "pip", "install", "--no-deps", "--quiet", "--target", str(site), str(wheel)])

    # every tracked file of the packages and configs is in the installed tree
    for top, dest in (("twinsat_gym", "twinsat_gym"), ("agents", "agents"), ("configs", "twinsat_gym/configs")):
        for f in (src / top).rglob("*"):
            if f.is_file() and f.suffix in (".py", ".yaml", ".yml", ".zip", ".json", ".pkl", ".md"):
                assert (site / dest / f.relative_to(src / top)).is_file(), f"{top}/{f.relative_to(src / top)}"

    # the wheel's metadata holds the entry points through which agents registers its commands, sweep
    # task, warmup group and benchmark section with twinsat_gym
    (dist_info,) = site.glob("twinsat_gym-*.dist-info")
    eps = (dist_info / "entry_points.txt").read_text()
    for line in ("[twinsat_gym.commands]", "compare = agents.plugin:COMPARE", "[twinsat_gym.sweep_tasks]",
                 "evaluate = agents.sweep_tasks:evaluate_task", "[twinsat_gym.warmup_groups]",
                 "[twinsat_gym.benchmark_sections]", "twinsat = twinsat_gym.cli:main"):
        assert line in eps, (line, eps)

    run_dir = tmp_path / "elsewhere"
    run_dir.mkdir()
    env = dict(os.environ, PYTHONPATH=str(site), NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"))
    where = _run([sys.executable, "-c", "import agents, twinsat_gym, twinsat_gym.resources as r; "
                  "print(twinsat_gym.__file__); print(agents.__file__); print(r.config_dir()); "
                  "print(agents.models_dir())"],
                 cwd=run_dir, env=env).stdout.split()
    assert all(Path(p).resolve().is_relative_to(site.resolve()) for p in where), where
    twinsat = [sys.executable, "-c", "import sys; from twinsat_gym.cli import main; sys.exit(main())"]

    # the paper's configs: Table 1 from configs/paper/table1.yaml (the quickest step that reads one)
    _run([*twinsat, "reproduce", "--quick", "--only", "table1", "--out", "repro", "--no-progress"], cwd=run_dir,
         env=env)
    side = json.loads((run_dir / "repro" / "table1.provenance.json").read_text())
    assert Path(side["provenance"]["config_file"]).resolve().is_relative_to(site.resolve())
    assert side["provenance"]["git_commit"] is None  # an installed wheel is not a git checkout

    # the shipped PPO models: compare finds and uses every one of them
    out = _run([*twinsat, "compare", "--episodes", "2", "--out", "cmp", "--no-progress"], cwd=run_dir, env=env)
    cases = json.loads((run_dir / "cmp" / "summary.json").read_text())["provenance"]["cases"]
    assert len(cases) == 4 and all(c["ppo_model"] for c in cases.values()), cases
    for c in cases.values():
        assert Path(c["ppo_model"]).resolve().is_relative_to((site / "agents" / "models").resolve())
    assert "no shipped PPO model" not in out.stdout
    results = json.loads((run_dir / "cmp" / "summary.json").read_text())["results"]
    assert all("ppo" in agents_ for agents_ in results.values())


def test_a_shipped_config_is_found_by_name_from_any_folder(tmp_path, monkeypatch):
    from agents.config import load_config
    from twinsat_gym.sweep import load_config as load_sweep

    monkeypatch.chdir(tmp_path)  # no configs/ here
    assert resources.resolve_config("configs/ppo/nominal.yaml", "ppo") == resources.config_dir("ppo") / "nominal.yaml"
    assert load_config("configs/ppo/nominal.yaml")["env_kwargs"]["scenario"] == "nominal"
    assert load_sweep("tiny").name
    with pytest.raises(ValueError, match="missing.yaml"):
        load_config("configs/ppo/missing.yaml")
