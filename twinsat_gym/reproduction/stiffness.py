"""Beyond the paper's figures: the rigidity parameter over the paper's whole range
(``docs/real-tethers.md``).

``run(out_dir, quick)`` writes ``stiffness.csv`` (+ provenance: per C and method the cost of
``simulate`` per orbit, its ratio to the default method at C = 1e4 of the same run, the slack/taut
switches, the slack fraction, peak and RMS pitch, the peak tension and the Jacobi drift) and
``stiffness.png`` (the pitch responses against C, and cost and switches per orbit against C), with
its JSON, and returns ``{"files", "claims", "summary"}``. Its checks are statements of the
real-tether issue (27), not of the paper, whose figures stop at C = 1e5.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..dynamics import kernel
from ..params import SystemParams
from ..simulate import simulate
from . import configs, outputs
from .claims import Claim

NAME = "stiffness"
KEYS = ("system", "C", "rates", "orbits", "samples_per_orbit", "default_up_to")
METHODS = ("auto", "events")
#: the Jacobi drift (relative to the perturbation energy) the events method must keep at C >= 1e8
JACOBI_TOL = 1e-6


def jacobi_drift(tr) -> float:
    """The Jacobi integral's largest departure over a run, relative to the perturbation energy.

    Parameters
    ----------
    tr : Trajectory
        A passive run.

    Returns
    -------
    float
        max |h - h0| / (h0 - h_eq), with h_eq the Jacobi integral of the initial configuration at
        rest (dimensionless).
    """
    ye = tr.state[0].copy()
    ye[4:] = 0.0
    h_eq = kernel.jacobi(ye, tr.params.as_array())
    return float(np.max(np.abs(tr.jacobi - tr.jacobi[0])) / (tr.jacobi[0] - h_eq))


def measure(params: SystemParams, method: str, rates, orbits: float, samples_per_orbit: int) -> dict:
    """One passive run from the equilibrium with initial rates ``rates``, and its numbers.

    The run is made twice, the second one timed (the first compiles and warms the caches).

    Parameters
    ----------
    params : SystemParams
        The system.
    method : str
        ``simulate``'s method.
    rates : sequence of 4 float
        Initial rates (alpha1', alpha2', beta', l'), rad and L_ref per rad of theta.
    orbits : float
        Span, orbits.
    samples_per_orbit : int
        Samples per orbit.

    Returns
    -------
    dict
        ``trajectory``, ``ms_per_orbit`` (wall time per orbit, ms), ``method`` (the integrator
        used), ``switches_per_orbit`` (slack/taut switches: counted by events, else on the
        samples), ``slack_fraction``, ``peak_pitch_deg`` and ``rms_pitch_deg`` (alpha1 and alpha2),
        ``peak_tension`` (units of m2 L_ref Omega^2; between samples with events) and
        ``jacobi_drift`` (:func:`jacobi_drift`).
    """
    kw = dict(rates0=tuple(rates), orbits=orbits, samples_per_orbit=samples_per_orbit, method=method,
              max_steps=2_000_000_000)
    simulate(params, **{**kw, "orbits": min(orbits, 0.005)})
    tr = simulate(params, **kw)
    if tr.method == "events":
        switches = tr.events["events"]
        slack = tr.events["slack_fraction"]
    else:
        taut = tr.strain.reshape(-1, 4) > 0.0
        switches = int(np.sum(taut[1:] != taut[:-1]))
        slack = float(np.mean(~taut.all(axis=1)))
    pitch = np.degrees(tr.state[:, :2])
    return {"trajectory": tr, "ms_per_orbit": 1e3 * tr.wall_time / orbits, "method": tr.method,
            "switches_per_orbit": switches / orbits, "slack_fraction": float(slack),
            "peak_pitch_deg": float(np.max(np.abs(pitch))), "rms_pitch_deg": float(np.sqrt(np.mean(pitch ** 2))),
            "peak_tension": float(np.max(tr.peak_tension)) if tr.peak_tension is not None else math.nan,
            "jacobi_drift": jacobi_drift(tr)}


def _plot(runs: dict, cs: list):
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 2, figsize=(12, 4.2), constrained_layout=True)
    ax = axs[0]
    cmap = plt.get_cmap("viridis")
    for i, C in enumerate(cs):
        tr = runs[("events", C)]["trajectory"]
        ax.plot(tr.orbits, np.degrees(tr.state[:, 0]), color=cmap(i / max(1, len(cs) - 1)), lw=0.9,
                label=f"C = {C:.0e}")
    ax.set_xlabel("orbits")
    ax.set_ylabel(r"$\alpha_1$ (deg)")
    ax.set_title("passive pitch response from alpha1' = 0.01 (events)", fontsize=9)
    ax.legend(fontsize=7, ncol=2)
    ax = axs[1]
    for method, style in zip(METHODS, ("o-", "s-"), strict=True):
        x = [C for (m, C) in runs if m == method]
        ax.loglog(x, [runs[(method, C)]["ms_per_orbit"] for C in x], style,
                  label=f"{'default' if method == 'auto' else method}: ms per orbit")
    ax.set_xlabel("C")
    ax.set_ylabel("ms per orbit (this run)")
    ax2 = ax.twinx()
    x = [C for (m, C) in runs if m == "events"]
    sw = [max(runs[("events", C)]["switches_per_orbit"], 0.1) for C in x]
    ax2.loglog(x, sw, "k:", label="slack/taut switches per orbit")
    ax2.set_ylabel("switches per orbit")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper left")
    ax.set_title("cost of simulate and the switches it must resolve", fontsize=9)
    return fig


def _claims(runs: dict, cs: list) -> list:
    """The real-tether issue's statements, checked on this run."""
    src = "issue 27 (beyond the paper's figures)"
    slack = {C: runs[("events", C)]["slack_fraction"] for C in cs}
    soft = [C for C in cs if C <= 1e4]
    stiff = [C for C in cs if C >= 1e6]
    ok_slack = all(slack[C] == 0.0 for C in soft) and all(slack[C] > 0.5 for C in stiff)
    drift = {C: runs[("events", C)]["jacobi_drift"] for C in cs if C >= 1e8}
    worst = max(drift.values()) if drift else math.nan
    return [
        Claim("stiffness.slack_from_1e6", src,
              "from the paper's kick the tethers stay taut at C <= 1e4 and go slack (and snap) at C >= 1e6",
              "taut at C <= 1e4, slack at C >= 1e6",
              ", ".join(f"C={C:.0e}: slack {100 * slack[C]:.0f} %" for C in cs), ok_slack,
              "slack fraction 0 at C <= 1e4 and above 50 % at C >= 1e6",
              values={f"{C:.0e}": slack[C] for C in cs}),
        Claim("stiffness.events_jacobi", src,
              f"the events method conserves the Jacobi integral to {JACOBI_TOL:g} of the perturbation energy at "
              "C >= 1e8", f"<= {JACOBI_TOL:g}", f"{worst:.1e}", bool(drift) and worst <= JACOBI_TOL,
              f"max over the run's C >= 1e8 of max |h - h0| / (h0 - h_eq) <= {JACOBI_TOL:g}",
              values={f"{C:.0e}": v for C, v in drift.items()}),
    ]


