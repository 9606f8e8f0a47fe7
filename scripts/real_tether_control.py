"""Controllers on real (stiff) tethers: survival, peak pitch and peak tension per agent and case.

Plays the same seeded episodes (the env's default kick, initial rates U(+-rate_range)) for each
agent on each l_t0 at one rigidity C, with an explicit length box, and prints a markdown table.
An agent whose design cannot apply there is listed with its ValueError.

    python scripts/real_tether_control.py                      # C = 1e8, l_t0 = 1.8 and 5, 32 episodes
    python scripts/real_tether_control.py --episodes 8 --agents passive,gated
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time

import numpy as np

#: passive, the linear designs, the plain (ungated) tilt PD, the gated agent at two frequencies, the
#: gated agent allowed on a passively stable case (whose longer tethers tilt faster per unit of length rate),
#: and the attitude hold (with the faster tilt accepted on the stable case)
DEFAULT_AGENTS = ("passive,pd,lqr,mpc,gated:gate=0/allow_stable=1/max_tilt_rate=3,gated:omega=1.1,gated,"
                  "gated:allow_stable=1/max_tilt_rate=3,hold,hold:max_tilt_rate=3")


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--C", type=float, default=1e8, help="rigidity parameter C (default 1e8)")
    ap.add_argument("--lt0", default="1.8,5", help="comma-separated unstretched lengths l_t0, L_ref (default 1.8,5)")
    ap.add_argument("--agents", default=DEFAULT_AGENTS,
                    help="comma-separated agent names; options as name:key=value/key=value, e.g. gated:zeta=0.2")
    ap.add_argument("--episodes", type=int, default=32, help="episodes per agent and case (default 32)")
    ap.add_argument("--orbits", type=float, default=5.0, help="episode length, orbits (default 5)")
    ap.add_argument("--length-range", type=float, default=0.003,
                    help="length box, fraction of l_ij0 (default 0.003, passed explicitly to the env)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the first episode (default 0)")
    ap.add_argument("--steps-per-orbit", type=int, default=100, help="control steps per orbit (default 100)")
    ap.add_argument("--slew-orbits", type=float, default=None,
                    help="actuator slew: orbits to cross the whole action range (default: the env's, 0.02)")
    ap.add_argument("--preset", default=None,
                    help="a real hardware preset (twinsat_gym.presets.REAL_SYSTEMS) instead of the nominal system "
                    "at --C; --lt0 then replaces its tether length")
    ap.add_argument("--tether-damping", type=float, default=0.0,
                    help="Kelvin-Voigt tether damping c, units of 1/Omega (default 0, the paper's elastic tether)")
    return ap.parse_args(argv)


def run_case(agent: str, C: float, lt0: float, args) -> dict:
    """One agent on one case: a dict of the table's entries (or ``error``)."""
    import agents as agents_pkg
    from agents.hold import peak_pitch_floor
    from agents.rollout import run_episodes
    from twinsat_gym import SystemParams
    from twinsat_gym.envs.vector_env import TwinSatVectorEnv

    if args.preset is None:
        params = SystemParams(C=C, lt0=lt0, tether_damping=args.tether_damping)
    else:
        from twinsat_gym.presets import real_system

        params = real_system(args.preset).params().replace(lt0=lt0, tether_damping=args.tether_damping)
    C = float(params.C)
    slew = {} if args.slew_orbits is None else {"slew_orbits": args.slew_orbits}
    venv = TwinSatVectorEnv(args.episodes, params=params, action_mode="length", max_orbits=args.orbits,
                            length_range=args.length_range, steps_per_orbit=args.steps_per_orbit, **slew)
    name, _, opts = agent.partition(":")
    kwargs = {k: float(v) for k, v in (kv.split("=") for kv in opts.split("/") if kv)}
    try:
        policy = agents_pkg.make(name, venv, **kwargs)
    except ValueError as exc:
        msg = str(exc)
        return {"error": msg if len(msg) <= 150 else msg[:147] + "..."}
    t0 = time.perf_counter()
    ep = run_episodes(policy, venv, seed=args.seed)
    wall = time.perf_counter() - t0
    valid = ep.valid()  # (T+1, n)
    pitch = np.degrees(np.abs(ep.state[..., :3])).max(axis=2)
    peak = np.where(valid, pitch, 0.0).max(axis=0)
    y = ep.state[0]  # the floor no internal-force controller goes below, from each episode's start
    i_d = y[:, 3] ** 2 / params.k
    i_t = 1.0 + 1.0 / params.g + i_d
    floor = np.degrees([peak_pitch_floor(params, float(y[i, 3]), float(th), float(thd)) for i, (th, thd) in
                        enumerate(zip((y[:, 0] + y[:, 1] / params.g + i_d * y[:, 2]) / i_t,
                                      (y[:, 4] + y[:, 5] / params.g + i_d * y[:, 6]) / i_t, strict=True))])
    tension = C * np.maximum(ep.strain, 0.0).max(axis=2)
    t_peak = float(np.where(valid, tension, 0.0).max())
    eq = float(C * np.maximum(ep.strain[0], 0.0).max())  # the equilibrium tension (first sample, before the kick acts)
    return {"survived": int((~ep.terminated).sum()), "n": ep.n, "median": float(np.median(peak)),
            "max": float(peak.max()), "tension": t_peak, "eq_tension": eq, "wall": wall,
            "floor": float(np.median(floor)), "ratio_min": float(np.min(peak / floor)),
            "ratio_median": float(np.median(peak / floor))}


def main(argv=None) -> int:
    args = parse_args(argv)
    lts = [float(v) for v in args.lt0.split(",")]
    names = [a.strip() for a in args.agents.split(",") if a.strip()]
    print("command: " + " ".join(shlex.quote(a) for a in [sys.executable, *sys.argv]))
    system = f"preset {args.preset}" if args.preset else f"C = {args.C:g}"
    print(f"{system}, tether_damping = {args.tether_damping:g}, length_range = {args.length_range:g}, "
          f"slew_orbits = {'default' if args.slew_orbits is None else f'{args.slew_orbits:g}'}, "
          f"{args.steps_per_orbit} steps per orbit, "
          f"{args.episodes} episodes x {args.orbits:g} orbits, "
          f"seeds {args.seed}..{args.seed + args.episodes - 1}; peak tension: largest sampled (step-end) tension, "
          "dimensionless (lambda = C eps); floor: agents.hold.peak_pitch_floor of each episode's start, median, "
          "and each episode's peak over it, smallest and median\n")
    print("| agent | l_t0 | survived | peak pitch median, deg | peak pitch max, deg | peak tension | "
          "floor median, deg | peak / floor, min / median | wall, s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for lt in lts:
        for name in names:
            r = run_case(name, args.C, lt, args)
            if "error" in r:
                print(f"| {name} | {lt:g} | cannot be designed: {r['error']} | | | | | | |", flush=True)
                continue
            print(f"| {name} | {lt:g} | {r['survived']}/{r['n']} | {r['median']:.2f} | {r['max']:.2f} | "
                  f"{r['tension']:.0f} | {r['floor']:.3f} | {r['ratio_min']:.2f} / {r['ratio_median']:.2f} | "
                  f"{r['wall']:.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
