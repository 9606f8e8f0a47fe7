"""``twinsat robustness``: every agent through every perturbation, at several levels, on seeded episodes.

    twinsat robustness --quick                  # short-tether only, 3 levels, 6 episodes
    twinsat robustness --out robustness         # the full suite (four unstable cases, 5 levels, 16 episodes)

For each case (scenario and action mode), agent, perturbation and level, ``--episodes`` episodes
are played, episode i from the initial condition of ``reset(seed=S0 + i)`` for every agent. The
env of each episode is ``TwinSat-v0`` wrapped in one of the perturbation wrappers of
:mod:`twinsat_gym.wrappers` (:data:`PERTURBATIONS`):

=============  =======================================================  ==========================
perturbation   wrapper and meaning of the level                         levels (full / --quick)
=============  =======================================================  ==========================
``noise``      :class:`~twinsat_gym.wrappers.ObservationNoise`, std of   0, .01, .03, .1, .3 / 0, .03, .3
               the angles (deg) and of their rates (deg per rad)
``delay``      :class:`~twinsat_gym.wrappers.ActionDelay`, steps          0, 1, 2, 3, 5 / 0, 2, 5
``bias``       :class:`~twinsat_gym.wrappers.ActuatorBias`, normalized    0, .05, .1, .2, .4 / 0, .1, .4
``impulse``    :class:`~twinsat_gym.wrappers.DisturbanceTorque`: rate     0, .01, .02, .05, .1 / 0, .02, .1
               kick (L, -L, L) rad/rad at mid-episode
``stiffness``  :class:`~twinsat_gym.wrappers.ParameterMismatch`: the env  1, .8, .6, .4, .25 / 1, .6, .25
               runs C x level, controllers are designed for the nominal C
=============  =======================================================  ==========================

Level 0 (1 for ``stiffness``) is the unperturbed env, played once and shared by the perturbations.

Agents (:data:`AGENTS`): passive, pd, lqr, mpc (needs ``twinsat_gym[control]``; skipped with a
note without it), robust (the multi-model LQR, :mod:`.robust_lqr`), the attitude hold and the gated
tilt agent (:mod:`.hold`, :mod:`.gated`) and the shipped PPO model of the case when there is one
(``agents/models``). A model-based agent whose design does not apply to a case (its ``ValueError``:
PD and LQR at real stiffness, the tilt agents in offset mode) is skipped there with the reason.
Model-based agents read the design parameters through the wrapper chain, so under ``stiffness``
they are designed on the nominal model.

Metrics per episode: survival, peak pitch (max over the episode of |alpha1|, |alpha2|, |beta|,
deg), effort (RMS normalized command), slack fraction (fraction of samples with a slack tether:
the tension-only constraint) and saturation (fraction of steps whose command reached the
actuator range: the box constraint); mean and 95 % bootstrap CI (:func:`agents.metrics.bootstrap_ci`)
over the episodes. Outputs in ``--out``: ``robustness.csv`` (plain CSV, with its
``.provenance.json``), ``robustness.md`` (the table and the headline: which agent degrades last
under each perturbation), ``robustness.json`` (everything, with the exact command) and one plot per
perturbation, ``<perturbation>.png`` (survival and peak pitch against the level, one line per agent).

With ``delay`` among the perturbations the run also writes the linear prediction of the action
delay (:mod:`.delay_margin`): the spectral radius of the sampled closed loop of each linear agent
(pd, lqr, robust) with d steps of delay, for d from 0 to the largest level, in
``delay_prediction.csv`` (with its ``.provenance.json``) and beside the measured survival in a
section of ``robustness.md``. ``--delay-prediction`` writes only these, for the run already in
``--out``, from its ``robustness.csv`` (no episodes are played).
"""

from __future__ import annotations

import json
import math
import os
import time

import numpy as np

from twinsat_gym.validation import check_choices

DESCRIPTION = __doc__.split("\n\n")[0]

#: perturbation -> (levels, quick levels, unit, what the level is)
PERTURBATIONS = {
    "noise": ((0.0, 0.01, 0.03, 0.1, 0.3), (0.0, 0.03, 0.3), "deg",
              "observation noise std (angles deg, rates deg/rad)"),
    "delay": ((0, 1, 2, 3, 5), (0, 2, 5), "steps", "action delay"),
    "bias": ((0.0, 0.05, 0.1, 0.2, 0.4), (0.0, 0.1, 0.4), "range", "actuator bias (normalized)"),
    "impulse": ((0.0, 0.01, 0.02, 0.05, 0.1), (0.0, 0.02, 0.1), "rad/rad", "pitch-rate kick at mid-episode"),
    "stiffness": ((1.0, 0.8, 0.6, 0.4, 0.25), (1.0, 0.6, 0.25), "x C", "true C / design C"),
}
#: the unperturbed level of each perturbation
NEUTRAL = {"noise": 0.0, "delay": 0, "bias": 0.0, "impulse": 0.0, "stiffness": 1.0}
#: cases (scenario, action mode): the shipped unstable scenarios; --quick runs the first. On ``eccentric``
#: the LQR is the periodic one, and MPC and the robust LQR do not apply (skipped, with the reason)
CASES = (("short-tether", "length"), ("small-offset", "offset"), ("soft-tether", "length"), ("eccentric", "length"))
AGENTS = ("passive", "pd", "lqr", "mpc", "robust", "hold", "gated", "ppo")
METRICS = ("survived", "peak_pitch_deg", "effort", "slack_fraction", "saturation")
METRIC_HEAD = {"survived": "survival", "peak_pitch_deg": "peak pitch deg", "effort": "effort",
               "slack_fraction": "slack frac", "saturation": "saturation"}
