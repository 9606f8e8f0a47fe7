"""``twinsat evaluate``: every agent on the same seeded episodes, with bootstrap confidence intervals.

    twinsat evaluate --scenario short-tether --agents passive,pd,lqr,ppo:models/short-tether-length.zip \\
        --episodes 100 --seed 0 --out eval_short

Episode i of every agent starts from the initial condition of ``TwinSatEnv(...).reset(seed=S0 + i)``
(the batched env seeds sub-env i with S0 + i). Metrics per agent (see :mod:`agents.metrics`):
survival rate, max and RMS |alpha1|, |alpha2|, |beta| (deg), settling time (orbits), peak strain,
slack fraction, control effort and actuator travel -- mean and 95 % bootstrap CI (BCa). Outputs
in ``--out``: ``table.md`` (markdown), ``summary.csv`` (mean/low/high per agent and metric),
``episodes.csv`` (every episode's metrics), ``results.json`` (all of it plus the exact command,
configuration and versions), ``response.png`` (the episode with seed S0, all agents overlaid:
pitch angles in degrees vs orbits as in the paper's figures) and ``metrics.png`` (bar chart with
the intervals). Every file records the command that made it.

Across training seeds (``ppo-seeds:DIR``, DIR an ``--out`` folder of ``twinsat train --seeds``):
every seed's model (``best_model.zip``, or ``model.zip`` with ``--seed-model final``) plays the same
seeded episodes; the agent's row reports, per metric, the mean over seeds of the per-seed means
with a 95 % bootstrap interval *over the seeds* (:func:`agents.multiseed.aggregate_seeds`; column
``interval_over`` = ``seeds`` in ``summary.csv``), not over episodes. The per-seed results are in
``table.md`` (second table), ``summary.csv`` and ``episodes.csv`` (agent ``ppo-seeds/s<N>``) and
``results.json`` (``per_seed``).

    twinsat evaluate --scenario nominal --agents passive,lqr,ppo-seeds:runs/nominal-seeds --episodes 100
"""

from __future__ import annotations

import json
import os
import time

import numpy as np

from .metrics import METRIC_INFO, METRICS, episode_metrics, summarize

DESCRIPTION = __doc__.split("\n\n")[0]
TABLE_METRICS = ("survived", "max_alpha1_deg", "max_alpha2_deg", "max_beta_deg", "rms_alpha1_deg", "rms_beta_deg",
                 "settling_orbits", "peak_strain", "slack_fraction", "effort", "travel", "return")
TABLE_HEAD = {"survived": "survival", "max_alpha1_deg": "max|a1| deg", "max_alpha2_deg": "max|a2| deg",
              "max_beta_deg": "max|b| deg", "rms_alpha1_deg": "rms a1 deg", "rms_beta_deg": "rms b deg",
              "settling_orbits": "settle orb", "peak_strain": "peak strain", "slack_fraction": "slack frac",
              "effort": "effort", "travel": "travel/orb", "return": "return"}
COLORS = {"passive": "0.35", "pd": "tab:orange", "lqr": "tab:blue", "ppo": "tab:green"}