def run(out_dir, quick: bool = False, context: outputs.Context | None = None) -> dict:
    """Make the stiffness table, figure and checks in ``out_dir``.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Folder of the outputs.
    quick : bool
        Use the quick settings of the config.
    context : Context, optional
        Where the run came from (default one naming this call).

    Returns
    -------
    dict
        ``name``, ``files``, ``claims``, ``summary`` (the table's rows), ``config`` and ``seconds``
        (wall time, s).
    """
    t0 = time.perf_counter()
    ctx = outputs.default_context(context, NAME, out_dir, quick)
    out = outputs.ensure_dir(out_dir)
    cfg = configs.load_config(NAME, quick, ctx, required=KEYS)
    cs = sorted(float(configs.number(c, f"{configs.where(cfg, 'C')} value", lo=1.0, hi=1e12)) for c in cfg["C"])
    if 1e4 not in cs:
        raise ValueError(f"{configs.where(cfg, 'C')} must include 1e4 (the costs are ratios to it), got {cs}")
    rates = configs.rates(cfg, "rates", cfg["rates"])
    orbits = configs.number(cfg["orbits"], configs.where(cfg, "orbits"), lo=1e-4, hi=100.0)
    spo = int(configs.number(cfg["samples_per_orbit"], configs.where(cfg, "samples_per_orbit"), lo=10, hi=1e6,
                             integer=True))
    up_to = configs.number(cfg["default_up_to"], configs.where(cfg, "default_up_to"), lo=1.0)
    base = configs.system(cfg, "system", cfg["system"])
    bar = None
    todo = [(m, C) for C in cs for m in METHODS if m == "events" or C <= up_to]
    if ctx.progress:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), desc="stiffness (response and cost against C)", unit="run")
    runs = {}
    for m, C in todo:
        runs[(m, C)] = measure(base.replace(C=C), m, rates, orbits, spo)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    ref = runs[("auto", 1e4)]["ms_per_orbit"]
    cols = ("C", "method", "integrator", "ms_per_orbit", "x_default_at_1e4", "switches_per_orbit", "slack_fraction",
            "peak_pitch_deg", "rms_pitch_deg", "peak_tension", "jacobi_drift")
    rows = {k: [] for k in cols}
    for (m, C), r in sorted(runs.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        vals = (C, m, r["method"], r["ms_per_orbit"], r["ms_per_orbit"] / ref, r["switches_per_orbit"],
                r["slack_fraction"], r["peak_pitch_deg"], r["rms_pitch_deg"], r["peak_tension"], r["jacobi_drift"])
        for k, v in zip(cols, vals, strict=True):
            rows[k].append(v)
    files = list(outputs.write_csv(Path(out) / "stiffness.csv", rows, cfg, ctx))
    files += outputs.save_figure(_plot(runs, cs), Path(out) / "stiffness.png", cfg, ctx,
                                 extra={"rows": rows, "orbits": orbits})
    summary = [dict(zip(cols, vals, strict=True)) for vals in zip(*rows.values(), strict=True)]
    return {"name": NAME, "files": files, "claims": _claims(runs, cs), "summary": summary, "config": cfg,
            "seconds": time.perf_counter() - t0}


def table_markdown(summary: list) -> str:
    """The stiffness table as markdown (one row per C and method).

    Parameters
    ----------
    summary : list of dict
        ``run(...)["summary"]``.

    Returns
    -------
    str
    """
    L = ["| C | method | ms/orbit | x default at 1e4 | switches/orbit | slack | peak pitch (deg) | "
         "peak tension | Jacobi drift |", "|---|---|---|---|---|---|---|---|---|"]
    for r in summary:
        name = "default" if r["method"] == "auto" else r["method"]
        if r["method"] == "auto":
            name += f" ({r['integrator']})"
        L.append(f"| {r['C']:.0e} | {name} | {r['ms_per_orbit']:.3g} | {r['x_default_at_1e4']:.3g} | "
                 f"{r['switches_per_orbit']:.4g} | {100 * r['slack_fraction']:.0f} % | {r['peak_pitch_deg']:.3g} | "
                 f"{r['peak_tension']:.3g} | {r['jacobi_drift']:.1e} |")
    return "\n".join(L)


__all__ = ["JACOBI_TOL", "KEYS", "METHODS", "NAME", "jacobi_drift", "measure", "run", "table_markdown"]