COLORS = {"passive": "0.35", "pd": "tab:orange", "lqr": "tab:blue", "mpc": "tab:red", "robust": "tab:purple",
          "ppo": "tab:green"}


def add_arguments(parser) -> None:
    """Add the options of ``twinsat robustness`` to a parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("--quick", action="store_true",
                        help="short-tether only, 3 levels per perturbation, 6 episodes of 2 orbits (a few minutes)")
    parser.add_argument("--cases", default=None,
                        help="comma-separated scenario:action_mode pairs (default: short-tether:length,"
                        "small-offset:offset,soft-tether:length,eccentric:length; --quick: the first)")
    parser.add_argument("--agents", default=",".join(AGENTS), help=f"comma-separated subset of {','.join(AGENTS)}")
    parser.add_argument("--perturbations", default=",".join(PERTURBATIONS),
                        help=f"comma-separated subset of {','.join(PERTURBATIONS)}")
    parser.add_argument("--episodes", type=int, default=None, help="seeded episodes per cell (default 16; --quick 6)")
    parser.add_argument("--max-orbits", type=float, default=None, help="episode length (default 5; --quick 2)")
    parser.add_argument("--seed", type=int, default=0, help="seed S0: episode i uses seed S0 + i")
    parser.add_argument("--out", default=None, help="output folder (default robustness, or robustness-quick)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--delay-prediction", action="store_true",
                        help="play no episodes: read the finished run's robustness.csv in --out and write the linear "
                        "prediction of the action delay beside it (delay_prediction.csv, a section of robustness.md)")


def parse_cases(text):
    """Parse a case list such as ``short-tether:length,small-offset:offset``.

    Parameters
    ----------
    text : str
        Comma-separated ``scenario:action_mode`` pairs.

    Returns
    -------
    list of (str, str)
        ``(scenario, action_mode)`` per case.
    """
    from twinsat_gym.envs.scenarios import SCENARIOS

    out = []
    for tok in [t.strip() for t in str(text).split(",") if t.strip()]:
        sc, _, mode = tok.partition(":")
        if sc not in SCENARIOS:
            raise ValueError(f"--cases: scenario {sc!r} is not one of {sorted(SCENARIOS)}")
        mode = mode or "length"
        if mode not in ("length", "offset", "length+offset"):
            raise ValueError(f"--cases: action mode {mode!r} of {tok!r} is not one of length, offset, length+offset")
        out.append((sc, mode))
    if not out:
        raise ValueError("--cases: give at least one scenario:action_mode")
    return out


def wrap(env, perturbation: str, level):
    """``env`` under a perturbation at a level (see the module description).

    Parameters
    ----------
    env : gymnasium.Env
        A ``TwinSat-v0`` env.
    perturbation : str
        A key of :data:`PERTURBATIONS`.
    level : float
        The level, in the perturbation's unit (:data:`PERTURBATIONS`).

    Returns
    -------
    gymnasium.Env
        The wrapped env; ``env`` itself at the neutral level.
    """
    from twinsat_gym import wrappers

    if level == NEUTRAL[perturbation]:
        return env
    if perturbation == "noise":
        return wrappers.ObservationNoise(env, angle_std=math.radians(level), rate_std=math.radians(level))
    if perturbation == "delay":
        return wrappers.ActionDelay(env, steps=int(level))
    if perturbation == "bias":
        return wrappers.ActuatorBias(env, bias=float(level))
    if perturbation == "impulse":
        mid = max(1, env.unwrapped.max_steps // 2)
        return wrappers.DisturbanceTorque(env, impulse=(level, -level, level), impulse_steps=(mid,))
    if perturbation == "stiffness":
        return wrappers.ParameterMismatch(env, C=env.unwrapped.params.C * float(level))
    raise ValueError(f"perturbation={perturbation!r} is not one of {tuple(PERTURBATIONS)}")


def shipped_model(scenario: str, action_mode: str):
    """The shipped PPO model of a case.

    Parameters
    ----------
    scenario : str
        Scenario name.
    action_mode : str
        Action mode.

    Returns
    -------
    str or None
        Path of the model ``.zip``, or None when none is shipped.
    """
    from .compare import MODELS_DIR, shipped_models

    for sc, mode, path, _ in shipped_models(MODELS_DIR):
        if sc == scenario and mode == action_mode:
            return path
    return None


def play(policies, envs, seeds, progress=None):
    """Play one episode in each env in lockstep, env i from ``reset(seed=seeds[i])``.

    Parameters
    ----------
    policies : Policy or list of Policy
        One shared policy, or one per env.
    envs : list of gymnasium.Env
        Wrapped single envs.
    seeds : sequence of int
        Reset seed per env.
    progress : tqdm, optional
        Progress bar, advanced per step.

    Returns
    -------
    episodes : Episodes
        The recorded episodes (:class:`~agents.rollout.Episodes`).
    saturation : numpy.ndarray, shape (n,)
        Fraction of steps whose command reached the actuator range, per episode.
    """
    from .rollout import Episodes, initial_strain, tick

    n = len(envs)
    u = envs[0].unwrapped
    m = u.action_dim
    T = int(u.max_steps)
    ep = Episodes.blank(T, n, m, int(u.config.steps_per_orbit), seeds)
    state, strain, slack, actuator, action, reward = ep.state, ep.strain, ep.slack, ep.actuator, ep.action, ep.reward
    length, terminated, reason = ep.length, ep.terminated, ep.reason
    obs = []
    for i, (env, s) in enumerate(zip(envs, seeds, strict=True)):
        o, info = env.reset(seed=int(s))
        obs.append(o)
        state[0, i] = info["state"]
        strain[0, i] = initial_strain(info["state"], env.unwrapped.params)
        slack[0, i] = bool(np.any(strain[0, i] <= 0.0))
        actuator[0, i] = o[8:8 + m]
    for p in policies if isinstance(policies, list) else [policies]:
        if hasattr(p, "reset"):
            p.reset()
    obs = np.array(obs)
    alive = np.ones(n, dtype=bool)
    sat = np.zeros(n)
    for k in range(T):
        rows = np.flatnonzero(alive)
        if isinstance(policies, list):
            act = np.stack([policies[i].predict(obs[i], deterministic=True)[0] for i in rows])
        else:
            act = policies.predict(obs[rows], deterministic=True)[0]
        act = np.asarray(act, dtype=np.float64).reshape(len(rows), m)
        for j, i in enumerate(rows):
            o, r, te, tr, info = envs[i].step(act[j])
            obs[i] = o
            action[k, i] = act[j]
            reward[k, i] = r
            state[k + 1, i] = info["state"]
            strain[k + 1, i] = np.ravel(info["strain"])
            slack[k + 1, i] = bool(np.any(info["slack"]))
            actuator[k + 1, i] = o[8:8 + m]
            sat[i] += float(np.any(np.abs(act[j]) >= 1.0 - 1e-9))
            if te or tr:
                alive[i] = False
                length[i] = k + 1
                terminated[i] = bool(te)
                reason[i] = str(info.get("termination_reason", "")) if te else ""
        if tick(progress, alive, T, k):
            break
    return ep, sat / np.maximum(length, 1)


def cell_metrics(ep, saturation) -> dict:
    """The suite's per-episode metrics (see the module description).

    Parameters
    ----------
    ep : Episodes
        The recorded episodes.
    saturation : numpy.ndarray, shape (n,)
        Saturation fraction per episode (:func:`play`).

    Returns
    -------
    dict
        Metric name (:data:`METRICS`) -> (n,) array.
    """
    from .metrics import episode_metrics

    met = episode_metrics(ep)
    peak = np.maximum(np.maximum(met["max_alpha1_deg"], met["max_alpha2_deg"]), met["max_beta_deg"])
    return {"survived": met["survived"], "peak_pitch_deg": peak, "effort": met["effort"],
            "slack_fraction": met["slack_fraction"], "saturation": np.asarray(saturation, dtype=float)}


def make_policies(name: str, envs, model_path=None, cache=None):
    """The agent ``name`` for the episodes' envs.

    A design depends on the design parameters only, which every perturbation keeps nominal, so
    ``cache`` can keep it across the cells of one case.

    Parameters
    ----------
    name : str
        Agent name (:data:`AGENTS`).
    envs : list of gymnasium.Env
        The episodes' envs.
    model_path : str, optional
        The PPO model, for ``"ppo"``.
    cache : dict, optional
        Designs kept across cells (the robust design is slow).

    Returns
    -------
    Policy or list of Policy
        One shared policy, or one per env for the MPC (its warm start is per episode).
    """
    from . import make

    if name == "ppo":
        return make("ppo", envs[0], path=model_path)
    if name == "mpc":
        return [make("mpc", e) for e in envs]
    if name == "robust" and cache is not None:
        if "robust" not in cache:
            cache["robust"] = make("robust", envs[0]).design
        return make("robust", envs[0], design=cache["robust"])
    return make(name, envs[0])


def case_env_kwargs(scenario: str, action_mode: str, max_orbits: float, model=None) -> dict:
    """The keyword arguments of ``gym.make("TwinSat-v0", ...)`` for a case's episodes.

    Parameters
    ----------
    scenario : str
        Scenario name.
    action_mode : str
        Action mode.
    max_orbits : float
        Episode length, orbits.
    model : str, optional
        The case's shipped PPO model; the env settings it was trained with are added.

    Returns
    -------
    dict
        The keyword arguments.
    """
    kw = {"scenario": scenario, "action_mode": action_mode, "max_orbits": max_orbits}
    if model is not None:
        from .ppo import model_metadata

        meta = model_metadata(model).get("env_kwargs", {})
        kw.update({k: v for k, v in meta.items() if k not in ("scenario", "action_mode", "max_orbits")})
    return kw


def run_suite(cases, agent_names, perturbations, episodes: int, seed: int, max_orbits: float, quick: bool,
              progress: bool = True) -> dict:
    """Play all cells of the suite.

    Parameters
    ----------
    cases : list of (str, str)
        ``(scenario, action_mode)`` pairs.
    agent_names : sequence of str
        Agents (:data:`AGENTS`).
    perturbations : sequence of str
        Keys of :data:`PERTURBATIONS`.
    episodes : int
        Episodes per cell.
    seed : int
        Seed S0: episode i starts from ``reset(seed=S0 + i)``.
    max_orbits : float
        Episode length, orbits.
    quick : bool
        Use the quick levels.
    progress : bool
        Show a progress bar.

    Returns
    -------
    dict
        Case label -> ``{"agents": [...], "cells": {(agent, perturbation, level): metrics}}``.
    """
    import gymnasium as gym
    from tqdm.auto import tqdm

    import twinsat_gym  # noqa: F401 - registers TwinSat-v0

    seeds = [seed + i for i in range(episodes)]
    out = {}
    n_levels = sum(len(PERTURBATIONS[p][1 if quick else 0]) - 1 for p in perturbations) + 1
    steps = None
    for sc, mode in cases:
        label = f"{sc}:{mode}"
        model = shipped_model(sc, mode)
        names = [a for a in agent_names if a != "ppo" or model is not None]
        notes = []
        if "ppo" in agent_names and model is None:
            notes.append(f"no shipped PPO model for {label}: ppo skipped")
        if "mpc" in names:
            try:
                import osqp  # noqa: F401
            except ImportError:
                names.remove("mpc")
                notes.append("mpc skipped: OSQP is not installed (pip install 'twinsat_gym[control]')")
        kw = case_env_kwargs(sc, mode, max_orbits, model)
        probe = gym.make("TwinSat-v0", **kw)
        steps = int(probe.unwrapped.max_steps)
        cache = {}  # the robust design, made once per case
        for name in list(names):  # model-based agents that do not apply to the case (mpc and robust on an
            if name not in ("passive", "ppo"):  # elliptic orbit, pd and lqr at real stiffness, hold in offset mode)
                try:
                    make_policies(name, [probe], model, cache)
                except ValueError as exc:
                    names.remove(name)
                    notes.append(f"{name} skipped: {exc}")
        cells, timing = {}, {}
        with tqdm(total=len(names) * n_levels * steps, desc=label, unit="step", disable=not progress,
                  leave=False) as bar:
            for name in names:
                t0 = time.perf_counter()
                jobs = [(None, None)] + [(p, lv) for p in perturbations
                                         for lv in PERTURBATIONS[p][1 if quick else 0] if lv != NEUTRAL[p]]
                for p, lv in jobs:
                    bar.set_postfix_str(f"{name} {p or 'nominal'} {'' if lv is None else lv}")
                    envs = [gym.make("TwinSat-v0", **kw) for _ in seeds]
                    if p is not None:
                        envs = [wrap(e, p, lv) for e in envs]
                    pol = make_policies(name, envs, model, cache)
                    ep, sat = play(pol, envs, seeds, progress=bar)
                    met = cell_metrics(ep, sat)
                    if p is None:
                        for q in perturbations:
                            cells[(name, q, NEUTRAL[q])] = met
                    else:
                        cells[(name, p, lv)] = met
                    if name == "mpc":
                        ms = np.concatenate([np.asarray(x.solve_ms) for x in pol])
                        timing.setdefault("mpc_solve_ms", []).extend(ms.tolist())
                timing[name] = time.perf_counter() - t0
        out[label] = {"agents": names, "cells": cells, "env_kwargs": kw, "notes": notes, "wall_s": timing,
                      "model": model}
    return out


def summarize_cells(result: dict, seed: int) -> list:
    """Mean and 95 % bootstrap interval of every metric of every cell.

    Parameters
    ----------
    result : dict
        As :func:`run_suite` returns it.
    seed : int
        Seed of the bootstrap.

    Returns
    -------
    list of tuple
        Rows ``(case, agent, perturbation, level, metric, mean, low, high, n)``.
    """
    from .metrics import bootstrap_ci

    rows = []
    for label, r in result.items():
        for (agent, p, lv), met in sorted(r["cells"].items(), key=lambda x: (x[0][1], x[0][0], x[0][2])):
            for m in METRICS:
                mean, lo, hi, _ = bootstrap_ci(met[m], seed=seed)
                rows.append((label, agent, p, lv, m, mean, lo, hi, len(met[m])))
    return rows


def headline(result: dict, perturbations, quick: bool) -> list:
    """Per case and perturbation: the agent that degrades last.

    The one keeping the highest survival at the strongest level, ties broken by the survival
    summed over the levels, then by the peak pitch at the strongest level (lower is better).

    Parameters
    ----------
    result : dict
        As :func:`run_suite` returns it.
    perturbations : sequence of str
        Keys of :data:`PERTURBATIONS`.
    quick : bool
        Whether the quick levels were used.

    Returns
    -------
    list of str
        Markdown lines.
    """
    lines = []
    for label, r in result.items():
        for p in perturbations:
            levels = PERTURBATIONS[p][1 if quick else 0]
            strongest = levels[-1]

            def key(a, c=r["cells"], p=p, levels=levels, strongest=strongest):
                return (float(np.mean(c[(a, p, strongest)]["survived"])),
                        sum(float(np.mean(c[(a, p, lv)]["survived"])) for lv in levels),
                        -float(np.mean(c[(a, p, strongest)]["peak_pitch_deg"])))

            ranked = sorted(r["agents"], key=key, reverse=True)
            best = ranked[0]
            surv = {a: float(np.mean(r["cells"][(a, p, strongest)]["survived"])) for a in ranked}
            txt = ", ".join(f"{a} {100 * surv[a]:.0f} %" for a in ranked)
            head = f"- **{label}, {p}** (strongest level {strongest} {PERTURBATIONS[p][2]}): "
            if surv[best] > 0.0:
                lines.append(head + f"**{best}** degrades last. Survival there: {txt}.")
            else:
                lines.append(head + f"no agent survives it; over the levels **{best}** degrades last. "
                             f"Survival there: {txt}.")
    return lines


def markdown(result: dict, rows: list, perturbations, quick: bool, prov: dict) -> str:
    """The text of ``robustness.md``: the headline, then one table per case (mean [95 % CI] per cell).

    Parameters
    ----------
    result : dict
        As :func:`run_suite` returns it.
    rows : list of tuple
        :func:`summarize_cells` of it.
    perturbations : sequence of str
        Keys of :data:`PERTURBATIONS`.
    quick : bool
        Whether the quick levels were used.
    prov : dict
        Provenance record of the run.

    Returns
    -------
    str
        The markdown.
    """
    by = {(c, a, p, lv, m): (mean, lo, hi) for c, a, p, lv, m, mean, lo, hi, _ in rows}
    txt = [f"<!-- made by: {prov['command']} -->", "", "# Robustness suite", "",
           f"Command: `{prov['command']}`  ", f"Equivalent: `{prov.get('equivalent_command')}`", "",
           "## Which agent degrades last", ""]
    txt += headline(result, perturbations, quick)
    for label, r in result.items():
        n = len(next(iter(r["cells"].values()))["survived"])
        txt += ["", f"## {label}", "", f"{n} seeded episodes per cell; mean [95 % bootstrap CI].", ""]
        txt += [f"- {note}" for note in r["notes"]] + ([""] if r["notes"] else [])
        head = "| perturbation | level | agent | " + " | ".join(METRIC_HEAD[m] for m in METRICS) + " |"
        txt += [head, "|" + "---|" * (3 + len(METRICS))]
        for p in perturbations:
            for lv in PERTURBATIONS[p][1 if quick else 0]:
                for a in r["agents"]:
                    cells = []
                    for m in METRICS:
                        mean, lo, hi = by[(label, a, p, lv, m)]
                        f = ".3f" if m in ("slack_fraction", "saturation") else ".2f"
                        cells.append(f"{mean:{f}} [{lo:{f}}, {hi:{f}}]" if lo != hi else f"{mean:{f}}")
                    txt.append(f"| {p} | {lv} {PERTURBATIONS[p][2]} | {a} | " + " | ".join(cells) + " |")
        if "mpc_solve_ms" in r["wall_s"]:
            ms = np.asarray(r["wall_s"]["mpc_solve_ms"])
            txt += ["", f"MPC solve time per control step: median {np.median(ms):.2f} ms, 95th percentile "
                    f"{np.percentile(ms, 95):.2f} ms over {ms.size} solves."]
    return "\n".join(txt) + "\n"


def plot(result: dict, rows: list, perturbation: str, quick: bool, path: str, prov: dict):
    """Survival and peak pitch against the level of one perturbation (95 % CIs as bands).

    One line per agent, one column per case.

    Parameters
    ----------
    result : dict
        As :func:`run_suite` returns it.
    rows : list of tuple
        :func:`summarize_cells` of it.
    perturbation : str
        Key of :data:`PERTURBATIONS`.
    quick : bool
        Whether the quick levels were used.
    path : str
        The PNG to write.
    prov : dict
        Provenance record, printed in the footer.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .evaluate import _footer

    by = {(c, a, p, lv, m): (mean, lo, hi) for c, a, p, lv, m, mean, lo, hi, _ in rows}
    levels = PERTURBATIONS[perturbation][1 if quick else 0]
    labels = list(result)
    fig, axes = plt.subplots(2, len(labels), figsize=(4.2 * len(labels) + 0.6, 6.2), squeeze=False)
    for j, label in enumerate(labels):
        for i, m in enumerate(("survived", "peak_pitch_deg")):
            ax = axes[i, j]
            for a in result[label]["agents"]:
                v = np.array([by[(label, a, perturbation, lv, m)] for lv in levels])
                x = np.arange(len(levels))
                ax.plot(x, v[:, 0], "o-", color=COLORS.get(a), label=a)
                ax.fill_between(x, v[:, 1], v[:, 2], color=COLORS.get(a), alpha=0.15)
            ax.set_xticks(np.arange(len(levels)), [str(lv) for lv in levels])
            ax.set_xlabel(f"{perturbation} ({PERTURBATIONS[perturbation][2]})")
            ax.set_ylabel(METRIC_HEAD[m])
            if m == "peak_pitch_deg":
                ax.set_yscale("log")
            ax.grid(alpha=0.3)
            if i == 0:
                ax.set_title(label)
                ax.set_ylim(-0.05, 1.05)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"robustness: {PERTURBATIONS[perturbation][3]}")
    _footer(fig, prov)
    fig.tight_layout(rect=(0, 0.04, 1, 0.96))
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------ the linear prediction of the delay
#: columns of delay_prediction.csv
PREDICTION_COLUMNS = ("case", "agent", "steps", "radius", "mode", "actuator_model", "periodic")
#: the markers around the prediction's section of robustness.md
PREDICTION_BEGIN, PREDICTION_END = "<!-- delay-prediction", "<!-- /delay-prediction -->"


