"""The RL benchmark (agents.rl_benchmark) and the rl-zoo hyperparameter files (agents.zoo)."""

from __future__ import annotations

import argparse
import json
import os

import numpy as np
import pytest

from agents import rl_benchmark as rb
from agents.zoo import ALGOS, load_zoo_hyperparams, make_model


# --------------------------------------------------------------------------- hyperparameter files
@pytest.mark.parametrize("algo", ALGOS)
def test_shipped_zoo_files_load_and_build(algo):
    hp = load_zoo_hyperparams(algo)
    assert hp["n_envs"] >= 1 and hp["n_timesteps"] >= 1 and hp["normalize"] == {"norm_obs": True,
                                                                                  "norm_reward": False}
    model, env = make_model(algo, hp, {"scenario": "short-tether"}, seed=0)
    assert env.num_envs == hp["n_envs"] and type(model).__name__ == algo.upper()


def test_zoo_file_errors_name_the_key_and_file(tmp_path):
    p = tmp_path / "ppo.yml"
    p.write_text("TwinSat-v0:\n  n_envs: 4\n  n_timesteps: 1000\n  learning_rat: 0.001\n")
    with pytest.raises(ValueError, match=r"ppo\.yml.*learning_rat"):
        load_zoo_hyperparams("ppo", p)
    p.write_text("TwinSat-v0:\n  n_envs: 4\n  n_timesteps: 1000\n  policy_kwargs: 'dict(net_arch=[8])'\n")
    with pytest.raises(ValueError, match="policy_kwargs.*not evaluated"):
        load_zoo_hyperparams("ppo", p)
    p.write_text("Pendulum-v1:\n  n_envs: 4\n")
    with pytest.raises(ValueError, match="TwinSat-v0"):
        load_zoo_hyperparams("ppo", p)
    p.write_text("TwinSat-v0:\n  n_envs: 0\n  n_timesteps: 1000\n")
    with pytest.raises(ValueError, match="n_envs=0"):
        load_zoo_hyperparams("ppo", p)
    with pytest.raises(ValueError, match="algo='a2c'"):
        load_zoo_hyperparams("a2c")


# --------------------------------------------------------------------------- design and scores
def test_design_is_seed_major_and_skips_algorithms_without_a_budget():
    d = rb.Design(("ppo", "sac"), ("short-tether", "short-tether-dr"), (0, 1))
    runs = d.runs()
    assert [r[2] for r in runs] == [0, 0, 0, 1, 1, 1]  # seed-major
    assert ("sac", "short-tether-dr", 0, 200_000, 20_000) not in runs  # SAC is not run on the randomized cases
    assert ("ppo", "short-tether-dr", 1, 2_000_000, 200_000) in runs
    q = rb.Design(("sac",), ("short-tether-dr",), (0,), budget={"sac": 100}, eval_every={"sac": 1000})
    assert q.runs() == [("sac", "short-tether-dr", 0, 100, 100)]  # eval interval capped at the budget


def test_normalized_score_maps_passive_to_0_and_lqr_to_1():
    base = {"passive": {"return": 60.0}, "lqr": {"return": 500.0}}
    assert rb.normalized_score(60.0, base) == 0.0
    assert rb.normalized_score(500.0, base) == 1.0
    assert rb.normalized_score(610.0, base) == pytest.approx(1.25)
    with pytest.raises(ValueError, match="not above"):
        rb.normalized_score(1.0, {"passive": {"return": 5.0}, "lqr": {"return": 5.0}})


def test_baselines_on_an_unstable_case():
    b = rb.baselines(rb.CASES["small-offset"].env_kwargs, episodes=4)
    assert b["passive"]["survival"] == 0.0 and b["lqr"]["survival"] == 1.0
    assert b["lqr"]["return"] > 400 > 100 > b["passive"]["return"]
    assert b["lqr"]["peak_pitch_deg"] < 2.0 < 45.0 < b["passive"]["peak_pitch_deg"]


@pytest.mark.parametrize("case", rb.CIRCULAR_CASES)
def test_every_circular_case_has_a_stabilizing_lqr_baseline(case):
    # the normalized score's 1 is this design; on one machine's LAPACK (AMD EPYC) scipy's QZ
    # reordering fails for lt0-1.9, which the checked DARE solver (agents.lqr.solve_dare) absorbs
    from agents.base import ControlSpec
    from agents.lqr import design_lqr
    from twinsat_gym.envs import TwinSatEnv

    d = design_lqr(ControlSpec.from_env(TwinSatEnv(**rb.CASES[case].env_kwargs)))
    assert d.discrete and d.radius < 0.9999


