"""The real-stiffness study of the RL benchmark (``twinsat rl-benchmark --design real``): its cases,
budgets and reference agent, and its report (survival, peak pitch, peak tension against the rated
load) on a small fake store, end to end through ``--report-only``."""

from __future__ import annotations

import argparse
import csv
import json

import numpy as np
import pytest

from agents import rl_benchmark as rb


def _nominal(case: str):
    from twinsat_gym.envs.vector_env import TwinSatVectorEnv

    return TwinSatVectorEnv(1, **rb.CASES[case].env_kwargs).nominal_params


# --------------------------------------------------------------------------- the design
def test_the_real_design_lists_its_cases_seeds_budgets_and_reference():
    d = rb.DESIGNS["real"]
    assert d is rb.REAL and d.cases == rb.REAL_CASES == ("stiff-short-tether", "stiff-nominal", "dyneema-pair")
    assert d.algos == ("ppo", "sac") and d.seeds == (0, 1, 2) and d.eval_episodes == 32
    runs = d.runs()
    assert len(runs) == 18 and [r[2] for r in runs] == [0] * 6 + [1] * 6 + [2] * 6  # seed-major
    for case in rb.REAL_CASES:
        c = rb.CASES[case]
        assert c.budget == {"ppo": 300_000, "sac": 100_000} and c.eval_every == {"ppo": 50_000, "sac": 20_000}
        assert c.reference == "hold" and c.env_kwargs["action_mode"] == "length"
        assert ("ppo", case, 2, 300_000, 50_000) in runs and ("sac", case, 0, 100_000, 20_000) in runs
    assert rb.CASES["stiff-short-tether"].reference_kwargs == {}
    assert rb.CASES["stiff-nominal"].reference_kwargs == rb.CASES["dyneema-pair"].reference_kwargs == {
        "max_tilt_rate": 3.0}
    # the paper's cases keep the LQR, and no real case enters the circular or elliptic stores
    assert all(rb.CASES[c].reference == "lqr" for c in rb.CIRCULAR_CASES + ("eccentric",))
    assert not set(rb.REAL_CASES) & set(rb.FULL.cases + rb.ELLIPTIC.cases)
    parser = argparse.ArgumentParser()
    rb.add_arguments(parser)
    design, (algos, cases, seeds) = rb.design_from_args(parser.parse_args(["--design", "real", "--seeds", "1"]))
    assert design == rb.REAL and cases == rb.REAL_CASES and seeds == (1,)
    with pytest.raises(ValueError, match="outside the design's seeds"):
        rb.design_from_args(parser.parse_args(["--design", "real", "--seeds", "3"]))


def test_the_real_design_trains_ppo_with_the_stiff_minibatch():
    """configs/rl-zoo/ppo-real.yml is the benchmark's ppo.yml with the minibatch of
    configs/ppo/stiff-short-tether.yaml; SAC keeps sac.yml."""
    from agents.zoo import load_zoo_hyperparams

    ppo, base = rb.REAL.hyperparams("ppo"), load_zoo_hyperparams("ppo")
    assert ppo["batch_size"] == 256 and base["batch_size"] == 1024
    assert {k: v for k, v in ppo.items() if k not in ("batch_size", "n_timesteps", "env_kwargs")} == {
        k: v for k, v in base.items() if k not in ("batch_size", "n_timesteps", "env_kwargs")}
    assert ppo["n_envs"] == 16 and ppo["n_steps"] == 256 and ppo["n_timesteps"] == 300_000
    assert rb.REAL.hyperparams("sac") == load_zoo_hyperparams("sac") == rb.FULL.hyperparams("sac")


@pytest.mark.parametrize(("case", "stable"), [("stiff-short-tether", False), ("stiff-nominal", True),
                                              ("dyneema-pair", True)])
def test_real_cases_are_stiff_rated_and_as_stable_as_their_kind(case, stable):
    from twinsat_gym.analysis import analyze_stability

    p = _nominal(case)
    assert p.C >= 1e8 and p.rated_tension is not None and p.rated_tension / p.C == pytest.approx(0.0132, rel=1e-3)
    assert analyze_stability(p).stable == stable == (rb.CASES[case].kind == "stable")