def add_arguments(parser) -> None:
    """Add the options of ``twinsat evaluate`` to a parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("--scenario", default="nominal", help="scenario name (twinsat_gym.envs.scenarios.SCENARIOS)")
    parser.add_argument("--action-mode", default=None, choices=("length", "offset", "length+offset"),
                        help="action mode (default: the PPO model's, else length)")
    parser.add_argument("--agents", default="passive,pd,lqr",
                        help="comma-separated: passive, pd, lqr, mpc, robust, gated, hold, ppo:PATH (a model .zip or a "
                        "shipped model name such as ppo:short-tether-length), ppo-seeds:DIR (every seed's model "
                        "of a twinsat train --seeds output folder, aggregated across seeds)")
    parser.add_argument("--seed-model", default="best", choices=("best", "final"),
                        help="for ppo-seeds:DIR: each seed's best_model.zip (best periodic evaluation, as shipped) "
                        "or model.zip (final)")
    parser.add_argument("--episodes", type=int, default=100, help="seeded episodes per agent")
    parser.add_argument("--seed", type=int, default=0, help="seed S0: episode i uses seed S0 + i")
    parser.add_argument("--max-orbits", type=float, default=None, help="episode length (default: the env's, 5)")
    parser.add_argument("--settle-band-deg", type=float, default=0.1, help="settling band on all three angles, deg")
    parser.add_argument("--out", default=None, help="output folder (default: eval_<scenario>)")
    parser.add_argument("--numba-threads", type=int, default=1,
                        help="numba threads of the batched env (1 is fastest on a shared 2-core machine)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def parse_agents(text: str, seed_model: str = "best") -> list:
    """Parse an agent list such as ``passive,pd,lqr,ppo:PATH,ppo-seeds:DIR``.

    ``ppo-seeds:DIR`` expands to one entry per finished seed run in DIR, labelled
    ``ppo-seeds/s<N>`` (``ppo-seeds<k>/s<N>`` when several such groups are given); notes about
    skipped or failed seeds are printed.

    Parameters
    ----------
    text : str
        Comma-separated agent names, ``name:argument`` where the agent takes a path.
    seed_model : str
        For ``ppo-seeds``: each seed's ``best_model.zip`` (``"best"``) or ``model.zip``
        (``"final"``).

    Returns
    -------
    list of tuple
        ``(label, name, kwargs)`` per agent, for :func:`agents.make`.
    """
    from .multiseed import find_seed_models

    toks = [t.strip() for t in str(text).split(",") if t.strip()]
    n_groups = sum(1 for t in toks if t.startswith("ppo-seeds:"))
    out = []
    k_group = 0
    for tok in toks:
        if tok.startswith("ppo-seeds:"):
            if len(tok) == len("ppo-seeds:"):
                raise ValueError("--agents: ppo-seeds: needs a directory, e.g. ppo-seeds:runs/nominal-seeds")
            try:
                models, notes = find_seed_models(tok[len("ppo-seeds:"):], which=seed_model)
            except ValueError as e:
                raise ValueError(f"--agents: {e}") from None
            group = "ppo-seeds" if n_groups == 1 else f"ppo-seeds{k_group}"
            k_group += 1
            for note in notes:
                print(f"note: {tok}: {note}")
            for sd, path in models:
                out.append((f"{group}/s{sd}", "ppo", {"path": path}))
        elif tok in ("passive", "pd", "lqr", "mpc", "robust", "gated", "hold"):
            out.append((tok, tok, {}))
        elif tok.startswith("ppo:") and len(tok) > 4:
            from .ppo import resolve_model_path

            try:
                path = resolve_model_path(tok[4:])
            except ValueError as e:
                raise ValueError(f"--agents: {e}") from None
            out.append(("ppo", "ppo", {"path": path}))
        else:
            raise ValueError(f"--agents: {tok!r} is not one of passive, pd, lqr, mpc, robust, gated, hold, ppo:PATH, "
                             "ppo-seeds:DIR")
    if not out:
        raise ValueError("--agents: give at least one agent")
    labels = [a[0] for a in out]
    for lab in set(labels):  # several PPO models: number them
        if labels.count(lab) > 1:
            k = 0
            for i, a in enumerate(out):
                if a[0] == lab:
                    out[i] = (f"{lab}{k}", a[1], a[2])
                    k += 1
    return out


def resolve_env_kwargs(scenario: str, action_mode: str | None, agents: list, max_orbits=None) -> dict:
    """Env keyword arguments of the evaluation.

    Parameters
    ----------
    scenario : str
        Scenario name.
    action_mode : str or None
        Action mode; None: the PPO model's training mode, else ``"length"``.
    agents : list
        The parsed agents (:func:`parse_agents`); a PPO model's other training env arguments are
        used too.
    max_orbits : float, optional
        Episode length, orbits (default the scenario's).

    Returns
    -------
    dict
        Keyword arguments of ``TwinSat-v0``.
    """
    from .ppo import model_metadata

    kw = {"scenario": scenario}
    for _, name, akw in agents:
        if name == "ppo":
            meta = model_metadata(akw["path"]).get("env_kwargs", {})
            if meta.get("scenario") not in (None, scenario) and not str(meta.get("scenario")).startswith(scenario):
                print(f"note: PPO model {akw['path']} was trained on scenario {meta.get('scenario')!r}, "
                      f"evaluated on {scenario!r}")
            for k, v in meta.items():
                if k == "scenario":
                    continue
                if k == "action_mode" and action_mode is not None and v != action_mode:
                    raise ValueError(f"--action-mode={action_mode!r} differs from the PPO model's action_mode={v!r}")
                if k in kw and kw[k] != v:
                    raise ValueError(f"PPO models disagree on env kwarg {k}: {kw[k]!r} vs {v!r}")
                kw[k] = v
    if action_mode is not None:
        kw["action_mode"] = action_mode
    kw.setdefault("action_mode", "length")
    if max_orbits is not None:
        kw["max_orbits"] = max_orbits
    return kw


def evaluate_agents(env_kwargs: dict, agents: list, episodes: int, seed: int, settle_band_deg: float = 0.1,
                    progress: bool = True, desc: str = "") -> dict:
    """Run every agent on the same ``episodes`` seeded episodes (seeds ``seed`` .. ``seed + episodes - 1``).

    Parameters
    ----------
    env_kwargs : dict
        Keyword arguments of ``TwinSat-v0``.
    agents : list
        ``(label, name, kwargs)`` entries (:func:`parse_agents`).
    episodes : int
        Episodes per agent (>= 1).
    seed : int
        Seed of the first episode.
    settle_band_deg : float
        Settling band on all angles, deg.
    progress : bool
        Show a progress bar.
    desc : str
        Label of the progress bar.

    Returns
    -------
    dict
        Agent label -> ``{"episodes", "metrics", "summary", "wall_s"}`` (wall time in s).
    """
    from tqdm.auto import tqdm

    from twinsat_gym.envs.vector_env import TwinSatVectorEnv

    from . import make
    from .rollout import run_episodes

    if not (isinstance(episodes, int) and episodes >= 1):
        raise ValueError(f"episodes={episodes!r} is outside the allowed range [1, inf)")
    results = {}
    venv = TwinSatVectorEnv(episodes, **env_kwargs)
    total = len(agents) * venv.max_steps
    with tqdm(total=total, desc=desc or "evaluate", unit="step", disable=not progress, leave=False) as bar:
        for label, name, akw in agents:
            bar.set_postfix_str(label)
            t0 = time.perf_counter()
            policy = make(name, venv, **akw)
            ep = run_episodes(policy, venv, seed, progress=bar)
            met = episode_metrics(ep, settle_band_deg)
            results[label] = {"episodes": ep, "metrics": met, "summary": summarize(met, seed=seed),
                              "wall_s": time.perf_counter() - t0, "agent": name, "kwargs": akw}
    return results


def _fmt(s: dict, key: str) -> str:
    d = s[key]
    if key == "survived":
        return f"{100 * d['mean']:.0f}% [{100 * d['low']:.0f}, {100 * d['high']:.0f}]"
    if key == "peak_strain":
        return f"{d['mean']:.2e} [{d['low']:.2e}, {d['high']:.2e}]"
    return f"{d['mean']:.3g} [{d['low']:.3g}, {d['high']:.3g}]"


def _row_label(label: str, r: dict) -> str:
    return f"{label} ({len(r['seeds'])} seeds)" if "per_seed" in r else label


def markdown_table(results: dict, metrics=TABLE_METRICS) -> str:
    """Markdown table: one row per agent, ``mean [95 % CI]`` per metric.

    Parameters
    ----------
    results : dict
        Agent label -> result of :func:`evaluate_agents` (seed groups combined by
        :func:`agents.multiseed.combine_seed_groups`).
    metrics : sequence of str
        Metric names (:data:`agents.metrics.METRICS`), one column each.

    Returns
    -------
    str
        The table; for a seed group, the mean over seeds and the interval across seeds.
    """
    head = "| agent | " + " | ".join(TABLE_HEAD.get(m, m) for m in metrics) + " |"
    sep = "|---|" + "---|" * len(metrics)
    rows = [head, sep]
    for label, r in results.items():
        rows.append(f"| {_row_label(label, r)} | " + " | ".join(_fmt(r["summary"], m) for m in metrics) + " |")
    return "\n".join(rows)


def per_seed_table(results: dict, metrics=TABLE_METRICS) -> str:
    """Markdown table of every seed of every seed group (per-seed mean [95 % CI over episodes]).

    Parameters
    ----------
    results : dict
        Agent label -> result of :func:`evaluate_agents` (seed groups combined by
        :func:`agents.multiseed.combine_seed_groups`).
    metrics : sequence of str
        Metric names, one column each.

    Returns
    -------
    str
        The table, or ``""`` without seed groups.
    """
    sub = {f"{g}/s{s}": pr for g, r in results.items() for s, pr in r.get("per_seed", {}).items()}
    return markdown_table(sub, metrics) if sub else ""


def terminal_table(results: dict, metrics=("survived", "max_alpha1_deg", "max_beta_deg", "settling_orbits",
                                          "effort", "slack_fraction", "return")) -> str:
    """Compact fixed-width table of the means (and the survival CI) for the terminal.

    Parameters
    ----------
    results : dict
        Agent label -> result of :func:`evaluate_agents` (seed groups combined by
        :func:`agents.multiseed.combine_seed_groups`).
    metrics : sequence of str
        Metric names, one column each.

    Returns
    -------
    str
        The table.
    """
    cols = ["agent"] + [TABLE_HEAD.get(m, m) for m in metrics]
    w0 = max([14] + [len(_row_label(label, r)) for label, r in results.items()])
    lines = ["  ".join(f"{c:>{w0 if i == 0 else 14}s}" for i, c in enumerate(cols))]
    for label, r in results.items():
        s = r["summary"]
        vals = [_row_label(label, r)]
        for m in metrics:
            d = s[m]
            if m == "survived":
                vals.append(f"{100 * d['mean']:.0f}% [{100 * d['low']:.0f},{100 * d['high']:.0f}]")
            else:
                vals.append(f"{d['mean']:.3g}")
        lines.append("  ".join(f"{v:>{w0 if i == 0 else 14}s}" for i, v in enumerate(vals)))
    return "\n".join(lines)


def _footer(fig, prov: dict):
    from twinsat_gym.provenance import header_lines

    keep = ("command", "equivalent_command", "git", "env_kwargs", "created")
    lines = [ln for ln in header_lines(prov) if ln.startswith(keep)]
    fig.text(0.01, 0.005, "\n".join(lines)[:600], fontsize=5.5, va="bottom", family="monospace", color="0.3")


def plot_response(results: dict, path: str, prov: dict, index: int = 0, title: str = ""):
    """Paper-style response: alpha1, alpha2, beta (deg) against orbits, one episode per agent.

    Parameters
    ----------
    results : dict
        Agent label -> result of :func:`evaluate_agents` (seed groups combined by
        :func:`agents.multiseed.combine_seed_groups`).
    path : str
        The PNG to write.
    prov : dict
        Provenance record, printed in the footer.
    index : int
        Which episode.
    title : str
        Figure title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(7.0, 7.0), sharex=True)
    for label, r in results.items():
        ep = r["episodes"]
        L = int(ep.length[index])
        orbits = ep.theta[: L + 1] / (2 * np.pi)
        for j, ax in enumerate(axes):
            ax.plot(orbits, np.degrees(ep.state[: L + 1, index, j]), lw=1.0,
                    color=COLORS.get(r["agent"], None),
                    label=r.get("plot_label", label) + ("" if not ep.terminated[index] else f" ({ep.reason[index]})"))
    for ax, nm in zip(axes, (r"$\alpha_1$ (deg)", r"$\alpha_2$ (deg)", r"$\beta$ (deg)"), strict=True):
        ax.set_ylabel(nm)
        ax.grid(alpha=0.3)
        ax.axhline(0.0, color="k", lw=0.5)
    axes[-1].set_xlabel("orbits")
    axes[0].legend(fontsize=7, loc="upper right")
    ep0 = next(iter(results.values()))["episodes"]
    axes[0].set_title(f"{title}  (episode seed {int(ep0.seeds[index])})", fontsize=9)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    _footer(fig, prov)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_metrics(results: dict, path: str, prov: dict, title: str = "",
                 metrics=("survived", "max_alpha1_deg", "max_beta_deg", "rms_alpha1_deg", "settling_orbits",
                          "slack_fraction", "effort", "travel")):
    """Bar chart of metric means with their 95 % bootstrap intervals, one panel per metric.

    Parameters
    ----------
    results : dict
        Agent label -> result of :func:`evaluate_agents` (seed groups combined by
        :func:`agents.multiseed.combine_seed_groups`).
    path : str
        The PNG to write.
    prov : dict
        Provenance record, printed in the footer.
    title : str
        Figure title.
    metrics : sequence of str
        Metric names, one panel each.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(metrics)
    ncol = 4
    nrow = (n + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.0 * ncol, 2.6 * nrow))
    axes = np.atleast_1d(axes).ravel()
    labels = list(results)
    for ax, m in zip(axes, metrics, strict=False):
        mean = np.array([results[a]["summary"][m]["mean"] for a in labels])
        lo = np.array([results[a]["summary"][m]["low"] for a in labels])
        hi = np.array([results[a]["summary"][m]["high"] for a in labels])
        ax.bar(range(len(labels)), mean, yerr=[mean - lo, hi - mean], capsize=3,
               color=[COLORS.get(results[a]["agent"], "0.6") for a in labels])
        ax.set_xticks(range(len(labels)), [_row_label(a, results[a]) for a in labels], fontsize=7)
        ax.set_title(METRIC_INFO[m], fontsize=7)
        ax.tick_params(labelsize=7)
    for ax in axes[n:]:
        ax.axis("off")
    across = any("per_seed" in r for r in results.values())
    fig.suptitle(title + " -- mean and 95% bootstrap CI" + (" (over episodes; seed groups: over seeds)" if across
                                                             else ""), fontsize=9)
    fig.tight_layout(rect=(0, 0.07, 1, 0.96))
    _footer(fig, prov)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_outputs(results: dict, out: str, prov: dict, title: str = "") -> dict:
    """Write the evaluation report to a folder.

    ``table.md``, ``summary.csv`` and ``episodes.csv`` (plain CSVs, each with its
    ``.provenance.json``), ``results.json``, ``response.png`` and ``metrics.png``.

    Parameters
    ----------
    results : dict
        Agent label -> result of :func:`evaluate_agents` (seed groups combined by
        :func:`agents.multiseed.combine_seed_groups`).
    out : str
        The report folder.
    prov : dict
        Provenance record of the run.
    title : str
        Report title.

    Returns
    -------
    dict
        The content of ``results.json``.
    """
    from twinsat_gym.provenance import write_csv

    from .multiseed import interval_note

    os.makedirs(out, exist_ok=True)
    md = markdown_table(results)
    groups = {label: r for label, r in results.items() if "per_seed" in r}
    seed_txt = ""
    for label, r in groups.items():
        note = interval_note(len(r["seeds"]))
        seed_txt += (f"\n\n`{label}`: {len(r['seeds'])} training seeds {r['seeds']} of `{r['directory']}` "
                     f"({r['seed_model']} model of each), all on the same episodes: mean over seeds of the per-seed "
                     "means, 95% bootstrap CI **across seeds**" + (f" ({note})" if note else "") + ".")
    if groups:
        seed_txt += "\n\nPer seed (mean [95% bootstrap CI over episodes]):\n\n" + per_seed_table(results)
    with open(os.path.join(out, "table.md"), "w") as fh:
        fh.write(f"<!-- made by: {prov['command']} -->\n\n## {title}\n\n"
                 f"{next(iter(results.values()))['episodes'].n} seeded episodes per agent; mean [95% bootstrap CI]\n\n"
                 f"{md}{seed_txt}\n\nCommand: `{prov['command']}`  \n"
                 f"Equivalent: `{prov.get('equivalent_command')}`  \nEnv: `{json.dumps(prov.get('env_kwargs'))}`\n")

    def _flat():
        """(label, result, interval_over) for every agent and every seed of a group."""
        for label, r in results.items():
            yield label, r, "seeds" if "per_seed" in r else "episodes"
            for s, pr in r.get("per_seed", {}).items():
                yield f"{label}/s{s}", pr, "episodes"

    write_csv(os.path.join(out, "summary.csv"),
              ["agent", "metric", "mean", "low", "high", "method", "n", "interval_over"],
              ([label, m, f"{r['summary'][m]['mean']:.8g}", f"{r['summary'][m]['low']:.8g}",
                f"{r['summary'][m]['high']:.8g}", r["summary"][m]["method"], r["summary"][m]["n"], over]
               for label, r, over in _flat() for m in METRICS), prov)

    def _episode_rows():
        for label, r, over in _flat():
            if over == "seeds":  # the group's episodes are those of its seeds, written per seed
                continue
            ep = r["episodes"]
            for i in range(ep.n):
                yield [label, int(ep.seeds[i]), ep.reason[i], *(f"{r['metrics'][m][i]:.8g}" for m in METRICS)]

    write_csv(os.path.join(out, "episodes.csv"), ["agent", "seed", "termination_reason", *METRICS], _episode_rows(),
              prov)

    def _reasons(r):
        eps = [pr["episodes"] for pr in r["per_seed"].values()] if "per_seed" in r else [r["episodes"]]
        txt = np.concatenate([e.reason[e.terminated].astype(str) for e in eps])
        return {k: int(v) for k, v in zip(*np.unique(txt, return_counts=True), strict=True)}

    def _entry(r):
        e = {"agent": r["agent"], "kwargs": r["kwargs"], "wall_s": round(r["wall_s"], 3), "summary": r["summary"],
             "termination_reasons": _reasons(r)}
        if "per_seed" in r:
            e.update({"interval_over": "seeds", "directory": r["directory"], "seed_model": r["seed_model"],
                      "seeds": r["seeds"], "note": interval_note(len(r["seeds"])),
                      "per_seed": {int(s): _entry(pr) for s, pr in r["per_seed"].items()}})
        return e

    js = {"provenance": prov, "title": title, "agents": {label: _entry(r) for label, r in results.items()}}
    with open(os.path.join(out, "results.json"), "w") as fh:
        json.dump(js, fh, indent=2, default=str)
    plot_response(results, os.path.join(out, "response.png"), prov, title=title)
    plot_metrics(results, os.path.join(out, "metrics.png"), prov, title=title)
    return js


def run(args) -> int:
    """Run ``twinsat evaluate``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`).

    Returns
    -------
    int
        Exit code, 0.
    """
    from twinsat_gym.provenance import record

    from .config import limit_threads

    limit_threads(args.numba_threads, torch_threads=1)
    agents = parse_agents(args.agents, seed_model=args.seed_model)
    if args.episodes < 1:
        raise ValueError(f"--episodes={args.episodes!r} is outside the allowed range [1, inf)")
    env_kwargs = resolve_env_kwargs(args.scenario, args.action_mode, agents, args.max_orbits)
    out = args.out or f"eval_{args.scenario}"
    t0 = time.perf_counter()
    results = evaluate_agents(env_kwargs, agents, args.episodes, args.seed, args.settle_band_deg,
                              progress=not args.no_progress, desc=args.scenario)
    from .multiseed import combine_seed_groups

    results = combine_seed_groups(results, seed=args.seed, seed_model=args.seed_model)
    from .config import equivalent_command

    prov = record({"equivalent_command": equivalent_command("evaluate", args), "env_kwargs": env_kwargs,
                   "episodes": args.episodes, "seed": args.seed,
                   "settle_band_deg": args.settle_band_deg, "agents": args.agents,
                   "wall_time_s": round(time.perf_counter() - t0, 2)})
    title = f"{args.scenario} ({env_kwargs['action_mode']})"
    write_outputs(results, out, prov, title=title)
    print(f"{title}: {args.episodes} seeded episodes (seeds {args.seed}..{args.seed + args.episodes - 1})")
    print(terminal_table(results))
    print(f"outputs in {out}/ (table.md, summary.csv, episodes.csv (+ .provenance.json), results.json, response.png, "
          "metrics.png)")
    return 0