def test_baselines_on_the_eccentric_orbit():
    """The recorder keeps the actuator entries apart from the orbit phase that ends an elliptic
    observation (it used to take both and fail); passive tumbles, the periodic LQR holds."""
    b = rb.baselines(rb.CASES["eccentric"].env_kwargs, episodes=3)
    assert b["passive"]["survival"] == 0.0 and b["lqr"]["survival"] == 1.0
    assert b["lqr"]["peak_pitch_deg"] < 5.0 < 45.0 < b["passive"]["peak_pitch_deg"]


def test_the_eccentric_orbit_is_its_own_design():
    """Adding it to the circular study would renumber that study's tasks (seed-major), so that its
    stores could no longer be resumed."""
    assert "eccentric" not in rb.FULL.cases and len(rb.FULL.runs()) == 150
    assert rb.ELLIPTIC.cases == ("eccentric",) and len(rb.ELLIPTIC.runs()) == 20
    parser = argparse.ArgumentParser()
    rb.add_arguments(parser)
    design, (algos, cases, seeds) = rb.design_from_args(parser.parse_args(["--design", "elliptic", "--algos", "ppo"]))
    assert design.cases == ("eccentric",) and algos == ("ppo",) and cases == ("eccentric",)
    with pytest.raises(ValueError, match="--cases"):
        rb.design_from_args(parser.parse_args(["--design", "elliptic", "--cases", "short-tether"]))


def _fake_run(algo, case, seed, score_like, base):
    ret = base["passive"]["return"] + score_like * (base["lqr"]["return"] - base["passive"]["return"])
    return {"algo": algo, "case": case, "seed": seed, "budget": 100, "timesteps": 100, "wall_time_s": 1.0,
            "curve": {"steps": [50, 100], "survival": [0.5, 1.0], "return": [ret / 2, ret],
                      "peak_pitch_deg": [5.0, 1.0], "wall_s": [0.5, 1.0]},
            "final": {"survival": 1.0 if score_like > 0.5 else 0.0, "return": ret, "peak_pitch_deg": 1.0},
            "steps_to_target": 100 if score_like > 0.5 else None}


def test_report_aggregates_with_rliable(tmp_path):
    base = {"passive": {"return": 50.0, "survival": 0.0, "peak_pitch_deg": 47.0},
            "lqr": {"return": 500.0, "survival": 1.0, "peak_pitch_deg": 0.4}}
    bases = {"short-tether": base, "small-offset": base}
    rng = np.random.default_rng(0)
    res = [_fake_run("ppo", c, s, 0.9 + 0.05 * rng.standard_normal(), base) for c in bases for s in range(6)]
    res += [_fake_run("sac", c, s, 0.2 + 0.05 * rng.standard_normal(), base) for c in bases for s in range(6)]
    prov = {"command": "test", "git_commit": None, "created_utc": "now", "machine": "m"}
    rep = rb.build_report(res, [("ppo/soft-tether/seed3", "Traceback...\nValueError: boom")], bases, prov, reps=500,
                          poi_reps=100)
    agg = rep["rliable"]["aggregates"]
    assert agg["ppo"]["iqm"] == pytest.approx(0.9, abs=0.05) and agg["sac"]["iqm"] == pytest.approx(0.2, abs=0.05)
    lo, hi = agg["ppo"]["iqm_ci"]
    assert lo < agg["ppo"]["iqm"] < hi
    assert agg["ppo"]["optimality_gap"] == pytest.approx(0.1, abs=0.05)
    assert agg["ppo"]["p_over_lqr"] < 0.5 and agg["ppo"]["p_over_lqr_ci"][0] <= agg["ppo"]["p_over_lqr"]
    poi = rep["rliable"]["probability_of_improvement"]
    assert poi["ppo>sac"]["p"] == 1.0 and poi["sac>ppo"]["p"] == 0.0 and poi["ppo>sac"]["seeds"] == list(range(6))
    # an algorithm with one seed on fewer cases still gets its point values, and no pair with the others
    one = res[:6] + [_fake_run("sac", "short-tether", 0, 0.5, base)]
    rep1 = rb.build_report(one, [], bases, prov, reps=200, poi_reps=50)
    assert rep1["rliable"]["aggregates"]["sac"]["iqm_ci"] is None and rep1["rliable"]["aggregates"]["sac"]["iqm"] == 0.5
    assert rep1["rliable"]["probability_of_improvement"] == {}
    assert "one seed: no interval" in rb.rliable_markdown(rep1)
    row = next(r for r in rep["rows"] if r["algo"] == "ppo" and r["case"] == "short-tether")
    assert row["reached_target"] == 6 and row["median_steps_to_target"] == 100
    paths = rb.write_report(rep, str(tmp_path))
    assert all(os.path.isfile(p) for p in paths)
    md = (tmp_path / "summary.md").read_text()
    assert "IQM" in md and "boom" in md and "| ppo | short-tether |" in md
    first = (tmp_path / "summary.csv").read_text().splitlines()[0]
    assert first.startswith("algo,case")  # plain CSV, no comment lines
    assert json.loads((tmp_path / "rl_benchmark.json").read_text())["rows"][0]["algo"] == "ppo"