def delay_prediction(cases, agent_names, max_steps: int, max_orbits: float = 5.0, progress: bool = False) -> list:
    """The linear prediction of the action delay for the linear agents on each case.

    :func:`agents.delay_margin.predict_delay` at 0 to ``max_steps`` steps of delay, each agent made
    by :func:`make_policies` on the case's env as the suite makes it (agents that do not apply to a
    case are left out, as the suite skips them).

    Parameters
    ----------
    cases : list of (str, str)
        ``(scenario, action_mode)`` pairs.
    agent_names : sequence of str
        Agents; the linear ones (pd, lqr, robust) are used.
    max_steps : int
        Largest delay, control steps.
    max_orbits : float
        Episode length of the case's env, orbits.
    progress : bool
        Show a progress bar.

    Returns
    -------
    list of dict
        Rows keyed by :data:`PREDICTION_COLUMNS`.
    """
    import gymnasium as gym
    from tqdm.auto import tqdm

    import twinsat_gym  # noqa: F401 - registers TwinSat-v0

    from .delay_margin import LINEAR_AGENTS, predict_delay

    names = [a for a in agent_names if a in LINEAR_AGENTS]
    rows = []
    with tqdm(total=len(cases) * len(names), desc="delay prediction", unit="agent", disable=not progress,
              leave=False) as bar:
        for sc, mode in cases:
            env = gym.make("TwinSat-v0", **case_env_kwargs(sc, mode, max_orbits, shipped_model(sc, mode)))
            for name in names:
                bar.update(1)
                try:
                    pol = make_policies(name, [env])
                except ValueError:  # the agent does not apply to the case (the suite's note says why)
                    continue
                for p in predict_delay(pol, range(int(max_steps) + 1)):
                    rows.append({"case": f"{sc}:{mode}", "agent": name, "steps": p.steps, "radius": p.radius,
                                 "mode": p.mode, "actuator_model": p.model, "periodic": p.periodic})
    return rows