@pytest.mark.parametrize("case", rb.REAL_CASES)
def test_no_lqr_at_real_stiffness_but_the_hold_reference_is_designed(case):
    """Why the reference is per case: the discrete LQR raises there, the attitude-hold agent (with the
    case's options) is built; without them it refuses the faster tilt of a stable case's longer tethers."""
    import agents
    from twinsat_gym.envs.vector_env import TwinSatVectorEnv

    env = TwinSatVectorEnv(2, **rb.CASES[case].env_kwargs)
    with pytest.raises(ValueError):
        agents.make("lqr", env)
    c = rb.CASES[case]
    pol = agents.make(c.reference, env, **c.reference_kwargs)
    obs, _ = env.reset(seed=0)
    act, _ = pol.predict(obs)
    assert np.asarray(act).shape == (2, env.action_dim) and np.all(np.abs(act) <= 1.0)
    if c.kind == "stable":
        with pytest.raises(ValueError, match="slew_orbits"):
            agents.make("hold", env)


def test_normalized_score_uses_the_reference_agent():
    base = {"passive": {"return": 80.0}, "gated": {"return": 480.0}, "reference": "gated"}
    assert rb.reference_name(base) == "gated" and rb.reference_name({"passive": {}, "lqr": {}}) == "lqr"
    assert rb.normalized_score(80.0, base) == 0.0 and rb.normalized_score(480.0, base) == 1.0
    with pytest.raises(ValueError, match="reference gated"):
        rb.normalized_score(1.0, {**base, "gated": {"return": 80.0}})


# --------------------------------------------------------------------------- the report on a fake store
RATED = 1.32e6


def _final(survival, ret, pitch, tension, top, breaks=0.0):
    return {"survival": survival, "return": ret, "peak_pitch_deg": pitch, "slack_fraction": 0.99, "effort": 0.5,
            "peak_tension": tension, "max_peak_tension": top, "rated_tension": RATED, "tether_break": breaks}


def _run(algo, case, seed, final):
    return {"algo": algo, "case": case, "seed": seed, "budget": 100, "timesteps": 100, "wall_time_s": 10.0 + seed,
            "curve": {"steps": [0, 100], "survival": [0.0, final["survival"]], "return": [50.0, final["return"]],
                      "peak_pitch_deg": [47.0, final["peak_pitch_deg"]], "peak_tension": [60.0, final["peak_tension"]],
                      "wall_s": [1.0, 10.0]},
            "final": final, "steps_to_target": 100 if final["survival"] >= 0.95 else None}


def _fake_store(out, runs):
    from twinsat_gym.sweep import ResultStore
    from twinsat_gym.sweep.store import TaskResult

    by_algo = {}
    for r in runs:
        by_algo.setdefault(r["algo"], []).append(r)
    for algo, rs in by_algo.items():
        with ResultStore(rb.store_path(out, algo)) as st:
            st.bind_config("fake", {"task": rb.TASK_PATH})
            st.write([TaskResult(idx=i, key=f"k{i}", status="ok", metrics=r, error=None, elapsed=1.0, worker="w",
                                 label=f"{algo}/{r['case']}/seed{r['seed']}") for i, r in enumerate(rs)],
                     version="test", config_hash="fake", run_id=None)


