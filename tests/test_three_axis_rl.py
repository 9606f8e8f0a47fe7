"""scripts/three_axis_rl.py, the RL cases of the three-axis env, on a tiny budget: the passive
system loses the paper's geometry to roll, the spatial LQR refuses it (no first-order roll
authority) and holds the cross-track case, and the PPO pipeline runs and records its command."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location("three_axis_rl", ROOT / "scripts" / "three_axis_rl.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_three_axis_rl_cases_on_a_tiny_budget(tmp_path):
    rc = _script().main(["--seeds", "0", "--timesteps", "256", "--n-steps", "32", "--episodes", "2",
                          "--out", str(tmp_path)])
    assert rc == 0
    res = json.loads((tmp_path / "results.json").read_text())
    assert res["command"].startswith("python scripts/three_axis_rl.py")
    rows = {(r["case"], r["agent"]): r for r in res["rows"]}
    assert rows[("paper-length", "passive")]["survival"] == 0.0
    assert rows[("paper-length", "passive")]["terminations"] == {"tumbling": 2}
    assert "not stabilizable" in rows[("paper-length", "lqr3d")]["refused"]
    assert rows[("crosstrack", "lqr3d")]["survival"] == 1.0
    assert rows[("crosstrack", "lqr3d")]["peak_roll_yaw_gamma_deg_median"] < 5.0
    for case in ("paper-length", "crosstrack"):
        assert rows[(case, "ppo seed 0")]["timesteps"] == 256
    assert "| crosstrack | lqr3d | 100 % of 2 |" in (tmp_path / "table.md").read_text()
