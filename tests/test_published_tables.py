"""Every table of the README and the docs that quotes stored results is recomputed here from the
stored outputs under ``docs/results/`` (the SQLite stores opened read-only, the CSVs and JSON the
commands wrote) and must match the page character for character. The tables that code generates
without a store (docs/environment.md's scenario and random-policy tables) are recomputed by that
code and compared row by row.

A published table sits between two marker lines, ``<!-- NAME: where its data comes from -->`` and
``<!-- /NAME -->``. When the data changes (a command rewrote its output under ``docs/results/``),
``python tests/test_published_tables.py --write`` rewrites the tables in the pages from it.
"""

from __future__ import annotations

import csv
import json
import re
import sqlite3
import sys
from pathlib import Path
from statistics import median

import pytest

from twinsat_gym.reproduction.elliptic import critical_eccentricity_text

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
TARGET_SURVIVAL = 0.95  # the RL benchmark's target: 95 % of the evaluation episodes survive
#: the RL benchmark's cases in the order of its design
RL_CASES = ("short-tether", "soft-tether", "small-offset", "lt0-1.9", "ahat-0.025", "nominal", "short-tether-dr",
            "soft-tether-dr", "small-offset-dr", "eccentric", "stiff-short-tether", "stiff-nominal", "dyneema-pair")


# ----------------------------------------------------------------------------------- the pages
def block(text: str, name: str) -> str:
    """The lines between ``<!-- name...-->`` and ``<!-- /name -->`` (exclusive), one newline each."""
    m = re.search(rf"^<!-- {re.escape(name)}(?::[^\n]*)? -->\n(.*?)^<!-- /{re.escape(name)} -->$", text,
                  re.S | re.M)
    if m is None:
        raise AssertionError(f"no <!-- {name} --> ... <!-- /{name} --> block")
    return m.group(1)


def replace_block(text: str, name: str, body: str) -> str:
    old = block(text, name)
    head = re.search(rf"^<!-- {re.escape(name)}(?::[^\n]*)? -->\n", text, re.M)
    start = head.end()
    assert text[start:start + len(old)] == old
    return text[:start] + body + text[start + len(old):]


# ------------------------------------------------------------------------------------ the data
def read_store(path: Path) -> list[dict]:
    """The ``tasks`` rows of a sweep store, opened read-only: metrics (JSON) plus finish time."""
    con = sqlite3.connect(path.resolve().as_uri() + "?mode=ro", uri=True)
    try:
        rows = con.execute("SELECT status, metrics, finished_at FROM tasks ORDER BY idx").fetchall()
    finally:
        con.close()
    out = []
    for status, metrics, finished in rows:
        assert status == "ok", f"{path}: a failed run is stored"
        out.append({**json.loads(metrics), "finished_at": finished})
    return out


def rl_runs(folder: str) -> dict:
    """(algo, case) -> runs sorted by seed, from every ``results-<algo>.sqlite`` of the folder."""
    groups: dict = {}
    for path in sorted((RESULTS / folder).glob("results-*.sqlite")):
        for r in read_store(path):
            groups.setdefault((r["algo"], r["case"]), []).append(r)
    return {k: sorted(v, key=lambda r: r["seed"]) for k, v in groups.items()}


def read_json(rel: str):
    return json.loads((RESULTS / rel).read_text())


def read_csv(rel: str) -> list[dict]:
    with open(RESULTS / rel, newline="") as fh:
        return list(csv.DictReader(fh))


def pct(x: float) -> str:
    return f"{100 * x:.0f} %"


def sig2(x: float) -> str:
    """Two significant digits, trailing zeros kept (0.070, 0.0053, 0.90); 0 stays 0."""
    return "0" if x == 0 else f"{x:#.2g}".rstrip(".")


def steps_k(n: float) -> str:
    return f"{n / 1e6:g} M" if n >= 1e6 else f"{n / 1e3:.0f} k"


# --------------------------------------------------------------------------- README: compare
COMPARE_CASES = {  # case folder of the compare report -> the README's label and the agents it plays
    "nominal-length": ("nominal, length (stable)", ("passive", "pd", "lqr", "ppo")),
    "short-tether-length": ("short-tether l_t0 = 1.8, length (unstable)", ("passive", "pd", "lqr", "ppo")),
    "small-offset-offset": ("small-offset â = 0.02, offset (unstable)", ("passive", "pd", "lqr", "ppo")),
    "stiff-short-tether-length": ("stiff-short-tether C = 1e8, l_t0 = 1.8, length (unstable)",
                                  ("passive", "hold", "gated", "ppo")),
}
COMPARE_AGENTS = {"ppo": "ppo (from scratch)"}  # the README's name of an agent, where it differs