def survival_from_csv(path) -> dict:
    """The mean survival of the delay cells of a run's ``robustness.csv``.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV.

    Returns
    -------
    dict
        ``(case, agent, delay steps)`` -> mean survival (fraction).
    """
    import csv

    with open(path, newline="") as fh:
        return {(r["case"], r["agent"], int(float(r["level"]))): float(r["mean"]) for r in csv.DictReader(fh)
                if r["perturbation"] == "delay" and r["metric"] == "survived"}


def prediction_section(rows: list, survival: dict, command: str) -> str:
    """The prediction's section of ``robustness.md``.

    Per case and linear agent, the spectral radius at each delay beside the survival of the run.

    Parameters
    ----------
    rows : list of dict
        :func:`delay_prediction` rows.
    survival : dict
        As :func:`survival_from_csv` gives it.
    command : str
        The command that made the prediction, quoted in the section.

    Returns
    -------
    str
        The markdown section.
    """
    steps = sorted({int(r["steps"]) for r in rows})
    txt = [f"{PREDICTION_BEGIN}: made by `{command}` -->", "## Action delay: the linear prediction", "",
           "Spectral radius ρ per control step of each linear agent's sampled closed loop with d steps of action "
           "delay (`agents.delay_margin`: the design's discrete model of the loop with the d queued commands in the "
           "state; on an elliptic orbit the N-th root of the monodromy's over one orbit), beside the measured "
           "survival of the delay cells above (– where the run has no such level). ρ < 1: small deviations decay; "
           "ρ > 1: they grow by ρ per step. \\* marks a radius whose eigenvector moves mostly the tether stretch "
           "(l, l'), the others move mostly the attitude. Left out of the linear loop: the actuator range, the "
           "tension-only tethers, and for the PD the slew limit (its design model is the ideal actuator).", "",
           "| case | agent (actuator model) | " + " | ".join(f"d = {d}" for d in steps) + " |",
           "|---|---|" + "---|" * len(steps)]
    by = {(r["case"], r["agent"], int(r["steps"])): r for r in rows}
    for case, agent in dict.fromkeys((r["case"], r["agent"]) for r in rows):
        cells = []
        for d in steps:
            r = by[(case, agent, d)]
            star = "\\*" if r["mode"] == "stretch" else ""
            surv = survival.get((case, agent, d))
            cells.append(f"{float(r['radius']):.4f}{star} / " + ("–" if surv is None else f"{100 * surv:.0f} %"))
        model = by[(case, agent, steps[0])]["actuator_model"]
        txt.append(f"| {case} | {agent} ({model}) | " + " | ".join(cells) + " |")
    return "\n".join(txt + [PREDICTION_END]) + "\n"


