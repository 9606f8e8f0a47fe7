"""scripts/real_tether_control.py and scripts/fit_ppo_policy.py, the scripts behind the controller
tables of docs/real-tethers.md, on a few short episodes."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _script(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_real_tether_control_table(capsys):
    mod = _script("real_tether_control")
    assert mod.main(["--agents", "passive,hold,lqr", "--lt0", "1.8", "--episodes", "2", "--orbits", "1.5"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("command: ")
    rows = {r.split("|")[1].strip(): [c.strip() for c in r.split("|")[2:-1]] for r in out.splitlines()
            if r.startswith("| ") and not r.startswith("| agent")}
    assert rows["passive"][1] == "0/2" and rows["hold"][1] == "2/2"
    assert "cannot be designed" in rows["lqr"][1]
    ratio_min = float(rows["hold"][6].split("/")[0])
    assert ratio_min >= 1.0  # no episode below the floor


def test_fit_ppo_policy_explains_the_stored_model(capsys):
    mod = _script("fit_ppo_policy")
    assert mod.main(["--fit-episodes", "2", "--play-episodes", "2"]) == 0
    out = capsys.readouterr().out
    r2 = [float(r.split("|")[2]) for r in out.splitlines() if r.startswith("| tilt")]
    assert len(r2) == 2 and min(r2) > 0.9  # PPO's tilts are nearly linear in the observation
    assert "2/2 kept" in out