def compare_table() -> str:
    rows = read_csv("compare/summary.csv")
    val = {(r["case"], r["agent"], r["metric"]): float(r["mean"]) for r in rows}
    lines = ["| scenario (passive stability) | agent | survival | max \\|α1\\| (deg) | settling (orbits) | "
             "effort (RMS command) | return |", "|---|---|---|---|---|---|---|"]
    for case, (label, agents_) in COMPARE_CASES.items():
        for i, agent in enumerate(agents_):
            name = COMPARE_AGENTS.get(agent, agent)
            def v(metric, agent=agent, case=case):
                return val[(case, agent, metric)]
            survived = v("survived")
            if survived == 0:
                peak, settle = "tumbles", "–"
            else:
                peak = f"{v('max_alpha1_deg'):.2f}"
                horizon = v("episode_orbits")
                settle = f"never ({horizon:.3g})" if v("settling_orbits") >= horizon else f"{v('settling_orbits'):.1f}"
            lines.append(f"| {label if i == 0 else ''}".rstrip() + f" | {name} | {pct(survived)} | {peak} | {settle} | "
                         f"{sig2(v('effort'))} | {v('return'):.0f} |")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------ docs/rl.md: the runs
def normalized(ret: float, base: dict) -> float:
    """0 = passive, 1 = the case's reference agent (the LQR; recorded as ``reference`` where it is another)."""
    lo, hi = base["passive"]["return"], base[base.get("reference", "lqr")]["return"]
    return (ret - lo) / (hi - lo)


def span(values, fmt) -> str:
    lo, hi = min(values), max(values)
    return fmt(lo) if fmt(lo) == fmt(hi) else f"{fmt(lo)}-{fmt(hi)}"


def rl_table(folder: str) -> str:
    """Per algorithm and case, from the stored runs: how many seeds reached 95 % survival (at some
    evaluation / at the final one), the median steps to get there, the means over seeds of the final
    survival, peak pitch and normalized score, and the range over seeds of the final RMS action and
    of the fraction of steps with a slack tether."""
    base = read_json(f"{folder}/baselines.json")
    lines = ["| algorithm | case | budget | seeds reaching 95 % survival (any eval / final) | median steps to 95 % | "
             "final survival | peak pitch (deg): agent (passive, LQR) | normalized score | RMS action | "
             "tether slack |", "|---|---|---|---|---|---|---|---|---|---|"]
    for (algo, case), runs in sorted(rl_runs(folder).items(), key=lambda kv: (kv[0][0], RL_CASES.index(kv[0][1]))):
        n = len(runs)
        reached = [r["steps_to_target"] for r in runs if r["steps_to_target"] is not None]
        final_ok = sum(r["final"]["survival"] >= TARGET_SURVIVAL for r in runs)
        med = median(reached) if reached else None
        med_s = "–" if med is None else ("0 (from the start)" if med == 0 else steps_k(med))
        fin = [r["final"] for r in runs]
        survival, pitch = (sum(f[key] for f in fin) / n for key in ("survival", "peak_pitch_deg"))
        score = sum(normalized(f["return"], base[case]) for f in fin) / n
        b = base[case]
        peak = f"{pitch:.2f} ({b['passive']['peak_pitch_deg']:.2f}, {b['lqr']['peak_pitch_deg']:.2f})"
        slack = span([f["slack_fraction"] for f in fin], lambda x: f"{100 * x:.1f}")
        effort = span([f["effort"] for f in fin], lambda x: f"{x:.2f}")
        lines.append(f"| {algo.upper()} | {case} | {steps_k(runs[0]['budget'])} | "
                     f"{len(reached)}/{n} / {final_ok}/{n} | {med_s} | {pct(survival)} | {peak} | {score:.2f} | "
                     f"{effort} | {slack} % |")
    return "\n".join(lines) + "\n"


