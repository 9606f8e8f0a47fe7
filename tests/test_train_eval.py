"""Training, evaluation and compare end to end (small and fast), and the shipped models."""

from __future__ import annotations

import csv
import glob
import json
import os

import numpy as np
import pytest

import agents
from agents.compare import MODELS_DIR, shipped_models
from twinsat_gym.cli import main

pytestmark = pytest.mark.usefixtures("one_numba_thread")


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory, tiny_ppo_yaml):
    """A tiny PPO training (with a short LQR pretraining) through `twinsat train`."""
    d = tmp_path_factory.mktemp("train")
    cfg = d / "smoke.yaml"
    cfg.write_text(tiny_ppo_yaml)
    out = d / "run"
    assert main(["train", "--config", str(cfg), "--seed", "3", "--out", str(out), "--no-progress",
                 "--ship-as", str(d / "shipped" / "small-offset-offset")]) == 0
    return d, out


def test_train_writes_run_folder(smoke_run):
    d, out = smoke_run
    for f in ("model.zip", "best_model.zip", "config.yaml", "run.json", "evaluations.csv", "progress.csv"):
        assert (out / f).is_file(), f
    assert glob.glob(str(out / "events.out.tfevents*"))
    rec = json.loads((out / "run.json").read_text())
    assert rec["seed"] == 3 and rec["timesteps"] >= 512 and rec["wall_time_s"] > 0
    assert rec["command"] and rec["equivalent_command"].startswith("twinsat train --config")
    assert rec["versions"]["stable-baselines3"]
    assert rec["pretrain"]["samples"] > 0
    rows = (out / "evaluations.csv").read_text().strip().splitlines()
    assert rows[0].startswith("timesteps,survival") and len(rows) >= 3
    assert (d / "shipped" / "small-offset-offset.zip").is_file()
    assert json.loads((d / "shipped" / "small-offset-offset.json").read_text())["env_kwargs"]["action_mode"] == "offset"


def test_trained_model_loads_and_predicts(smoke_run):
    from twinsat_gym.envs.twinsat_env import TwinSatEnv

    _, out = smoke_run
    env = TwinSatEnv(scenario="small-offset", action_mode="offset")
    pol = agents.make("ppo", env, path=str(out / "model.zip"))
    obs, _ = env.reset(seed=0)
    a, _ = pol.predict(obs)
    ab, _ = pol.predict(np.stack([obs, obs]))
    assert a.shape == (4,) and ab.shape == (2, 4)
    np.testing.assert_allclose(ab[0], a, atol=1e-6)
    assert np.max(np.abs(a)) > 0  # a trained (pretrained) policy reacts to the initial rates
    with pytest.raises(ValueError, match="action_mode"):
        agents.make("ppo", TwinSatEnv(scenario="small-offset", action_mode="length"), path=str(out / "model.zip"))
    with pytest.raises(ValueError, match="not a file"):
        agents.make("ppo", env, path=str(out / "missing.zip"))