def test_report_intervals_are_reproducible_and_leave_the_global_generator_alone():
    """rliable resamples from numpy's global generator whatever random_state it is given: the same
    runs gave intervals that differed in the last digit from one report to the next. The report
    seeds it (and restores it), so two reports agree bit for bit, in any order and any global state."""
    base = {"passive": {"return": 50.0, "survival": 0.0, "peak_pitch_deg": 47.0},
            "lqr": {"return": 500.0, "survival": 1.0, "peak_pitch_deg": 0.4}}
    bases = {"short-tether": base, "small-offset": base}
    rng = np.random.default_rng(1)
    res = [_fake_run(a, c, s, m + 0.05 * rng.standard_normal(), base)
           for a, m in (("ppo", 0.9), ("sac", 0.8)) for c in bases for s in range(5)]
    prov = {"command": "test", "git_commit": None, "created_utc": "now", "machine": "m"}
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    a = rb.build_report(res, [], bases, prov, reps=300, poi_reps=60)["rliable"]
    assert np.array_equal(np.random.get_state()[1], before)
    np.random.seed(7)
    np.random.uniform(size=11)
    b = rb.build_report(res, [], bases, prov, reps=300, poi_reps=60)["rliable"]
    assert a == b

# --------------------------------------------------------------------------- runs through the sweep engine
def test_train_eval_task_writes_a_run_folder(tmp_path):
    out = rb.train_eval_task("ppo", "small-offset", 0, budget=8192, eval_every=4096, eval_episodes=2,
                             run_dir=str(tmp_path / "r"))
    assert out["curve"]["steps"][0] == 0 and out["curve"]["steps"][-1] == out["timesteps"] >= 8192
    assert len(out["curve"]["survival"]) == len(out["curve"]["steps"]) == 3
    for f in ("model.zip", "vecnormalize.pkl", "run.json"):
        assert (tmp_path / "r" / f).is_file()
    # the shipped-model loader reads the run back (algo from run.json)
    from agents import make
    from twinsat_gym.envs.vector_env import TwinSatVectorEnv

    pol = make("ppo", TwinSatVectorEnv(2, scenario="small-offset", action_mode="offset"),
               path=str(tmp_path / "r" / "model.zip"))
    assert pol.obs_rms is not None
    with pytest.raises(ValueError, match="budget=0"):
        rb.train_eval_task("ppo", "small-offset", 0, budget=0, eval_every=1, eval_episodes=1, run_dir=str(tmp_path))
    with pytest.raises(ValueError, match="case='nope'"):
        rb.train_eval_task("ppo", "nope", 0, budget=1, eval_every=1, eval_episodes=1, run_dir=str(tmp_path))


@pytest.mark.slow
def test_crashed_run_is_recorded_and_resume_reruns_only_what_is_missing(tmp_path):
    from twinsat_gym.sweep import Execution, run_tasks

    ok = {"algo": "ppo", "case": "small-offset", "seed": 0, "budget": 512, "eval_every": 512, "eval_episodes": 1,
          "run_dir": str(tmp_path / "a")}
    bad = dict(ok, seed=1, budget=-5, run_dir=str(tmp_path / "b"))
    store = rb.store_path(str(tmp_path), "ppo")
    o1 = run_tasks(rb.TASK_PATH, [ok, bad], out_store=store,
                   execution=Execution(workers=1, chunk_size=1, progress=False))
    assert o1.n_computed == 2 and o1.n_errors_run == 1
    res, failed = rb.stored_results(str(tmp_path))
    assert len(res) == 1 and len(failed) == 1 and "budget=-5" in failed[0][1]
    o2 = run_tasks(rb.TASK_PATH, [ok, bad], out_store=store,
                   execution=Execution(workers=1, chunk_size=1, progress=False, resume=True))
    assert o2.n_computed == 0 and o2.n_skipped == 2  # failed ones wait for --retry-errors
    o3 = run_tasks(rb.TASK_PATH, [ok, bad], out_store=store,
                   execution=Execution(workers=1, chunk_size=1, progress=False, resume=True, retry_errors=True))
    assert o3.n_computed == 1 and o3.n_skipped == 1  # only the failed run is tried again
    with pytest.raises(ValueError, match="configuration changed"):  # a changed design needs its own store
        run_tasks(rb.TASK_PATH, [ok, dict(bad, budget=512)], out_store=store,
                  execution=Execution(workers=1, progress=False, resume=True))