def rl_aggregate_table(folder: str, ref: str = "LQR") -> str:
    """rliable's aggregates as the benchmark's report computed them (``rl_benchmark.json``: the
    stratified bootstrap is not recomputed here) with the seeds and cases they cover; ``ref`` names
    the reference agent (score 1)."""
    rl = read_json(f"{folder}/rl_benchmark.json")["rliable"]
    ci = lambda x, c: f"{x:.3f} [{c[0]:.3f}, {c[1]:.3f}]"  # noqa: E731
    lines = [f"| algorithm | cases x seeds | IQM | optimality gap (to {'the ' if ref == 'LQR' else ''}{ref}) | "
             f"P(algorithm > {ref}) |",
             "|---|---|---|---|---|"]
    for algo, a in rl["aggregates"].items():
        lines.append(f"| {algo.upper()} | {len(a['cases'])} x {len(a['seeds'])} | {ci(a['iqm'], a['iqm_ci'])} | "
                     f"{ci(a['optimality_gap'], a['optimality_gap_ci'])} | {ci(a['p_over_lqr'], a['p_over_lqr_ci'])} |")
    for key, p in rl["probability_of_improvement"].items():
        x, y = key.split(">")
        lines.append(f"| P({x.upper()} > {y.upper()}) | {len(p['cases'])} x {len(p['seeds'])} (shared) | | | "
                     f"{ci(p['p'], p['ci'])} |")
    return "\n".join(lines) + "\n"


def rl_real_table(folder: str = "rl-benchmark-real") -> str:
    """The real-stiffness study, per case: passive and the reference agent (``baselines.json``, the
    32 evaluation episodes) and each algorithm's final evaluations on the same episodes (the
    stores; survival, peak pitch and mean peak tension averaged over seeds, the largest peak
    tension over seeds and episodes), against the rated tension, with the tether_break
    terminations, the seeds at 95 % survival and the normalized score (0 passive, 1 reference)."""
    base = read_json(f"{folder}/baselines.json")
    runs = rl_runs(folder)
    lines = ["| case | agent | seeds | final survival | peak pitch (deg) | peak tension, mean / max | rated tension | "
             "max / rated | tether_break | seeds at 95 % (any eval / final) | normalized score |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for case in [c for c in RL_CASES if c in base]:
        b = base[case]
        ref = b["reference"]
        rated = b["passive"]["rated_tension"]
        entries = [("passive", None, [b["passive"]]), (ref, None, [b[ref]])]
        entries += [(algo.upper(), rs, [r["final"] for r in rs]) for (algo, c), rs in sorted(runs.items()) if c == case]
        for name, rs, fin in entries:
            n = len(fin)
            top = max(f["max_peak_tension"] for f in fin)
            seeds = "-" if rs is None else str(n)
            reached = "-" if rs is None else (f"{sum(r['steps_to_target'] is not None for r in rs)}/{n} / "
                                              f"{sum(f['survival'] >= TARGET_SURVIVAL for f in fin)}/{n}")
            score = sum(normalized(f["return"], b) for f in fin) / n
            lines.append(f"| {case} | {name} | {seeds} | {pct(sum(f['survival'] for f in fin) / n)} | "
                         f"{sum(f['peak_pitch_deg'] for f in fin) / n:.2f} | "
                         f"{sum(f['peak_tension'] for f in fin) / n:.0f} / {top:.0f} | {rated:.3g} | "
                         f"{top / rated:.1e} | {pct(sum(f['tether_break'] for f in fin) / n)} | {reached} | "
                         f"{score:.2f} |")
    return "\n".join(lines) + "\n"


REAL_CASE_LABELS = {"stiff-short-tether": "C = 1e8, l_t0 = 1.8 (unstable)",
                    "stiff-nominal": "C = 1e8, l_t0 = 5 (stable)",
                    "dyneema-pair": "Dyneema preset, C = 2.7e8 (stable)"}


def readme_real_table(folder: str = "rl-benchmark-real") -> str:
    """The README's short form of :func:`rl_real_table`: per case, passive, the reference and the two
    algorithms' final models (means over seeds) with survival, peak pitch and the largest tension
    over the rated one."""
    base = read_json(f"{folder}/baselines.json")
    runs = rl_runs(folder)
    lines = ["| real tethers, length control | agent | survival | peak pitch (deg) | largest tension / rated |",
             "|---|---|---|---|---|"]
    for case in [c for c in RL_CASES if c in base]:
        b = base[case]
        ref = b["reference"]
        rated = b["passive"]["rated_tension"]
        entries = [("passive", [b["passive"]]), (ref, [b[ref]])]
        entries += [(f"{algo.upper()} from scratch ({len(rs)} seeds)", [r["final"] for r in rs])
                    for (algo, c), rs in sorted(runs.items()) if c == case]
        for i, (name, fin) in enumerate(entries):
            n = len(fin)
            top = max(f["max_peak_tension"] for f in fin)
            label = REAL_CASE_LABELS.get(case, case) if i == 0 else ""
            lines.append(f"| {label} | {name} | {pct(sum(f['survival'] for f in fin) / n)} | "
                         f"{sum(f['peak_pitch_deg'] for f in fin) / n:.2f} | {top / rated:.1e} |")
    return "\n".join(lines) + "\n"


def rl_real_cost_table(folder: str = "rl-benchmark-real") -> str:
    """Wall time per run of the real-stiffness study, from its stores, per algorithm and case."""
    lines = ["| algorithm | case | budget | runs | wall time per run, s (min / median / max) |",
             "|---|---|---|---|---|"]
    for (algo, case), rs in sorted(rl_runs(folder).items(), key=lambda kv: (kv[0][0], RL_CASES.index(kv[0][1]))):
        w = [r["wall_time_s"] for r in rs]
        lines.append(f"| {algo.upper()} | {case} | {steps_k(rs[0]['budget'])} | {len(w)} | "
                     f"{min(w):.0f} / {median(w):.0f} / {max(w):.0f} |")
    return "\n".join(lines) + "\n"


#: the machine each day's runs ran on (the stores record the time, not the CPU; the reports of
#: 2026-12-18 name an AMD EPYC, the earlier runs ran on an Intel Xeon)
MACHINE_BY_DAY = {"2026-12-16": "Intel Xeon", "2026-12-17": "Intel Xeon", "2026-12-18": "AMD EPYC"}


def rl_cost_table(folders=("rl-benchmark", "rl-benchmark-elliptic")) -> str:
    """Wall time per run from the stores, per algorithm, budget and machine (by finish date)."""
    groups: dict = {}
    for folder in folders:
        for (algo, case), runs in rl_runs(folder).items():
            for r in runs:
                day = r["finished_at"][:10]
                kind = "eccentric" if case == "eccentric" else ("randomized" if case.endswith("-dr") else "fixed")
                groups.setdefault((algo, r["budget"], kind, MACHINE_BY_DAY[day]), []).append((day, r["wall_time_s"]))
    lines = ["| algorithm | budget | cases | machine (runs finished) | runs | "
             "wall time per run, s (min / median / max) |", "|---|---|---|---|---|---|"]
    for (algo, budget, kind, machine), rows in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][2], kv[1][0][0])):
        days = sorted({d for d, _ in rows})
        when = days[0] if len(days) == 1 else f"{days[0]} to {days[-1][5:]}"
        w = [t for _, t in rows]
        lines.append(f"| {algo.upper()} | {steps_k(budget)} | {kind} | {machine} ({when}) | {len(w)} | "
                     f"{min(w):.0f} / {median(w):.0f} / {max(w):.0f} |")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------- docs/baselines.md: robustness