def test_report_gives_tensions_against_the_rated_load():
    base = {"passive": _final(0.0, 80.0, 47.0, 48.0, 75.0), "gated": _final(1.0, 480.0, 0.7, 490.0, 790.0),
            "reference": "gated"}
    runs = [_run("ppo", "stiff-short-tether", s, _final(1.0, 480.0 + 20 * s, 1.0, 600.0, 2000.0 + s)) for s in range(3)]
    runs += [_run("sac", "stiff-short-tether", 0, _final(0.5, 280.0, 20.0, 900.0, 1.5e6, breaks=0.25))]
    prov = {"command": "test", "git_commit": None, "created_utc": "now", "machine": "m",
            "design": {"zoo": {"ppo": "ppo-real.yml"}}}
    rep = rb.build_report(runs, [], {"stiff-short-tether": base}, prov, reps=200, poi_reps=50)
    ppo = next(r for r in rep["rows"] if r["algo"] == "ppo")
    assert ppo["normalized_score"] == pytest.approx(1.05) and ppo["reference"] == "gated"
    assert ppo["final_max_peak_tension"] == 2002.0 and ppo["final_peak_tension"] == 600.0
    assert ppo["rated_tension"] == RATED and ppo["final_tether_break"] == 0.0
    table = rb.tension_table(rep).splitlines()
    assert table[2:] == [
        "| stiff-short-tether | passive | - | 0 % | 47.00 | 48 / 75 | 1.32e+06 | 5.7e-05 | 0 % |",
        "| stiff-short-tether | gated | - | 100 % | 0.70 | 490 / 790 | 1.32e+06 | 6.0e-04 | 0 % |",
        "| stiff-short-tether | PPO | 3 | 100 % | 1.00 | 600 / 2002 | 1.32e+06 | 1.5e-03 | 0 % |",
        "| stiff-short-tether | SAC | 1 | 50 % | 20.00 | 900 / 1.5e+06 | 1.32e+06 | 1.1e+00 | 25 % |"]
    survival = rb.survival_table(rep)
    assert "(passive 47.00, gated 0.70)" in survival and "LQR" not in survival
    md = rb.rliable_markdown(rep)
    assert "1 = gated agent" in md and "P(algorithm > gated)" in md
    # the paper's cases keep their reports: no tension table without recorded tensions, the LQR named
    old = {"passive": {"return": 50.0, "survival": 0.0, "peak_pitch_deg": 47.0},
           "lqr": {"return": 500.0, "survival": 1.0, "peak_pitch_deg": 0.4}}
    r_old = _run("ppo", "short-tether", 0, _final(1.0, 450.0, 1.0, 0.0, 0.0))
    r_old["final"] = {"survival": 1.0, "return": 450.0, "peak_pitch_deg": 1.0}  # as the stores before tensions
    r_old["curve"] = {k: v for k, v in r_old["curve"].items() if k != "peak_tension"}
    rep_old = rb.build_report([r_old], [], {"short-tether": old}, prov, reps=100, poi_reps=20)
    assert rb.tension_table(rep_old) == "" and "LQR 0.40" in rb.survival_table(rep_old)
    assert rep_old["rows"][0]["final_peak_tension"] is None


def test_report_only_on_a_fake_store_scores_passive_and_hold_on_the_same_episodes(tmp_path, capsys):
    """The whole report path of the real design on a tiny fake store: the baselines are computed
    (2 episodes), the tables carry the tensions, summary.csv names the reference."""
    from twinsat_gym.cli import main

    runs = [_run("ppo", "stiff-nominal", s, _final(1.0, 490.0, 0.8, 300.0, 400.0 + s)) for s in (0, 1)]
    _fake_store(str(tmp_path), runs)
    assert main(["rl-benchmark", "--design", "real", "--report-only", "--out", str(tmp_path), "--eval-episodes", "2",
                 "--cases", "stiff-nominal", "--algos", "ppo", "--seeds", "0-1"]) == 0
    base = json.loads((tmp_path / "baselines.json").read_text())["stiff-nominal"]
    assert base["reference"] == "hold" and set(base) == {"passive", "hold", "reference"}
    for name in ("passive", "hold"):
        b = base[name]
        assert b["survival"] == 1.0 and b["rated_tension"] == RATED and b["tether_break"] == 0.0
        assert 0.0 < b["peak_tension"] <= b["max_peak_tension"] < 1e-2 * RATED
    md = (tmp_path / "summary.md").read_text()
    assert "## Tensions (step ends) against the rated load" in md and "| stiff-nominal | hold | - | 100 % |" in md
    assert "configs/rl-zoo/ppo-real.yml" in md
    with open(tmp_path / "summary.csv", newline="") as fh:
        (row,) = list(csv.DictReader(fh))
    assert row["reference"] == "hold" and float(row["final_max_peak_tension"]) == 401.0
    assert (tmp_path / "learning_curves.png").stat().st_size > 1000


def test_one_real_stiffness_run_records_tensions(tmp_path):
    """The real design's task end to end on a tiny budget (one PPO rollout of 16 x 256 steps at
    C = 1e8): the curve and the final evaluation carry the peak tension and the rated load."""
    out = rb.train_eval_task("ppo", "stiff-short-tether", 0, budget=4096, eval_every=4096, eval_episodes=2,
                             run_dir=str(tmp_path), hyperparams=rb.REAL.hyperparams("ppo"))
    assert out["curve"]["steps"] == [0, 4096] and len(out["curve"]["peak_tension"]) == 2
    fin = out["final"]
    assert fin["rated_tension"] == RATED and 0.0 <= fin["tether_break"] <= 1.0
    assert 0.0 < fin["peak_tension"] <= fin["max_peak_tension"]
    rec = json.loads((tmp_path / "run.json").read_text())
    assert rec["hyperparameters"]["batch_size"] == 256 and rec["env_kwargs"]["scenario"] == "stiff-short-tether"
