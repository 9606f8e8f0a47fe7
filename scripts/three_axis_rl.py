"""PPO from scratch on TwinSat3D-v0 against the passive system and the spatial LQR.

    python scripts/three_axis_rl.py --out docs/results/three-axis/rl          # both cases, seeds 0 1
    python scripts/three_axis_rl.py --cases paper-length --seeds 0 --timesteps 20000 --episodes 4

Cases (issue 28's RL cases, not yet in ``twinsat rl-benchmark``, whose pipeline is the planar
env's):

* ``paper-length``: the paper's geometry, ``action_mode="length"``, every other argument at its
  default. The passive system holds pitch but tumbles in roll after any out-of-plane kick, and the
  lengths have no first-order roll or yaw authority (``agents.make("lqr3d")`` refuses it with a
  ``ValueError`` naming the uncontrollable modes), so only nonlinear couplings are left to learn.
* ``crosstrack``: ``action_mode="length+offset", offset_axis="pitch"``: cross-track offsets reach
  every mode, and the LQR holds it.

PPO is stable-baselines3's with its defaults except the network (64 x 64 tanh, as the planar
benchmark's), on 8 envs (``make_vec_env`` over ``gym.make``) with VecNormalize on observations.
Each trained model and the baselines are scored on the same seeded evaluation episodes (seeds
10000 + i), deterministic actions. Writes ``results.json`` and ``table.md`` (each with the
command) into ``--out`` when given; prints the table.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import sys
import time

import numpy as np

CASES = {
    "paper-length": {"action_mode": "length"},
    "crosstrack": {"action_mode": "length+offset", "offset_axis": "pitch"},
}
EVAL_SEED = 10_000


def run_episodes(env_kwargs: dict, act, episodes: int) -> dict:
    """Deterministic episodes: survival, peak pitch and peak roll/yaw/gamma (deg), mean return.

    ``act(obs) -> action``; episode i starts from ``reset(seed=EVAL_SEED + i)``.
    """
    import gymnasium as gym

    import twinsat_gym  # noqa: F401  (registers the envs)

    env = gym.make("TwinSat3D-v0", **env_kwargs).unwrapped
    surv, pitch, oop, ret, reasons = [], [], [], [], {}
    for i in range(episodes):
        obs, _ = env.reset(seed=EVAL_SEED + i)
        q0 = env.state[:9].copy()
        pk_p = pk_o = total = 0.0
        while True:
            obs, r, term, trunc, info = env.step(act(obs))
            total += r
            d = np.degrees(np.abs(env.state[:9] - q0))
            pk_p = max(pk_p, float(d[[0, 1, 2]].max()))
            pk_o = max(pk_o, float(d[4:9].max()))
            if term or trunc:
                break
        surv.append(bool(trunc and not term))
        if term:
            why = info.get("termination_reason", "?")
            reasons[why] = reasons.get(why, 0) + 1
        pitch.append(pk_p)
        oop.append(pk_o)
        ret.append(total)
    return {"survival": float(np.mean(surv)), "peak_pitch_deg_median": float(np.median(pitch)),
            "peak_roll_yaw_gamma_deg_median": float(np.median(oop)), "return": float(np.mean(ret)),
            "terminations": reasons, "episodes": episodes}


def train_ppo(env_kwargs: dict, seed: int, timesteps: int, n_envs: int = 8, n_steps: int = 2048):
    """PPO from scratch; returns (model, VecNormalize, wall seconds)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    import twinsat_gym  # noqa: F401

    torch.set_num_threads(1)
    t0 = time.perf_counter()
    venv = make_vec_env("TwinSat3D-v0", n_envs=n_envs, seed=seed, env_kwargs=env_kwargs)
    env = VecNormalize(venv, norm_obs=True, norm_reward=False)
    model = PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0, n_steps=n_steps, batch_size=min(64, n_steps),
                policy_kwargs={"net_arch": [64, 64], "activation_fn": torch.nn.Tanh})
    model.learn(total_timesteps=timesteps, progress_bar=False)
    env.training = False
    return model, env, time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES), help="cases (default both)")
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1], help="training seeds (default 0 1)")
    ap.add_argument("--timesteps", type=int, default=200_000, help="PPO env steps per run (default 200000)")
    ap.add_argument("--episodes", type=int, default=16, help="evaluation episodes (default 16)")
    ap.add_argument("--n-steps", type=int, default=2048, help="PPO rollout length per env (default 2048, SB3's)")
    ap.add_argument("--out", default=None, help="folder for results.json and table.md")
    args = ap.parse_args(argv)
    if args.timesteps < 1 or args.episodes < 1 or args.n_steps < 2 or any(s < 0 for s in args.seeds):
        raise SystemExit("--timesteps and --episodes must be >= 1, --n-steps >= 2 and the seeds >= 0")
    command = "python scripts/three_axis_rl.py " + " ".join(shlex.quote(a) for a in (argv or sys.argv[1:]))
    import agents

    rows = []
    for case in args.cases:
        kw = CASES[case]
        zero = np.zeros(8 if kw["action_mode"] == "length+offset" else 4, np.float32)
        rows.append({"case": case, "agent": "passive", **run_episodes(kw, lambda o, z=zero: z, args.episodes)})
        import gymnasium as gym

        try:
            pol = agents.make("lqr3d", gym.make("TwinSat3D-v0", **kw).unwrapped)
            rows.append({"case": case, "agent": "lqr3d",
                         **run_episodes(kw, lambda o, p=pol: p.predict(o)[0], args.episodes)})
        except ValueError as err:
            rows.append({"case": case, "agent": "lqr3d", "refused": str(err).split(" the modes")[0].rstrip(": ")})
        for seed in args.seeds:
            model, vn, wall = train_ppo(kw, seed, args.timesteps, n_steps=args.n_steps)
            def act(o, m=model, v=vn):
                return m.predict(v.normalize_obs(o[None]), deterministic=True)[0][0]

            res = run_episodes(kw, act, args.episodes)
            rows.append({"case": case, "agent": f"ppo seed {seed}", "timesteps": args.timesteps,
                         "train_wall_s": round(wall, 1), **res})
            print(f"{case} ppo seed {seed}: {res['survival']:.0%} in {wall:.0f} s", flush=True)
    lines = [f"<!-- made by: {command} -->", "",
             "| case | agent | survival | peak pitch (deg, median) | peak roll/yaw/gamma (deg, median) | "
             "mean return | terminations |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        if "refused" in r:
            lines.append(f"| {r['case']} | {r['agent']} | refused: {r['refused']} | | | | |")
            continue
        why = ", ".join(f"{k} {v}" for k, v in sorted(r["terminations"].items())) or "none"
        lines.append(f"| {r['case']} | {r['agent']} | {100 * r['survival']:.0f} % of {r['episodes']} | "
                     f"{r['peak_pitch_deg_median']:.3g} | {r['peak_roll_yaw_gamma_deg_median']:.3g} | "
                     f"{r['return']:.0f} | {why} |")
    table = "\n".join(lines) + "\n"
    print(table)
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        from twinsat_gym.provenance import record

        with open(os.path.join(args.out, "results.json"), "w") as fh:
            json.dump(record({"command": command, "rows": rows}), fh, indent=2, default=str)
        with open(os.path.join(args.out, "table.md"), "w") as fh:
            fh.write(table)
    return 0 if all(math.isfinite(r.get("return", 0.0)) for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