@pytest.mark.slow
def test_rl_benchmark_command_quick(tmp_path, capsys):
    from twinsat_gym.cli import main

    args = ["rl-benchmark", "--quick", "--algos", "ppo", "--cases", "small-offset", "--eval-episodes", "2",
            "--workers", "1", "--no-progress", "--out", str(tmp_path)]
    assert main(args + ["--seeds", "0"]) == 0
    assert main(args + ["--seeds", "0-1"]) == 2  # the store holds a run: continuing needs --resume
    assert main(args + ["--seeds", "0-1", "--resume"]) == 0  # the second part of the same design
    text = capsys.readouterr().out
    assert "| ppo | small-offset |" in text and "IQM" in text
    for f in ("summary.md", "summary.csv", "curves.csv", "rl_benchmark.json", "learning_curves.png",
              "baselines.json", "results-ppo.sqlite"):
        assert (tmp_path / f).is_file()
    assert "1 run(s)" in text and "1 already stored" in text
    assert main(["rl-benchmark", "--algos", "dqn", "--out", str(tmp_path)]) == 2
    assert main(["rl-benchmark", "--seeds", "12", "--out", str(tmp_path)]) == 2
    assert main(["rl-benchmark", "--env-override", "length_range=0.7", "--out", str(tmp_path)]) == 2
    assert "length_range=0.7" in capsys.readouterr().err


def test_env_overrides_are_parsed_validated_and_part_of_the_design():
    over = rb.parse_overrides(["length_range=0.1", "reward_weights={survival: 0.0}"])
    assert over == {"length_range": 0.1, "reward_weights": {"survival": 0.0}}
    d = rb.Design(("ppo",), ("short-tether",), (0,), env_overrides=over)
    assert d.env_kwargs("short-tether") == {"scenario": "short-tether", "action_mode": "length", **over}
    for bad, msg in (("length_range", "KEY=VALUE"), ("scenario=nominal", "belongs to the case"),
                     ("reward_weights={termination: 1}", "unknown key 'termination'")):
        with pytest.raises(ValueError, match=msg):
            rb.parse_overrides([bad])


@pytest.mark.slow
def test_rl_zoo3_trains_and_replays_with_the_shipped_hyperparameters(tmp_path):
    """rl-zoo3 as a client: its own train and enjoy scripts on TwinSat-v0 with configs/rl-zoo/ppo.yml."""
    import subprocess
    import sys

    from agents.zoo import zoo_config_path

    logs = tmp_path / "logs"
    base = [sys.executable, "-m"]
    common = ["--algo", "ppo", "--env", "TwinSat-v0", "--gym-packages", "twinsat_gym", "-f", str(logs)]
    env = dict(os.environ, MPLBACKEND="Agg")
    train = subprocess.run(base + ["rl_zoo3.train", *common, "-conf", str(zoo_config_path("ppo")), "-n", "4096",
                                   "--seed", "0", "--eval-freq", "-1", "--vec-env", "dummy"],
                           capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env)
    assert train.returncode == 0, train.stderr[-2000:]
    run = logs / "ppo" / "TwinSat-v0_1"
    assert (run / "TwinSat-v0.zip").is_file() and (run / "TwinSat-v0" / "vecnormalize.pkl").is_file()
    enjoy = subprocess.run(base + ["rl_zoo3.enjoy", *common, "--exp-id", "1", "--no-render", "-n", "520",
                                   "--deterministic"], capture_output=True, text=True, timeout=600, cwd=tmp_path,
                           env=env)
    assert enjoy.returncode == 0, enjoy.stderr[-2000:]
    assert "Loading running average" in enjoy.stdout and "Episode Length" in enjoy.stdout
