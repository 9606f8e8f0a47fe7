"""``twinsat compare``: the main job -- passive vs model-based agents vs the shipped PPO models, per scenario.

    twinsat compare                 # 100 seeded episodes per agent and scenario, report in ./compare_report
    twinsat compare --quick         # 8 episodes each (a smoke run)

For every shipped PPO model (``agents/models/*.zip``, package data, with its ``.json`` record: scenario, action mode,
env kwargs) passive, the case's model-based agents (:func:`model_based_agents`: PD and LQR, or at real tether
stiffness the attitude hold and the gated tilt agent) and PPO run on the same seeded episodes of that scenario
with that action mode; scenarios in :data:`DEFAULT_CASES` without a shipped model still get the others. Prints a
table per scenario (means; survival with its 95 % bootstrap CI) and writes the report folder:
``summary.md`` (all tables, the command, what each column means), ``summary.csv``, ``summary.json``,
``overview.png`` (survival and peak pitch per agent and scenario) and one subfolder per case with
the full :mod:`agents.evaluate` outputs (table.md, CSVs, JSON, response.png, metrics.png).
"""

from __future__ import annotations

import glob
import json
import os
import time

import numpy as np

from . import models_dir

DESCRIPTION = __doc__.split("\n\n")[0]
#: (scenario, action_mode) evaluated even without a shipped model
DEFAULT_CASES = (("nominal", "length"), ("short-tether", "length"), ("small-offset", "offset"),
                 ("stiff-short-tether", "length"))
#: the model-based agents of the real-stiffness scenarios, where PD and LQR cannot be designed (they raise
#: ``ValueError``; docs/real-tethers.md)
REAL_STIFFNESS_AGENTS = {"stiff-short-tether": ("hold", "gated")}


def model_based_agents(scenario: str) -> tuple:
    """The model-based agents ``twinsat compare`` plays on a scenario.

    Parameters
    ----------
    scenario : str
        A scenario name.

    Returns
    -------
    tuple of str
        ``("pd", "lqr")``, or for a real-stiffness scenario ``("hold", "gated")``.
    """
    return REAL_STIFFNESS_AGENTS.get(scenario, ("pd", "lqr"))


#: the shipped PPO models (``agents/models/``, package data; :func:`agents.models_dir`)
MODELS_DIR = models_dir()


def _shown(path) -> str:
    """``path`` relative to the working directory when it lies below it (as a reader of the summary
    would type it), else as given."""
    rel = os.path.relpath(os.path.abspath(path))
    return path if rel.startswith("..") else rel