def write_delay_prediction(out, rows: list, prov: dict) -> list:
    """Write ``delay_prediction.csv`` (with its provenance) and the section in ``robustness.md``.

    The section replaces the one ``out/robustness.md`` has, else goes at its end.

    Parameters
    ----------
    out : str or pathlib.Path
        The run's output folder.
    rows : list of dict
        :func:`delay_prediction` rows.
    prov : dict
        Provenance record.

    Returns
    -------
    list of str
        The paths written.
    """
    from twinsat_gym.provenance import write_csv

    csv_path, prov_path = write_csv(os.path.join(out, "delay_prediction.csv"), PREDICTION_COLUMNS,
                                    ([r[c] if c != "radius" else f"{r[c]:.8g}" for c in PREDICTION_COLUMNS]
                                     for r in rows), prov)
    md_path = os.path.join(out, "robustness.md")
    section = prediction_section(rows, survival_from_csv(os.path.join(out, "robustness.csv")), prov["command"])
    with open(md_path) as fh:
        text = fh.read()
    start = text.find(PREDICTION_BEGIN)
    if start >= 0:
        end = text.index(PREDICTION_END, start) + len(PREDICTION_END) + 1
        text = text[:start] + section + text[end:]
    else:
        text = text + "\n" + section
    with open(md_path, "w") as fh:
        fh.write(text)
    return [csv_path, prov_path, md_path]