def test_evaluate_writes_outputs(smoke_run, tmp_path):
    _, run = smoke_run
    out = tmp_path / "ev"
    assert main(["evaluate", "--scenario", "small-offset", "--agents", f"passive,lqr,ppo:{run / 'model.zip'}",
                 "--episodes", "3", "--seed", "7", "--max-orbits", "1", "--out", str(out), "--no-progress"]) == 0
    for f in ("table.md", "summary.csv", "episodes.csv", "results.json", "response.png", "metrics.png"):
        assert (out / f).is_file() and (out / f).stat().st_size > 100, f
    js = json.loads((out / "results.json").read_text())
    assert js["provenance"]["command"]
    assert js["provenance"]["equivalent_command"].startswith("twinsat evaluate --agents")
    assert js["provenance"]["env_kwargs"]["action_mode"] == "offset"  # taken from the PPO model
    s = js["agents"]
    assert s["passive"]["summary"]["survived"]["mean"] == 0.0
    assert s["lqr"]["summary"]["survived"]["mean"] == 1.0
    assert "| lqr |" in (out / "table.md").read_text()
    with open(out / "episodes.csv", newline="") as fh:  # a plain CSV, its provenance beside it
        rows = list(csv.DictReader(fh))
    assert len(rows) == 3 * 3 and rows[0]["seed"] == "7" and rows[0]["agent"] == "passive"
    side = json.loads((out / "episodes.provenance.json").read_text())
    assert side["columns"] == list(rows[0]) and side["provenance"]["env_kwargs"]["action_mode"] == "offset"
    summary = np.genfromtxt(out / "summary.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    assert set(summary["agent"]) >= {"passive", "lqr"} and summary.dtype.names[:3] == ("agent", "metric", "mean")


def test_evaluate_rejects_bad_agents(tmp_path, capsys):
    # the CLI turns the ValueError into one line on stderr and exit status 2
    assert main(["evaluate", "--agents", "passive,magic", "--episodes", "2", "--out", str(tmp_path)]) == 2
    assert "'magic' is not one of" in capsys.readouterr().err
    assert main(["evaluate", "--agents", "ppo:/nonexistent.zip", "--episodes", "2", "--out", str(tmp_path)]) == 2
    assert "not a file" in capsys.readouterr().err
    from agents.evaluate import parse_agents

    with pytest.raises(ValueError, match="at least one"):
        parse_agents(" , ")


def test_compare_quick_writes_report(tmp_path):
    out = tmp_path / "cmp"
    assert main(["compare", "--quick", "--out", str(out), "--no-progress"]) == 0
    assert (out / "summary.md").is_file() and (out / "overview.png").is_file() and (out / "summary.json").is_file()
    js = json.loads((out / "summary.json").read_text())
    assert set(js["results"]) >= {"nominal-length", "short-tether-length", "small-offset-offset",
                                  "stiff-short-tether-length"}
    for case in js["results"]:
        assert (out / case / "response.png").is_file()
        best = "hold" if case.startswith("stiff-") else "lqr"  # at real stiffness PD and LQR cannot be designed
        assert js["results"][case][best]["survived"]["mean"] == 1.0
    assert set(js["results"]["stiff-short-tether-length"]) == {"passive", "hold", "gated", "ppo"}
    for case in ("short-tether-length", "stiff-short-tether-length"):
        assert js["results"][case]["passive"]["survived"]["mean"] == 0.0
    assert "compare" in (out / "summary.md").read_text()


SHIPPED = list(shipped_models(MODELS_DIR))


def test_the_shipped_models_cover_the_compare_cases():
    assert {(s, m) for s, m, _, _ in SHIPPED} >= {("nominal", "length"), ("short-tether", "length"),
                                                  ("small-offset", "offset"), ("stiff-short-tether", "length")}
    for _, _, path, meta in SHIPPED:  # trained from scratch, and named so
        assert os.path.basename(path).startswith("ppo-scratch-") and meta["training"].startswith("from scratch")
        assert not meta.get("pretrain") and meta["algo"] == "ppo" and f"seed{meta['seed']}" in meta["candidates"]


@pytest.mark.parametrize("scenario,mode,path", [(s, m, p) for s, m, p, _ in SHIPPED])
def test_shipped_models_load_and_beat_passive(scenario, mode, path):
    from agents.rollout import run_episodes
    from twinsat_gym.envs.vector_env import TwinSatVectorEnv

    meta = json.loads(open(path[:-4] + ".json").read())
    for k in ("command", "seed", "wall_time_s", "versions", "hyperparameters"):
        assert k in meta, k
    assert os.path.getsize(path) < 1_000_000
    venv = TwinSatVectorEnv(6, **meta["env_kwargs"])
    ppo = run_episodes(agents.make("ppo", venv, path=path), venv, seed=500)
    passive = run_episodes(agents.make("passive", venv), venv, seed=500)
    if passive.terminated.mean() > 0.5:  # an unstable scenario: PPO must keep the system up
        assert not ppo.terminated.any()
    else:  # stable: PPO must at least not break anything and lower the peak pitch
        assert not ppo.terminated.any()
        peak = lambda ep: np.abs(ep.state[..., :2]).max(axis=(0, 2))  # noqa: E731
        assert np.mean(peak(ppo)) < np.mean(peak(passive))


@pytest.mark.parametrize("mode", ["length", "offset", "length+offset"])
def test_ppo_predict_on_each_action_mode(mode):
    from stable_baselines3 import PPO

    from twinsat_gym.envs.sb3 import TwinSatSB3VecEnv
    from twinsat_gym.envs.vector_env import TwinSatVectorEnv

    model = PPO("MlpPolicy", TwinSatSB3VecEnv(2, scenario="nominal", action_mode=mode), seed=0, device="cpu",
                policy_kwargs={"net_arch": [8]})
    venv = TwinSatVectorEnv(3, scenario="nominal", action_mode=mode)
    pol = agents.make("ppo", venv, model=model)
    obs, _ = venv.reset(seed=0)
    a, _ = pol.predict(obs)
    m = 8 if mode == "length+offset" else 4
    assert a.shape == (3, m) and a.dtype == np.float32 and np.all(np.abs(a) <= 1)
    np.testing.assert_allclose(pol.predict(obs[1])[0], a[1], atol=1e-6)
    a_stoch, _ = pol.predict(obs, deterministic=False)
    assert not np.allclose(a_stoch, a)  # sampling is passed through to SB3


def test_training_is_reproducible(tmp_path):
    import zipfile

    from agents.config import validate_config
    from agents.train import train

    cfg = validate_config({"TwinSat-v0": {"env_kwargs": {"scenario": "nominal", "max_orbits": 0.2}, "n_envs": 2,
                                          "n_timesteps": 128, "eval_freq": 128, "eval_episodes": 2, "n_steps": 32,
                                          "batch_size": 32, "n_epochs": 1, "policy_kwargs": {"net_arch": [8]}}})
    blobs = []
    for k in range(2):
        train(cfg, seed=11, run_dir=str(tmp_path / f"r{k}"), progress=False)
        blobs.append(zipfile.ZipFile(tmp_path / f"r{k}" / "model.zip").read("policy.pth"))
    assert blobs[0] == blobs[1]