def add_arguments(parser) -> None:
    """Add the options of ``twinsat compare`` to a parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("--out", default="compare_report", help="report folder")
    parser.add_argument("--episodes", type=int, default=100, help="seeded episodes per agent and scenario")
    parser.add_argument("--seed", type=int, default=0, help="seed S0: episode i uses seed S0 + i")
    parser.add_argument("--quick", action="store_true", help="8 episodes per agent and scenario (smoke run)")
    parser.add_argument("--models", default=str(MODELS_DIR), help="folder of shipped PPO models (*.zip + *.json)")
    parser.add_argument("--settle-band-deg", type=float, default=0.1, help="settling band on all angles, deg")
    parser.add_argument("--numba-threads", type=int, default=1,
                        help="numba threads of the batched env (1 is fastest on a shared 2-core machine)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def shipped_models(folder) -> list:
    """The shipped models in a folder: every ``*.zip`` with a JSON record.

    Parameters
    ----------
    folder : str or pathlib.Path
        The model folder.

    Returns
    -------
    list of tuple
        ``(scenario, action_mode, path, metadata)`` per model.
    """
    from .ppo import model_metadata

    out = []
    for path in sorted(glob.glob(os.path.join(str(folder), "*.zip"))):
        meta = model_metadata(path)
        ek = meta.get("env_kwargs") or {}
        if "scenario" not in ek:
            continue
        out.append((ek["scenario"], ek.get("action_mode", "length"), path, meta))
    return out


def cases(models_dir) -> list:
    """The comparison cases: one per shipped model plus the default cases without a model.

    Parameters
    ----------
    models_dir : str or pathlib.Path
        The model folder; ``ValueError`` when it is not a folder (a missing model folder is not
        silently skipped).

    Returns
    -------
    list
        The cases, in report order.
    """
    if not os.path.isdir(str(models_dir)):
        raise ValueError(f"--models={str(models_dir)!r} is not a folder of PPO models (*.zip + *.json); the shipped "
                         f"ones are in {MODELS_DIR}")
    found = shipped_models(models_dir)
    out = []
    seen = set()
    for sc, mode, path, meta in found:
        out.append({"scenario": sc, "action_mode": mode, "model": path, "meta": meta})
        seen.add((sc, mode))
    for sc, mode in DEFAULT_CASES:
        if (sc, mode) not in seen:
            out.append({"scenario": sc, "action_mode": mode, "model": None, "meta": {}})
    return out


def plot_overview(all_results: dict, path: str, prov: dict):
    """Bar chart of survival, max abs(alpha1) (deg) and effort per agent and case, with 95 % CIs.

    Parameters
    ----------
    all_results : dict
        Case name -> agent -> result of :func:`agents.evaluate.evaluate_agents`.
    path : str
        The PNG to write.
    prov : dict
        Provenance record, printed in the footer.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .evaluate import COLORS, _footer

    names = list(all_results)
    agents_ = []
    for r in all_results.values():
        for a in r:
            if a not in agents_:
                agents_.append(a)
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
    w = 0.8 / max(len(agents_), 1)
    for k, (metric, lab) in enumerate((("survived", "survival rate"), ("max_alpha1_deg", "max |alpha1| (deg)"),
                                       ("effort", "control effort (RMS command)"))):
        ax = axes[k]
        for j, a in enumerate(agents_):
            xs, ms, lo, hi = [], [], [], []
            for i, nm in enumerate(names):
                if a in all_results[nm]:
                    s = all_results[nm][a]["summary"][metric]
                    xs.append(i + (j - (len(agents_) - 1) / 2) * w)
                    ms.append(s["mean"])
                    lo.append(s["mean"] - s["low"])
                    hi.append(s["high"] - s["mean"])
            ax.bar(xs, ms, w, yerr=[lo, hi], capsize=2, label=a, color=COLORS.get(a.rstrip("0123456789"), None))
        ax.set_xticks(range(len(names)), names, fontsize=7, rotation=10)
        ax.set_title(lab, fontsize=9)
        if metric == "max_alpha1_deg":
            ax.set_yscale("log")
        elif metric == "effort":  # length and offset efforts differ by ~100x; passive is 0
            ax.set_yscale("symlog", linthresh=1e-4)
    axes[0].legend(fontsize=7)
    fig.suptitle("twinsat compare: mean and 95% bootstrap CI", fontsize=10)
    fig.tight_layout(rect=(0, 0.08, 1, 0.95))
    _footer(fig, prov)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run(args) -> int:
    """Run ``twinsat compare``: evaluate every case and write the report.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`).

    Returns
    -------
    int
        Exit code (0 on success).
    """
    from twinsat_gym.provenance import record, write_csv

    from .config import equivalent_command, limit_threads
    from .evaluate import evaluate_agents, markdown_table, terminal_table, write_outputs
    from .metrics import METRIC_INFO, METRICS

    limit_threads(args.numba_threads, torch_threads=1)
    episodes = 8 if args.quick else int(args.episodes)
    if episodes < 1:
        raise ValueError(f"--episodes={args.episodes!r} is outside the allowed range [1, inf)")
    t0 = time.perf_counter()
    todo = cases(args.models)
    os.makedirs(args.out, exist_ok=True)
    all_results, case_info = {}, {}
    for c in todo:
        env_kwargs = {"scenario": c["scenario"], "action_mode": c["action_mode"]}
        for k, v in (c["meta"].get("env_kwargs") or {}).items():
            env_kwargs.setdefault(k, v)
        agents_ = [("passive", "passive", {})] + [(a, a, {}) for a in model_based_agents(c["scenario"])]
        if c["model"]:
            agents_.append(("ppo", "ppo", {"path": c["model"]}))
        name = f"{c['scenario']}-{c['action_mode']}"
        res = evaluate_agents(env_kwargs, agents_, episodes, args.seed, args.settle_band_deg,
                              progress=not args.no_progress, desc=name)
        prov = record({"equivalent_command": equivalent_command("compare", args), "env_kwargs": env_kwargs,
                       "episodes": episodes, "seed": args.seed,
                       "ppo_model": c["model"], "settle_band_deg": args.settle_band_deg})
        write_outputs(res, os.path.join(args.out, name), prov, title=f"{c['scenario']} ({c['action_mode']})")
        all_results[name] = res
        case_info[name] = {"env_kwargs": env_kwargs, "ppo_model": c["model"],
                           "ppo_record": {k: c["meta"].get(k) for k in ("command", "seed", "wall_time_s", "timesteps")}
                           if c["model"] else None}
        print(f"\n== {name}: {episodes} seeded episodes (seeds {args.seed}..{args.seed + episodes - 1})"
              + ("" if c["model"] else "  [no shipped PPO model]"))
        print(terminal_table(res))
    wall = time.perf_counter() - t0
    prov = record({"equivalent_command": equivalent_command("compare", args), "episodes": episodes,
                   "seed": args.seed, "cases": case_info, "wall_time_s": round(wall, 1)})
    lines = [f"<!-- made by: {prov['command']} -->", "# twinsat compare", "",
             f"Command: `{prov['command']}`  ", f"Equivalent: `{prov['equivalent_command']}`  ",
             f"Created: {prov['created_utc']}, git {prov['git_commit']}, "
             f"wall time {wall:.1f} s  ", f"{episodes} seeded episodes per agent and case (seeds {args.seed}.."
             f"{args.seed + episodes - 1}, the same initial conditions for every agent); mean [95% bootstrap CI].", ""]
    for name, res in all_results.items():
        ci = case_info[name]
        lines += [f"## {name}", "", f"env: `{json.dumps(ci['env_kwargs'])}`; PPO model: "
                  f"`{_shown(ci['ppo_model']) if ci['ppo_model'] else 'none shipped'}`", "", markdown_table(res), "",
                  f"![response]({name}/response.png)", ""]
    lines += ["## Columns", ""] + [f"* `{m}`: {METRIC_INFO[m]}" for m in METRICS]
    with open(os.path.join(args.out, "summary.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    write_csv(os.path.join(args.out, "summary.csv"), ["case", "agent", "metric", "mean", "low", "high", "method", "n"],
              ([name, a, m, f"{d['mean']:.8g}", f"{d['low']:.8g}", f"{d['high']:.8g}", d["method"], d["n"]]
               for name, res in all_results.items() for a, r in res.items() for m in METRICS
               for d in (r["summary"][m],)), prov)
    with open(os.path.join(args.out, "summary.json"), "w") as fh:
        json.dump({"provenance": prov, "results": {n: {a: r["summary"] for a, r in res.items()}
                                                   for n, res in all_results.items()}}, fh, indent=2, default=str)
    plot_overview(all_results, os.path.join(args.out, "overview.png"), prov)
    print(f"\nreport: {args.out}/summary.md (+ overview.png and one folder per case); wall time {wall:.1f} s")
    return 0 if np.isfinite(wall) else 1