def run_delay_prediction(args) -> int:
    """``--delay-prediction``: the prediction for the run in ``--out``, from its ``robustness.csv``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options.

    Returns
    -------
    int
        Exit code, 0.
    """
    import csv

    from twinsat_gym.provenance import record

    from .config import equivalent_command

    out = args.out or ("robustness-quick" if args.quick else "robustness")
    path = os.path.join(out, "robustness.csv")
    if not os.path.isfile(path):
        raise ValueError(f"--delay-prediction: {path} does not exist; run the suite with --out {out} first")
    with open(path, newline="") as fh:
        cells = [r for r in csv.DictReader(fh) if r["perturbation"] == "delay"]
    if not cells:
        raise ValueError(f"--delay-prediction: {path} has no delay cells")
    cases = parse_cases(",".join(dict.fromkeys(r["case"] for r in cells)))
    agent_names = [a for a in AGENTS if a in {r["agent"] for r in cells}]
    max_steps = max(int(float(r["level"])) for r in cells)
    prov = record({"equivalent_command": equivalent_command("robustness", args), "from": path,
                   "cases": cases, "agents": agent_names, "max_steps": max_steps})
    rows = delay_prediction(cases, agent_names, max_steps, progress=not args.no_progress)
    files = write_delay_prediction(out, rows, prov)
    print(prediction_section(rows, survival_from_csv(path), prov["command"]))
    print("wrote " + ", ".join(map(str, files)))
    return 0


