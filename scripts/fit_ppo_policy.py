"""Read a trained PPO policy at real stiffness as a linear law: fit, report, play back.

Plays a PPO model on seeded episodes of the batched env, fits its actions by least squares on the
state (angles, separation, rates) and the actuator positions, prints how well a linear law explains
them (R^2 of each satellite's tilt t_i = (a_i2 - a_i1) / 2 and common mode (a_i1 + a_i2) / 2) and the
tilt coefficients in physical units, then plays the fitted law back on other seeds. This is how the
attitude hold (``agents.make("hold")``, docs/real-tethers.md) was found.

    python scripts/fit_ppo_policy.py          # PPO seed 1 of docs/results/real-tethers, C = 1e8, l_t0 = 1.8
"""

from __future__ import annotations

import argparse
import shlex
import sys

import numpy as np

MODEL = "docs/results/real-tethers/ppo-stiff-short-tether/seed1/best_model.zip"
FEATURES = ("alpha1", "alpha2", "beta", "l - mean", "alpha1'", "alpha2'", "beta'", "l'", "u11", "u12", "u21", "u22",
            "1")


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=MODEL, help=f"PPO model .zip (default {MODEL})")
    ap.add_argument("--C", type=float, default=1e8, help="rigidity parameter C (default 1e8)")
    ap.add_argument("--lt0", type=float, default=1.8, help="unstretched length l_t0, L_ref (default 1.8)")
    ap.add_argument("--fit-seed", type=int, default=1000, help="first seed of the fitted episodes (default 1000)")
    ap.add_argument("--fit-episodes", type=int, default=32, help="fitted episodes (default 32)")
    ap.add_argument("--play-seed", type=int, default=32, help="first seed of the playback episodes (default 32)")
    ap.add_argument("--play-episodes", type=int, default=128, help="playback episodes (default 128)")
    return ap.parse_args(argv)


def features(state: np.ndarray, actuator: np.ndarray, l_mean: float) -> np.ndarray:
    """The regressors of :data:`FEATURES`, one row per sample."""
    return np.column_stack([state[:, :3], state[:, 3] - l_mean, state[:, 4:8], actuator, np.ones(len(state))])


def main(argv=None) -> int:
    args = parse_args(argv)
    import agents
    from agents.base import ModelBasedPolicy
    from agents.rollout import run_episodes
    from twinsat_gym import SystemParams
    from twinsat_gym.envs.vector_env import TwinSatVectorEnv

    def venv(n):
        return TwinSatVectorEnv(n, params=SystemParams(C=args.C, lt0=args.lt0), action_mode="length",
                                length_range=0.003, max_orbits=5.0)

    print("command: " + " ".join(shlex.quote(a) for a in [sys.executable, *sys.argv]))
    v = venv(args.fit_episodes)
    ep = run_episodes(agents.make("ppo", v, path=args.model), v, seed=args.fit_seed)
    ok = ep.valid()[:-1]
    X, U, A = ep.state[:-1][ok], ep.actuator[:-1][ok], ep.action[ok]
    l_mean = float(X[:, 3].mean())
    F = features(X, U, l_mean)
    W = np.linalg.lstsq(F, A, rcond=None)[0].T  # (4, n_features)
    tilt_unit = agents.make("hold", v).box_tilt  # rad of tilt per action unit at the box edge (small angles)
    print(f"\nfit on {args.fit_episodes} episodes (seeds {args.fit_seed}..), {len(F)} samples, C = {args.C:g}, "
          f"l_t0 = {args.lt0:g}\n")
    print("| output | R^2 | beta coefficient, rad/rad | own alpha' coefficient, rad per rad/rad |")
    print("|---|---|---|---|")
    for i, name in enumerate(("tilt 1", "tilt 2")):
        y = 0.5 * (A[:, 2 * i + 1] - A[:, 2 * i])
        w = 0.5 * (W[2 * i + 1] - W[2 * i])
        r2 = 1.0 - np.var(y - F @ w) / np.var(y)
        print(f"| {name} | {r2:.3f} | {w[2] * tilt_unit:+.3f} | {w[4 + i] * tilt_unit:+.3f} |")
    for i, name in enumerate(("common 1", "common 2")):
        y = 0.5 * (A[:, 2 * i + 1] + A[:, 2 * i])
        w = 0.5 * (W[2 * i + 1] + W[2 * i])
        print(f"| {name} | {1.0 - np.var(y - F @ w) / np.var(y):.3f} | | |")

    class Fitted(ModelBasedPolicy):
        def _act(self, obs):
            x, u = self.deviations(obs)
            return np.clip(features(x + self.x_eq, u, l_mean) @ W.T, -1.0, 1.0)

    v = venv(args.play_episodes)
    ep = run_episodes(Fitted(v), v, seed=args.play_seed)
    peak = np.where(ep.valid(), np.degrees(np.abs(ep.state[..., :3])).max(axis=2), 0.0).max(axis=0)
    print(f"\nthe fitted linear law played back on {args.play_episodes} episodes (seeds {args.play_seed}..): "
          f"{int((~ep.terminated).sum())}/{ep.n} kept, peak pitch median {np.median(peak):.2f} deg, "
          f"max {peak.max():.2f} deg")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
