"""The multi-model LQR (agents.robust_lqr) and the robustness suite (agents.robustness, ``twinsat
robustness``): the robust gain is no worse than the nominal LQR's on its own objective and
stabilizes every model of its design, the suite's cells are seeded and its outputs complete."""

from __future__ import annotations

import csv
import json

import gymnasium as gym
import numpy as np
import pytest

import agents
from agents import robustness
from agents.base import ControlSpec
from agents.robust_lqr import _model, design_multimodel_lqr, model_params, scenario_ranges


def test_model_set_covers_the_ranges_vertices_and_midpoint():
    env = gym.make("TwinSat-v0", scenario="short-tether")
    ranges = scenario_ranges(env)  # the ranges of short-tether-dr
    assert set(ranges) == {"C", "a_hat", "lt0"}
    models = model_params(env.unwrapped.params, ranges, n_random=3, seed=0)
    assert len(models) == 1 + 8 + 3
    for k, (lo, hi) in ranges.items():
        vals = [getattr(p, k) for p in models]
        assert min(vals) == lo and max(vals) == hi
    with pytest.raises(ValueError, match="no parameter ranges"):
        scenario_ranges(gym.make("TwinSat-v0", params={"C": 2e4}))
    with pytest.raises(ValueError, match="ranges key 'Q'"):
        model_params(env.unwrapped.params, {"Q": (1, 2)})


def test_robust_gain_stabilizes_every_design_model_where_the_nominal_gain_does_not():
    """On short-tether's ranges the nominal LQR's gain leaves a model of the box (C = 5e3,
    l_t0 = 1.6, a_hat = 0.12) with a closed-loop eigenvalue outside the unit circle; the robust gain
    puts every model inside and lowers the mean cost."""
    env = gym.make("TwinSat-v0", scenario="short-tether")
    spec = ControlSpec.from_env(env)
    models = model_params(spec.params, scenario_ranges(env), n_random=2)
    d = design_multimodel_lqr(spec, models, cfg=env.unwrapped.config)
    assert d.radius_nominal_gain > 1.0 > d.radius
    assert d.cost < d.cost_nominal_gain
    for p in models:  # recomputed independently of the design's own bookkeeping
        Phi, Gam = _model(spec, p, env.unwrapped.config, 0.25)
        assert np.max(np.abs(np.linalg.eigvals(Phi - Gam @ d.K))) < 1.0
    pol = agents.make("robust", env, ranges=scenario_ranges(env), n_random=2)
    np.testing.assert_allclose(pol.K, d.K)
    obs, _ = env.reset(seed=0)
    for _ in range(100):  # it holds the unstable scenario
        obs, _, te, tr, _ = env.step(pol.predict(obs)[0])
        assert not te


def test_robustness_suite_cells_are_seeded_and_the_command_writes_everything(tmp_path):
    cases = [("short-tether", "length")]
    kw = dict(episodes=2, seed=3, max_orbits=0.3, quick=True, progress=False)
    a = robustness.run_suite(cases, ["passive", "lqr"], ["delay", "stiffness"], **kw)
    b = robustness.run_suite(cases, ["passive", "lqr"], ["delay", "stiffness"], **kw)
    ca, cb = a["short-tether:length"]["cells"], b["short-tether:length"]["cells"]
    assert ca.keys() == cb.keys()
    assert len(ca) == 2 * (2 + 2 * 2)  # per agent: the neutral cell filed under both, and two levels of each
    for k in ca:
        for m in robustness.METRICS:
            np.testing.assert_array_equal(ca[k][m], cb[k][m])
    assert np.all(ca[("passive", "delay", 0)]["effort"] == 0.0)  # the zero action
    out = tmp_path / "rob"
    from twinsat_gym.cli import main

    assert main(["robustness", "--quick", "--agents", "passive,lqr", "--perturbations", "bias", "--episodes", "2",
                 "--max-orbits", "0.3", "--out", str(out), "--no-progress"]) == 0
    rows = list(csv.DictReader(open(out / "robustness.csv")))
    assert {r["agent"] for r in rows} == {"passive", "lqr"} and {r["metric"] for r in rows} == set(robustness.METRICS)
    js = json.loads((out / "robustness.json").read_text())
    assert js["provenance"]["equivalent_command"].startswith("twinsat robustness") and js["headline"]
    assert (out / "bias.png").stat().st_size > 10_000
    assert "degrades last" in (out / "robustness.md").read_text()
    assert main(["robustness", "--agents", "lqr,ghost"]) == 2  # bad input: a clear error, exit 2


def test_robustness_suite_skips_agents_that_do_not_apply_and_says_why():
    r = robustness.run_suite([("eccentric", "length")], ["passive", "lqr", "mpc", "robust"], ["bias"], episodes=1,
                             seed=0, max_orbits=0.2, quick=True, progress=False)["eccentric:length"]
    assert r["agents"] == ["passive", "lqr"]  # the LQR is the periodic one here
    assert any(n.startswith("robust skipped") and "eccentricity" in n for n in r["notes"])
    if "mpc" not in " ".join(r["notes"]):  # without the control extra mpc is skipped for that reason instead
        pytest.fail(f"no note on mpc: {r['notes']}")


def test_robustness_suite_at_real_stiffness_skips_the_linear_designs_and_runs_the_tilt_agents():
    r = robustness.run_suite([("stiff-short-tether", "length")], ["passive", "pd", "lqr", "hold", "gated"],
                             ["delay"], episodes=1, seed=0, max_orbits=0.2, quick=True,
                             progress=False)["stiff-short-tether:length"]
    assert r["agents"] == ["passive", "hold", "gated"]
    for name in ("pd", "lqr"):
        assert any(n.startswith(f"{name} skipped") and "Nyquist" in n for n in r["notes"]), r["notes"]
    assert ("hold", "delay", 5) in r["cells"]