def run(args) -> int:
    """Run ``twinsat robustness``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`).

    Returns
    -------
    int
        Exit code, 0.
    """
    from twinsat_gym.provenance import jsonable, record, write_csv

    from .config import limit_threads

    limit_threads(1, torch_threads=1)
    if getattr(args, "delay_prediction", False):
        return run_delay_prediction(args)
    quick = bool(args.quick)
    cases = parse_cases(args.cases) if args.cases else (list(CASES[:1]) if quick else list(CASES))
    agent_names = list(check_choices("--agents", args.agents, AGENTS))
    perts = list(check_choices("--perturbations", args.perturbations, tuple(PERTURBATIONS)))
    episodes = args.episodes if args.episodes is not None else (6 if quick else 16)
    if not (isinstance(episodes, int) and 1 <= episodes <= 1000):
        raise ValueError(f"--episodes={episodes!r} is outside the allowed range [1, 1000]")
    max_orbits = args.max_orbits if args.max_orbits is not None else (2.0 if quick else 5.0)
    if not (math.isfinite(max_orbits) and 0.05 <= max_orbits <= 100):
        raise ValueError(f"--max-orbits={max_orbits!r} is outside the allowed range [0.05, 100]")
    out = args.out or ("robustness-quick" if quick else "robustness")
    os.makedirs(out, exist_ok=True)
    t0 = time.perf_counter()
    result = run_suite(cases, agent_names, perts, episodes, args.seed, max_orbits, quick,
                       progress=not args.no_progress)
    from .config import equivalent_command

    prov = record({"equivalent_command": equivalent_command("robustness", args), "cases": cases,
                   "agents": agent_names, "perturbations": perts, "episodes": episodes,
                   "seed": args.seed, "max_orbits": max_orbits, "quick": quick,
                   "levels": {p: PERTURBATIONS[p][1 if quick else 0] for p in perts},
                   "wall_time_s": round(time.perf_counter() - t0, 1)})
    rows = summarize_cells(result, args.seed)
    write_csv(os.path.join(out, "robustness.csv"),
              ["case", "agent", "perturbation", "level", "metric", "mean", "low", "high", "n"],
              ([c, a, p, lv, m, f"{mean:.8g}", f"{lo:.8g}", f"{hi:.8g}", n]
               for c, a, p, lv, m, mean, lo, hi, n in rows), prov)
    md = markdown(result, rows, perts, quick, prov)
    with open(os.path.join(out, "robustness.md"), "w") as fh:
        fh.write(md)
    if "delay" in perts:
        levels = PERTURBATIONS["delay"][1 if quick else 0]
        write_delay_prediction(out, delay_prediction(cases, agent_names, max(levels), max_orbits), prov)
    for p in perts:
        plot(result, rows, p, quick, os.path.join(out, f"{p}.png"), prov)
    js = {"provenance": prov, "headline": headline(result, perts, quick),
          "cases": {label: {"agents": r["agents"], "env_kwargs": r["env_kwargs"], "notes": r["notes"],
                            "model": r["model"],
                            "wall_s": {k: v for k, v in r["wall_s"].items() if k != "mpc_solve_ms"},
                            "mpc_solve_ms_median": (float(np.median(r["wall_s"]["mpc_solve_ms"]))
                                                    if "mpc_solve_ms" in r["wall_s"] else None)}
                    for label, r in result.items()},
          "rows": [dict(zip(("case", "agent", "perturbation", "level", "metric", "mean", "low", "high", "n"), row,
                            strict=True)) for row in rows]}
    with open(os.path.join(out, "robustness.json"), "w") as fh:
        json.dump(jsonable(js), fh, indent=1)
    print("\n".join(js["headline"]))
    print(f"outputs in {out}/ (robustness.md, robustness.csv (+ .provenance.json), robustness.json, "
          f"{', '.join(p + '.png' for p in perts)}) in {time.perf_counter() - t0:.0f} s")
    return 0


__all__ = ["AGENTS", "CASES", "METRICS", "NEUTRAL", "PERTURBATIONS", "PREDICTION_COLUMNS", "case_env_kwargs",
           "cell_metrics", "delay_prediction", "headline", "make_policies", "parse_cases", "play", "prediction_section",
           "run", "run_suite", "shipped_model", "summarize_cells", "survival_from_csv", "wrap",
           "write_delay_prediction"]