ROBUSTNESS_AGENTS = ("passive", "pd", "lqr", "mpc", "robust", "ppo")
PERTURBATIONS = ("noise", "delay", "bias", "impulse", "stiffness")
UNITS = {"noise": "deg", "delay": "steps", "bias": "of the range", "impulse": "rad/rad", "stiffness": "x C"}


def robustness_rows() -> dict:
    out = {}
    for rel in ("robustness/robustness.csv", "robustness/eccentric/robustness.csv"):
        for r in read_csv(rel):
            out[(r["case"], r["agent"], r["perturbation"], float(r["level"]), r["metric"])] = float(r["mean"])
    return out


def _levels(d, case, pert):
    levels = sorted({k[3] for k in d if k[0] == case and k[2] == pert})
    return levels[::-1] if pert == "stiffness" else levels  # stiffness: 1.0 is unperturbed, 0.25 the strongest


def robustness_table() -> str:
    """Survival at the strongest level of each perturbation, per case and agent."""
    d = robustness_rows()
    cases = list(dict.fromkeys(k[0] for k in d))
    lines = ["| case | perturbation (strongest level) | " + " | ".join(ROBUSTNESS_AGENTS) + " |",
             "|---|---|" + "---|" * len(ROBUSTNESS_AGENTS)]
    for case in cases:
        for pert in PERTURBATIONS:
            top = _levels(d, case, pert)[-1]
            cells = [pct(d[key]) if (key := (case, a, pert, top, "survived")) in d else "–" for a in ROBUSTNESS_AGENTS]
            lines.append(f"| {case} | {pert} ({top:g} {UNITS[pert]}) | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


REAL_ROBUSTNESS_AGENTS = ("passive", "hold", "gated", "ppo")


def robustness_real_table() -> str:
    """The real-stiffness case (``robustness-real/robustness.csv``): survival and mean peak pitch at
    every level of each perturbation, per agent."""
    d = {(r["agent"], r["perturbation"], float(r["level"]), r["metric"]): float(r["mean"])
         for r in read_csv("robustness-real/robustness.csv")}
    lines = ["| perturbation | level | " + " | ".join(REAL_ROBUSTNESS_AGENTS) + " |",
             "|---|---|" + "---|" * len(REAL_ROBUSTNESS_AGENTS)]
    for pert in PERTURBATIONS:
        levels = sorted({k[2] for k in d if k[1] == pert}, reverse=pert == "stiffness")
        for lv in levels:
            cells = []
            for a in REAL_ROBUSTNESS_AGENTS:
                if (a, pert, lv, "survived") not in d:
                    cells.append("–")
                    continue
                surv = d[(a, pert, lv, "survived")]
                cells.append(pct(surv) + ("" if surv == 0 else f", {d[(a, pert, lv, 'peak_pitch_deg')]:.2f}°"))
            lines.append(f"| {pert} | {lv:g} {UNITS[pert]} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def robustness_delay_table() -> str:
    """Survival against the action delay for the linear agents (and PPO), per case."""
    d = robustness_rows()
    cases = list(dict.fromkeys(k[0] for k in d))
    levels = _levels(d, cases[0], "delay")
    lines = ["| case | agent | " + " | ".join(f"d = {lv:g}" for lv in levels) + " |",
             "|---|---|" + "---|" * len(levels)]
    for case in cases:
        for a in ("pd", "lqr", "mpc", "robust", "ppo"):
            if (case, a, "delay", levels[0], "survived") not in d:
                continue
            lines.append(f"| {case} | {a} | " + " | ".join(pct(d[(case, a, 'delay', lv, 'survived')]) for lv in levels)
                         + " |")
    return "\n".join(lines) + "\n"


def robustness_delay_prediction_table() -> str:
    """The linear prediction of the delay (``delay_prediction.csv``: the spectral radius per step of
    each linear agent's delayed loop) beside the measured survival, per case and agent."""
    d = robustness_rows()
    pred = [r for rel in ("robustness/delay_prediction.csv", "robustness/eccentric/delay_prediction.csv")
            for r in read_csv(rel)]
    steps = sorted({int(r["steps"]) for r in pred})
    lines = ["| case | agent | " + " | ".join(f"d = {s}" for s in steps) + " |", "|---|---|" + "---|" * len(steps)]
    by = {(r["case"], r["agent"], int(r["steps"])): r for r in pred}
    for case, agent in dict.fromkeys((r["case"], r["agent"]) for r in pred):
        cells = []
        for s in steps:
            r = by[(case, agent, s)]
            surv = d.get((case, agent, "delay", float(s), "survived"))
            star = "\\*" if r["mode"] == "stretch" else ""  # a radius of the tether-stretch mode
            cells.append(f"{float(r['radius']):.4f}{star} / " + ("–" if surv is None else pct(surv)))
        lines.append(f"| {case} | {agent} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------- docs/elliptic.md, stability
def critical_eccentricity_table() -> str:
    """The e_cr table, each value to the digits its bisection determines
    (:func:`twinsat_gym.reproduction.elliptic.critical_eccentricity_text`)."""
    lines = ["| system | f | g | Ir1 | Ir2 | e_cr |", "|---|---|---|---|---|---|"]
    for r in read_csv("elliptic/critical_eccentricity.csv"):
        e = float(r["e_cr"])
        ecr = critical_eccentricity_text(e, float(r["e_cr_width"]) / e, float(r["bracket_hi"]))
        lines.append(f"| {r['system']} | {float(r['f']):g} | {float(r['g']):g} | {float(r['Ir1']):.3g} | "
                     f"{float(r['Ir2']):.3g} | {ecr} |")
    return "\n".join(lines) + "\n"


def critical_values_table() -> str:
    """The critical-values table of the reproduction report, as the report has it."""
    text = (RESULTS / "reproduction" / "reproduction.md").read_text()
    section = text[text.index("## Critical values"):]
    lines = [ln for ln in section.split("\n\n")[2].splitlines() if ln.startswith("|")]
    return "\n".join(lines) + "\n"


def radial_offset_table() -> str:
    """docs/three-axis.md: the critical radial offsets of the paper's Ir = 1 against the roll ratio."""
    lines = ["| jz (Ir = 1) | h_cr (L_ref) | margin at h = 2 h_cr (orbit rates) |", "|---|---|---|"]
    for r in read_csv("three-axis/critical_offsets.csv"):
        if r["quantity"] == "h_cr":
            jz = r["system"].split("jz = ")[1]
            lines.append(f"| {jz} | {float(r['value']):.3f} | {float(r['margin_at_2x']):.2f} |")
    return "\n".join(lines) + "\n"


def spatial_eccentricity_table() -> str:
    """docs/three-axis.md: the critical eccentricities of the three-axis designs (bracket up to 0.1)."""
    lines = ["| design (C = 1e4, l_t0 = 5, â = 0.1) | model | e_cr |", "|---|---|---|"]
    for r in read_csv("three-axis/critical_eccentricity.csv"):
        e = float(r["e_cr"])
        lines.append(f"| {r['design']} | {r['model']} | {'≥ 0.1' if e >= 0.1 else f'{e:.2g}'} |")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------- numbers quoted in the prose
def compare_value(case: str, agent: str, metric: str) -> float:
    return {(r["case"], r["agent"], r["metric"]): float(r["mean"])
            for r in read_csv("compare/summary.csv")}[(case, agent, metric)]


def robustness_value(case, agent, pert, level, metric) -> float:
    return robustness_rows()[(case, agent, pert, float(level), metric)]


def claims_summary() -> str:
    m = re.search(r"\*\*(\d+) of (\d+) checkable claims agree",
                  (RESULTS / "reproduction" / "reproduction.md").read_text(encoding="utf-8"))
    return f"{m.group(1)} of {m.group(2)}"


ST, SO, SOFT, ECC = "short-tether:length", "small-offset:offset", "soft-tether:length", "eccentric:length"
#: (page, the quote as a regular expression whose group 1 is the number, the number from the stores)
PROSE = [
    ("README.md", r"we agree \((\d+ of \d+) do\)", claims_summary),
    ("docs/stability.md", r"In short, (\d+ of\s+\d+) claims agree", lambda: claims_summary()),
    ("README.md", r"nominal platform within about ([\d.]+)°",
     lambda: f"{compare_value('nominal-length', 'passive', 'max_alpha1_deg'):.1f}"),
    ("README.md", r"lowers the peak pitch by (\d+) % \(the discrete LQR\)",
     lambda: f"{100 * (1 - compare_value('nominal-length', 'lqr', 'max_alpha1_deg') / compare_value('nominal-length', 'passive', 'max_alpha1_deg')):.0f}"),  # noqa: E501
    ("README.md", r"RMS commands of (\d+) % of the length\s+box",
     lambda: f"{100 * compare_value('nominal-length', 'lqr', 'effort'):.0f}"),
    ("README.md", r"bang-bang commands \(RMS ([\d.]+-[\d.]+) of the box\)",
     lambda: span([compare_value(c, "ppo", "effort") for c in COMPARE_CASES], lambda x: f"{x:.2f}")),
    ("docs/elliptic.md", r"keeps all of them, at a peak pitch of ([\d.]+)°",
     lambda: f"{robustness_value(ECC, 'lqr', 'noise', 0, 'peak_pitch_deg'):.1f}"),
    ("docs/baselines.md", r"fewer slack samples \(([\d.]+) % \[",
     lambda: f"{100 * robustness_value(ST, 'mpc', 'noise', 0, 'slack_fraction'):.1f}"),
    ("docs/baselines.md", r"against the LQR's ([\d.]+) % \[",
     lambda: f"{100 * robustness_value(ST, 'lqr', 'noise', 0, 'slack_fraction'):.1f}"),
    ("docs/baselines.md", r"it keeps (\d+) % at 2 steps of delay where the LQR",
     lambda: f"{100 * robustness_value(ST, 'mpc', 'delay', 2, 'survived'):.0f}"),
    ("docs/baselines.md", r"under observation noise \((\d+) % at 0\.3°",
     lambda: f"{100 * robustness_value(ST, 'mpc', 'noise', 0.3, 'survived'):.0f}"),
    ("docs/baselines.md", r"with a 0\.05 bias it keeps (\d+) % \[",
     lambda: f"{100 * robustness_value(ST, 'robust', 'bias', 0.05, 'survived'):.0f}"),
    ("docs/baselines.md", r"of the episodes against\s+(\d+) % \[",
     lambda: f"{100 * robustness_value(ST, 'lqr', 'bias', 0.05, 'survived'):.0f}"),
    ("docs/baselines.md", r"with a peak pitch of ([\d.]+)° against \d+°",
     lambda: f"{robustness_value(ST, 'robust', 'bias', 0.05, 'peak_pitch_deg'):.1f}"),
    ("docs/baselines.md", r"with a peak pitch of [\d.]+° against (\d+)°",
     lambda: f"{robustness_value(ST, 'lqr', 'bias', 0.05, 'peak_pitch_deg'):.0f}"),
    ("docs/baselines.md", r"saturated in (\d+) % of the steps, a tether slack in \d+ %",
     lambda: f"{100 * robustness_value(ST, 'ppo', 'noise', 0, 'saturation'):.0f}"),
    ("docs/baselines.md", r"saturated in \d+ % of the steps, a tether slack in (\d+) %",
     lambda: f"{100 * robustness_value(ST, 'ppo', 'noise', 0, 'slack_fraction'):.0f}"),
    ("docs/baselines.md", r"small-offset \(0 % at 0\.1 rad/rad, (\d+) % at 0\.25 x C\)",
     lambda: f"{100 * robustness_value(SO, 'ppo', 'stiffness', 0.25, 'survived'):.0f}"),
    ("docs/baselines.md", r"a tether going slack in (\d+) % of the samples",
     lambda: f"{100 * robustness_value(SO, 'pd', 'delay', 1, 'slack_fraction'):.0f}"),
    ("docs/baselines.md", r"the peak pitch is\s+([\d.]+)° against [\d.]+° without delay",
     lambda: f"{robustness_value(SO, 'pd', 'delay', 1, 'peak_pitch_deg'):.2f}"),
    ("docs/baselines.md", r"the peak pitch is\s+[\d.]+° against ([\d.]+)° without delay",
     lambda: f"{robustness_value(SO, 'pd', 'delay', 0, 'peak_pitch_deg'):.2f}"),
    ("docs/baselines.md", r"its offsets saturate in (\d+) % of the steps",
     lambda: f"{100 * robustness_value(SO, 'pd', 'delay', 5, 'saturation'):.0f}"),
    ("docs/baselines.md", r"the saturated loop swings within\s+(\d+)°",
     lambda: f"{robustness_value(SO, 'pd', 'delay', 5, 'peak_pitch_deg'):.0f}"),
    ("docs/baselines.md", r"within\s+\d+°, keeping (\d+) %",
     lambda: f"{100 * robustness_value(SO, 'pd', 'delay', 5, 'survived'):.0f}"),
]

def cross_track_tolerance(h: float) -> str:
    """docs/three-axis.md: the largest stable cross-track offset at a radial offset h (L_ref)."""
    rows = [r for r in read_csv("three-axis/critical_offsets.csv")
            if r["quantity"] == "w_max_stable" and r["system"].endswith(f"h = {h:g}")]
    return f"{float(rows[0]['value']):.3f}"


PROSE += [
    ("docs/three-axis.md", r"at h = 0\.5\s+the geometry tolerates w ≤ ([\d.]+)", lambda: cross_track_tolerance(0.5)),
    ("docs/three-axis.md", r"at h = 0\.6\s+w ≤ ([\d.]+)", lambda: cross_track_tolerance(0.6)),
]


@pytest.mark.parametrize(("page", "pattern", "value"), PROSE, ids=[f"{p}:{q[:30]}" for p, q, _ in PROSE])
def test_numbers_quoted_in_the_prose_are_the_stored_ones(page, pattern, value):
    m = re.search(pattern, (ROOT / page).read_text(encoding="utf-8"))
    assert m is not None, f"{page} no longer has {pattern!r}: update PROSE with the page"
    assert re.sub(r"\s+", " ", m.group(1)) == value(), f"{page}: {m.group(0)!r}, the stores give {value()}"


# ------------------------------------------------------------------------------------ the tables
TABLES = [  # (page, marker name, its table from the data)
    ("README.md", "compare-table", compare_table),
    ("README.md", "readme-real-table", readme_real_table),
    ("docs/rl.md", "rl-table", lambda: rl_table("rl-benchmark")),
    ("docs/rl.md", "rl-aggregate", lambda: rl_aggregate_table("rl-benchmark")),
    ("docs/rl.md", "rl-eccentric-table", lambda: rl_table("rl-benchmark-elliptic")),
    ("docs/rl.md", "rl-eccentric-aggregate", lambda: rl_aggregate_table("rl-benchmark-elliptic")),
    ("docs/rl.md", "rl-cost", rl_cost_table),
    ("docs/rl.md", "rl-real-table", rl_real_table),
    ("docs/rl.md", "rl-real-aggregate", lambda: rl_aggregate_table("rl-benchmark-real", ref="hold")),
    ("docs/rl.md", "rl-real-cost", rl_real_cost_table),
    ("docs/real-tethers.md", "rl-real-table", rl_real_table),
    ("docs/real-tethers.md", "robustness-real", robustness_real_table),
    ("docs/baselines.md", "robustness-survival", robustness_table),
    ("docs/baselines.md", "robustness-delay", robustness_delay_table),
    ("docs/baselines.md", "robustness-delay-prediction", robustness_delay_prediction_table),
    ("docs/elliptic.md", "critical-eccentricity", critical_eccentricity_table),
    ("docs/stability.md", "critical-values", critical_values_table),
    ("docs/three-axis.md", "three-axis-radial-offsets", radial_offset_table),
    ("docs/three-axis.md", "three-axis-eccentricity", spatial_eccentricity_table),
]


@pytest.mark.parametrize(("page", "name", "make"), TABLES, ids=[f"{p}:{n}" for p, n, _ in TABLES])
def test_published_table_matches_the_stored_data(page, name, make):
    published = block((ROOT / page).read_text(encoding="utf-8"), name)
    assert published == make(), (f"{page}: the {name} table differs from its stored data; "
                                 "regenerate with: python tests/test_published_tables.py --write")


def test_the_rl_tables_agree_with_the_benchmarks_own_report():
    """The stores and the report the benchmark wrote from them (``summary.csv``) say the same."""
    for folder in ("rl-benchmark", "rl-benchmark-elliptic", "rl-benchmark-real"):
        runs = rl_runs(folder)
        base = read_json(f"{folder}/baselines.json")
        rows = read_csv(f"{folder}/summary.csv")
        assert {(r["algo"], r["case"]) for r in rows} == set(runs)
        for r in rows:
            rs = runs[(r["algo"], r["case"])]
            assert int(r["seeds"]) == len(rs)
            assert int(r["reached_target"]) == sum(x["steps_to_target"] is not None for x in rs)
            score = sum(normalized(x["final"]["return"], base[r["case"]]) for x in rs) / len(rs)
            assert float(r["normalized_score"]) == pytest.approx(score, rel=1e-12)
            assert float(r["wall_time_s"]) == pytest.approx(sum(x["wall_time_s"] for x in rs) / len(rs), rel=1e-12)


# ------------------------------------------------ docs/environment.md: the tables its code generates
def generated_table(page: str, marker: str) -> list:
    """The rows of the table after the ``<!-- generated by: ... -->`` line ``marker`` of ``page``."""
    lines = (ROOT / page).read_text(encoding="utf-8").splitlines()
    start = lines.index(marker) + 1
    rows = []
    for ln in lines[start:]:
        if not ln.startswith("|"):
            break
        rows.append(ln)
    return rows[2:]  # without the header and the rule


def _cells(row: str) -> list:
    return [c.strip() for c in row.strip("|").split("|")]


def test_the_scenario_table_is_what_its_generator_computes():
    """docs/environment.md's scenario table (``python -m twinsat_gym.envs.scenario_table --draws 200
    --seed 0``): every published row is the generator's, except the growth rate of a stable
    scenario, which is round-off (below 1e-12 on both sides); the page leaves out the eccentric
    scenario (its text says why) and nothing else."""
    from twinsat_gym.envs.scenario_table import markdown, scenario_rows

    published = {_cells(r)[0]: _cells(r) for r in generated_table(
        "docs/environment.md", "<!-- generated by: python -m twinsat_gym.envs.scenario_table --draws 200 --seed 0 -->")}
    computed = {_cells(r)[0]: _cells(r) for r in markdown(scenario_rows(200, 0)).splitlines()[2:]}
    assert set(computed) - set(published) == {"eccentric"} and set(published) <= set(computed)
    growth = 10  # the growth-rate column
    for name, row in published.items():
        got = computed[name]
        if row[9] == "stable":
            assert got[9] == "stable" and float(row[growth]) < 1e-12 and float(got[growth]) < 1e-12, name
            row, got = row[:growth] + row[growth + 1:], got[:growth] + got[growth + 1:]
        assert row == got, name


@pytest.mark.slow
def test_the_random_policy_table_is_what_its_generator_computes():
    """docs/environment.md's random-policy table (``python -m twinsat_gym.envs.scenario_table
    --random-policy --seed 0``, 100 seeded episodes per row, 2600 in all): every published row is the
    generator's; the page leaves out the eccentric scenario and nothing else."""
    from twinsat_gym.envs.scenario_table import random_policy_markdown, random_policy_rows

    marker = "<!-- generated by: python -m twinsat_gym.envs.scenario_table --random-policy --seed 0 -->"
    published = generated_table("docs/environment.md", marker)
    computed = random_policy_markdown(random_policy_rows(episodes=100, seed=0)).splitlines()[2:]
    assert set(published) <= set(computed)
    assert {_cells(r)[0] for r in set(computed) - set(published)} == {"eccentric"}


def main(argv) -> int:
    if argv != ["--write"]:
        print(__doc__)
        return 2
    for page, name, make in TABLES:
        path = ROOT / page
        text = path.read_text(encoding="utf-8")
        new = replace_block(text, name, make())
        if new != text:
            path.write_text(new, encoding="utf-8")
            print(f"rewrote {page}: {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
