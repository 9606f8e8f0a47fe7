"""``twinsat reproduce [--quick] --out DIR``: the paper's Figs. 2-7, Table 1 and stability maps,
and ``report.md`` with every checkable claim (paper's value, ours, agree or not).

Each step is a module of this package (:mod:`twinsat_gym.reproduction`) with
``run(out_dir, quick) -> dict`` and its parameters in ``configs/paper/<name>.yaml``; the
agree/disagree column comes from :mod:`~twinsat_gym.reproduction.claims`, the same functions
``tests/test_reproduce.py`` asserts on.
"""

from __future__ import annotations

import json
import re
import shlex
import shutil
import time
from pathlib import Path

from . import claims as cl
from . import (
    configs,
    elliptic,
    fig2,
    fig3,
    fig4,
    fig5,
    fig6,
    fig7,
    outputs,
    stability_maps,
    stiffness,
    table1,
    three_axis,
)
from .grids import ENGINES, check_engine

DESCRIPTION = (
    "Reproduce Kumar & Kumar's Figs. 2-7, Table 1 and stability criteria from the simulator, and write report.md: "
    "every checkable claim of the paper with our number and whether it agrees "
    "(criteria in twinsat_gym/reproduction/claims.py), and sections beyond the paper (elliptic orbits: critical "
    "eccentricities, Floquet charts, periodic responses; the rigidity parameter over the paper's range 1e3-1e11: "
    "response and cost against C; three axes: stability margins over inertias and radial attachment offsets). "
    "--quick (coarser sweeps, shorter runs) takes well under a minute; the full run a few minutes."
)
STEPS = ("fig2", "fig3", "fig4", "fig5", "table1", "fig6", "fig7", "stability_maps", "elliptic", "stiffness",
         "three_axis")
#: the steps whose grids ``--engine sweep`` sends to the sweep engine (``twinsat_gym.sweep``)
ENGINE_STEPS = ("fig6", "fig7", "stability_maps")
#: the figures ``--docs`` copies beside the report (the others stay in the output folder)
PUBLISHED_FIGURES = ("fig2", "stiffness")
#: step -> its module (each has ``run(out_dir, quick, context=...) -> dict``)
STEP_MODULES = {"fig2": fig2, "fig3": fig3, "fig4": fig4, "fig5": fig5, "table1": table1, "fig6": fig6, "fig7": fig7,
                "stability_maps": stability_maps, "elliptic": elliptic, "stiffness": stiffness,
                "three_axis": three_axis}
FIGURE_TEXT = {
    "fig2": "Fig. 2: influence of the nature of the initial pitching rates (classes 1 and 2).",
    "fig3": "Fig. 3: the mass-distribution parameter Ir = Ir1 = Ir2 = 1, 0, -1 (class 1).",
    "fig4": "Fig. 4: tether length l_t0 = 2, 2.5, 5 for classes 1 and 2 (class 1 at l_t0 = 2 is unstable).",
    "fig5": "Fig. 5: rigidity parameter C = 700 (unstable), 1e4, 1e5, 1e6 (the angles merge as C grows).",
    "fig6": "Fig. 6: maximum amplitudes against the initial pitch rate, per disturbed rate.",
    "fig7": "Fig. 7: maximum amplitudes against Ir, l_t0 and a_hat; red crosses are exactly unstable points.",
    "stability_maps": "Stability maps: exact stable region (green) and Eq. 13's boundaries (lines).",
    "elliptic": "Beyond the paper: Floquet charts and periodic responses on an elliptic orbit.",
    "stiffness": "Beyond the paper's figures: the passive response and the cost of simulate against C over 1e3-1e11.",
    "three_axis": "Beyond the paper: three-axis stability margins over the inertia plane and the radial offset.",
}


def add_arguments(parser) -> None:
    """Add the options of ``twinsat reproduce`` to a parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("--out", default="out/reproduce", metavar="DIR",
                        help="output directory (created): figN.png, table1.csv (+ .provenance.json), "
                             "stability_maps.png, "
                             "report.md, ...")
    parser.add_argument("--quick", action="store_true",
                        help="coarser sweeps and shorter runs (the same claims, checked on less data)")
    parser.add_argument("--only", nargs="+", choices=STEPS, default=None, metavar="STEP",
                        help=f"run only these steps (of {', '.join(STEPS)}); the report covers just them")
    parser.add_argument("--config-dir", default=str(configs.CONFIG_DIR), metavar="DIR",
                        help="directory of the per-figure YAML configs")
    parser.add_argument("--docs", default=None, metavar="DIR",
                        help="also copy fig2.png and the report (as reproduction.md) into DIR, "
                             "e.g. docs/results/reproduction")
    parser.add_argument("--engine", choices=ENGINES, default="batched",
                        help="how Figs. 6-7 and the stability maps compute their grids: 'batched' (default; compiled "
                             "batches in this process) or 'sweep' (one task per grid point on the sweep engine, "
                             "stored in DIR/sweep_store/*.sqlite; same grids, same numbers)")
    parser.add_argument("--backend", choices=("local", "ray"), default=None,
                        help="with --engine sweep: 'local' process pool on all cores (default) or 'ray'")
    parser.add_argument("--address", default=None, metavar="ADDR",
                        help="with --engine sweep --backend ray: address of an existing Ray cluster (e.g. 'auto'); "
                             "default starts a local Ray instance")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def command_line(args) -> str:
    """The exact ``twinsat reproduce`` command equivalent to parsed options.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`).

    Returns
    -------
    str
        The command line.
    """
    parts = ["twinsat", "reproduce"]
    if args.quick:
        parts.append("--quick")
    parts += ["--out", str(args.out)]
    if args.only:
        parts += ["--only", *args.only]
    if Path(args.config_dir).resolve() != configs.CONFIG_DIR.resolve():
        parts += ["--config-dir", str(args.config_dir)]
    if args.docs:
        parts += ["--docs", str(args.docs)]
    if getattr(args, "engine", "batched") != "batched":
        parts += ["--engine", args.engine, "--backend", args.backend or "local"]
        if args.address:
            parts += ["--address", str(args.address)]
    return shlex.join(parts)


def engine_arguments(args) -> dict:
    """The engine settings of the parsed options.

    ``ValueError`` when ``--backend``/``--address`` are given without ``--engine sweep`` (or
    ``--address`` without Ray).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`).

    Returns
    -------
    dict
        ``engine``, ``backend`` and ``address``.
    """
    engine = getattr(args, "engine", "batched")
    backend, address = getattr(args, "backend", None), getattr(args, "address", None)
    if engine != "sweep" and (backend is not None or address is not None):
        raise ValueError(f"--backend={backend!r} / --address={address!r} apply only with --engine sweep "
                         f"(got --engine {engine})")
    backend = backend or "local"
    check_engine(engine, backend, address)
    return {"engine": engine, "backend": backend, "address": address}


def run_all(out_dir, quick: bool, steps=STEPS, context: outputs.Context | None = None, engine: str = "batched",
            backend: str = "local", address: str | None = None) -> dict:
    """Run the reproduction steps into ``out_dir`` and write ``report.md`` (with ``claims.json``).

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Folder of the outputs.
    quick : bool
        Use the configs' quick settings.
    steps : sequence of str
        The steps to run (:data:`STEPS`).
    context : Context, optional
        Where the run came from (default one naming this call).
    engine : str
        ``"batched"`` (in-process compiled batches) or ``"sweep"`` (the grids of
        :data:`ENGINE_STEPS`, Figs. 6-7 and the stability maps, on the sweep engine; the grids and
        the numbers are the same).
    backend : str
        Sweep-engine backend, ``"local"`` or ``"ray"``.
    address : str, optional
        Address of a Ray cluster.

    Returns
    -------
    dict
        ``results`` (step -> its result), ``claims``, ``report`` (the path) and ``seconds`` (wall
        time, s).
    """
    check_engine(engine, backend, address)
    eng_call = "" if engine == "batched" else f", engine={engine!r}, backend={backend!r}, address={address!r}"
    ctx = context or outputs.Context(command=f"python -c \"import twinsat_gym.reproduction.reproduce as r; "
                                         f"r.run_all({str(out_dir)!r}, "
                                         f"quick={quick}, steps={tuple(steps)!r}{eng_call})\"")
    out = outputs.ensure_dir(out_dir)
    bad = [s for s in steps if s not in STEPS]
    if bad:
        raise ValueError(f"steps={bad!r}: allowed steps are {STEPS}")
    t0 = time.perf_counter()
    results = {}
    it = steps
    bar = None
    if ctx.progress:
        from tqdm import tqdm

        bar = tqdm(steps, desc="reproduce", unit="step")
        it = bar
    for s in it:
        if bar is not None:
            bar.set_postfix_str(s)
        mod = STEP_MODULES[s]
        if s in ENGINE_STEPS:
            results[s] = mod.run(out, quick, context=ctx, engine=engine, backend=backend, address=address)
        else:
            results[s] = mod.run(out, quick, context=ctx)
    claims = [c for s in steps for c in results[s]["claims"]]
    extra = {"engine": {"engine": engine, "backend": backend, "address": address}}
    if "fig5" in steps or "fig7" in steps or "fig4" in steps:
        from twinsat_gym.presets import CLASS1, CLASS2

        extra["critical"] = cl.critical_table(CLASS1, CLASS2)
    seconds = time.perf_counter() - t0
    report = write_report(out, results, claims, ctx, quick, seconds, extra)
    outputs.write_json(out / "claims.json", {"provenance": outputs.provenance(ctx), "quick": quick,
                                             "engine": extra["engine"], "summary": cl.summary(claims),
                                             "claims": [c.to_dict() for c in claims]})
    return {"results": results, "claims": claims, "report": report, "seconds": seconds, "extra": extra}


def _esc(s: str) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def _engine_line(engine: dict | None, results: dict) -> list:
    """The report's sentence on how the swept figures were computed (empty if none ran)."""
    steps = [s for s in ENGINE_STEPS if s in results]
    if not steps or not engine:
        return []
    if engine["engine"] == "batched":
        how = "in-process compiled batches (`twinsat_gym/reproduction/grids.py`)"
    else:
        where = f"Ray at `{engine['address']}`" if engine["address"] else (
            "a local Ray instance" if engine["backend"] == "ray" else "a local process pool")
        how = (f"the sweep engine (`twinsat_gym.sweep`, tasks `simulate`/`stability`, one per grid point) on {where}; "
               "each sweep's store is in `sweep_store/`")
    return [f"Grids of {', '.join(steps)} computed by {how}.", ""]


def critical_values_markdown(rows: list) -> str:
    """The critical-values table of the report, five significant digits.

    Parameters
    ----------
    rows : list of dict
        :func:`twinsat_gym.reproduction.claims.critical_table` rows.

    Returns
    -------
    str
        The markdown table.
    """
    lines = ["| quantity | paper | Eq. 13, the inequality the paper used | Eq. 13, all four | exact (eigenvalues) |",
             "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['quantity']} | {r['paper']} | {r['eq13_paper']:.5g} (`{_esc(r['inequality'])}`) | "
                     f"{r['eq13_all']:.5g} | {r['exact']:.5g} |")
    return "\n".join(lines) + "\n"


def write_report(out: Path, results: dict, claims: list, ctx: outputs.Context, quick: bool, seconds: float,
                 extra: dict) -> Path:
    """Write ``report.md``: provenance, summary, the claims table, critical values, figures, Table 1.

    Parameters
    ----------
    out : pathlib.Path
        The output folder.
    results : dict
        Step -> its result.
    claims : list of Claim
        Every claim checked.
    ctx : Context
        The run's context.
    quick : bool
        Whether the quick settings were used.
    seconds : float
        Wall time of the run, s.
    extra : dict
        Further report entries (the critical values, the engine).

    Returns
    -------
    pathlib.Path
        The report's path.
    """
    prov = outputs.provenance(ctx)
    summ = cl.summary(claims)
    v = prov["versions"]
    commit = prov["git_commit"] or "unknown (not a git checkout)"
    if commit.endswith("-dirty"):
        commit = commit[:-len("-dirty")] + " (with uncommitted changes)"
    L = ["# Reproduction of Kumar & Kumar, *Auto-Attitude Stabilization of a Twin-Satellite System Through Very "
         "Short Tethers*", "",
         f"Made by `{ctx.command}` ({'quick: coarser sweeps, shorter runs' if quick else 'full run'}) on "
         f"{prov['utc']} in {seconds:.1f} s.", "",
         f"twinsat_gym {v.get('twinsat_gym', '?')}, git commit {commit}; Python {v['python']}, numpy "
         f"{v.get('numpy')}, scipy {v.get('scipy')}, numba {v.get('numba')}, matplotlib {v.get('matplotlib')}; "
         f"{prov['platform']}, "
         f"{prov['cpu_count']} CPUs.", "",
         *_engine_line(extra.get("engine"), results),
         "Every figure is simulated with the full nonlinear model (`twinsat_gym.simulate`, DOP853, rtol 1e-10, "
         "atol 1e-12, from the exact equilibrium); stability verdicts are the eigenvalues of the full model's "
         "Jacobian at its exact equilibrium (`twinsat_gym.analysis`). Each figure's parameters are in "
         "`configs/paper/<figure>.yaml`; its PNG carries the command, config hash and commit at its foot, and "
         "`<figure>.json` beside it the full configuration, per-run numbers and claims.", "",
         "## Summary", "",
         f"**{summ['agree']} of {summ['n']} checkable claims agree; {summ['disagree']} do not.**", ""]
    bad = [c for c in claims if not c.agree]
    if bad:
        L += ["Where we disagree, and why:", ""]
        for c in bad:
            L.append(f"- **{c.id}** ({c.source}): *{c.statement}*. Paper: {c.paper}; ours: {c.ours}. {c.note}")
        L.append("")
    L += ["## Claims", "",
          "Criteria are fixed in `twinsat_gym/reproduction/claims.py` before any run; the tests "
          "(`tests/test_reproduce.py`) assert "
          "the same verdicts.", "",
          "| # | source | the paper's claim | paper | ours | agree? | criterion |", "|---|---|---|---|---|---|---|"]
    for i, c in enumerate(claims, 1):
        L.append(f"| {i} | {_esc(c.source)} | {_esc(c.statement)} | {_esc(c.paper)} | {_esc(c.ours)} | "
                 f"{'yes' if c.agree else '**no**'} | {_esc(c.criterion)} |")
    L.append("")
    notes = [c for c in claims if c.note and c.agree]
    if notes:
        L += ["Notes on agreeing claims:", ""] + [f"- {c.id}: {c.note}" for c in notes] + [""]
    if "critical" in extra:
        L += ["## Critical values: the paper, its Eq. 13, and the exact boundary", "",
              "The paper's approximate criteria (Eq. 13) are four inequalities; its quoted numbers each come from one "
              "of them. Taken together they are much closer to the exact eigenvalue boundary; where they differ, "
              "both numbers are given here rather than hidden.", "",
              critical_values_markdown(extra["critical"])]
    if "table1" in results:
        L += ["## Table 1: minimum tether lengths (C = 1e4, a_hat = 0.1)", "",
              "(L_0)_min = L_ref sqrt(l_t0,cr^2 - a_hat^2), m. `Eq. 13 sqrt(2k)` is the paper's criterion; `exact` "
              "uses each pair's own f, g, Ir1, Ir2: Eq. 13 assumes Ir = 1 and g = 1, which is conservative for "
              "the heavy and shuttle pairs (Ir < 1) and the class-2 pairs (g = 5). Full columns and the physical "
              "data: `table1.csv`.", "",
              (out / "table1.md").read_text()]
    if "elliptic" in results:
        r = results["elliptic"]
        L += ["## Beyond the paper: elliptic orbits", "",
              "The paper's orbit is circular. On an orbit of eccentricity e the equilibrium becomes a forced periodic "
              "orbit (`twinsat_gym.analysis.periodic`, docs/elliptic.md); e_cr is the largest e for which it exists "
              "with taut tethers and is Floquet-stable (all multipliers on the unit circle). The checks above marked "
              "'issue 14' are the statements of an independent model of this system.", "",
              "| system | f | g | Ir1 | Ir2 | e_cr |", "|---|---|---|---|---|---|"]
        crit = r["config"]["critical"]
        for name, e in r["summary"]["e_cr"].items():
            p = dict(zip(("f", "g", "Ir1", "Ir2"), r["summary"]["cases"][name], strict=True))
            ecr = elliptic.critical_eccentricity_text(e, float(crit["rtol"]), float(crit["bracket"][1]))
            L.append(f"| {name} | {p['f']:g} | {p['g']:g} | {p['Ir1']:.3g} | {p['Ir2']:.3g} | {ecr} |")
        L += ["", f"Floquet charts: {r['summary']['chart_points']} points in {r['summary']['chart_seconds']:.1f} s "
              "(one process).", "", "![elliptic charts](elliptic_charts.png)", "",
              "![elliptic responses](elliptic_response.png)", "",
              f"Config: `{configs.config_label(r['config']['_path'])}` (sha256 `{r['config']['_sha256'][:12]}`); "
              f"{r['seconds']:.1f} s.", ""]
    if "stiffness" in results:
        r = results["stiffness"]
        L += ["## Beyond the paper's figures: the rigidity parameter over the paper's range", "",
              "The paper gives C = 1e3 to 1e9 for near-Earth systems and up to 1e11 in geosynchronous orbits; its "
              "figures stop at 1e5. From the paper's kick (alpha1' = 0.01), the passive run over "
              f"{float(r['config']['orbits']):g} orbit at each C with the default method and with `method=\"events\"` "
              "(docs/real-tethers.md). Costs are this run's wall times (one process); switches are the tethers' "
              "slack/taut transitions (counted by the events integrator; for the default method on the samples, "
              "a lower bound), which every method that resolves the bounces must pay for; beyond the "
              "predictability horizon (docs/real-tethers.md) the responses are samples of a chaotic motion.", "",
              stiffness.table_markdown(r["summary"]), "", "![stiffness](stiffness.png)", "",
              f"Config: `{configs.config_label(r['config']['_path'])}` (sha256 `{r['config']['_sha256'][:12]}`); "
              f"{r['seconds']:.1f} s.", ""]
    figs = [s for s in results if s not in ("table1", "elliptic", "stiffness")]
    if figs:
        L += ["## Figures", ""]
        for s in figs:
            r = results[s]
            L += [f"### {s}", "", FIGURE_TEXT.get(s, ""), "", f"![{s}]({s}.png)", "",
                  f"Config: `{configs.config_label(r['config']['_path'])}` "
                  f"(sha256 `{r['config']['_sha256'][:12]}`); "
                  f"{r['seconds']:.1f} s.", ""]
    if "stability_maps" in results:
        L += ["### Eq. 13 against the exact region, point by point", "",
              "| system | map | points | Eq. 13 matches | Eq. 13 stable but exactly unstable | "
              "Eq. 13 unstable but exactly stable |", "|---|---|---|---|---|---|"]
        for f in results["stability_maps"]["findings"]:
            L.append(f"| {f['system']} | {f['map']} | {f['points']} | {100 * f['eq13_match']:.2f} % | "
                     f"{100 * f['eq13_says_stable_but_unstable']:.2f} % | "
                     f"{100 * f['eq13_says_unstable_but_stable']:.2f} % |")
        L.append("")
    L += ["## Files", ""]
    for s, r in results.items():
        L.append(f"- {s}: " + ", ".join(f"`{Path(f).name}`" for f in r["files"]))
    L += ["- `claims.json`: every claim with its raw numbers", "",
          "Known reading choices (docs/equations.md): garbled caption symbols are decoded (`I_t0`, `I_r0` = l_t0; `u`, "
          "`a-dot` = a_hat); Table 1's light-medium inertias are corrected so that Ir = 1 as printed; the shuttle's "
          "satellite-2 inertias give Ir2 = 0.405 (printed 0.3) and are used as given (`twinsat_gym.presets`). "
          "The paper integrated with a variable-step Adams method (NAG D02CBF) and its figures are not in the text, "
          "so only their stated trends and numbers are checked.", ""]
    path = out / "report.md"
    path.write_text("\n".join(L))
    return path


def copy_docs(out: Path, docs: Path) -> list:
    """Copy the figures of :data:`PUBLISHED_FIGURES` and the report into the documentation folder.

    The report becomes ``reproduction.md``, with its figure links rewritten to the generated files.

    Parameters
    ----------
    out : pathlib.Path
        The run's output folder.
    docs : pathlib.Path
        The documentation folder.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    docs = outputs.ensure_dir(docs)
    files = []
    for name in PUBLISHED_FIGURES:
        if (out / f"{name}.png").exists():
            shutil.copyfile(out / f"{name}.png", docs / f"{name}.png")
            files.append(docs / f"{name}.png")
    text = (out / "report.md").read_text()
    published = {f"{name}.png" for name in PUBLISHED_FIGURES}
    text = re.sub(r"!\[[^\]]*\]\(([^)/]+\.png)\)",
                  lambda m: m.group(0) if m.group(1) in published else
                  f"*(`{m.group(1)}` is written to the output directory by the command above; not committed.)*", text)
    head = ("<!-- Generated by `twinsat reproduce` (twinsat_gym/reproduction/reproduce.py); do not edit by hand. "
            "Regenerate with the command below. -->\n\n")
    (docs / "reproduction.md").write_text(head + text)
    files.append(docs / "reproduction.md")
    return files


def run(args) -> int:
    """Run ``twinsat reproduce``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`).

    Returns
    -------
    int
        Exit code, 0.
    """
    ctx = outputs.Context(command=command_line(args), config_dir=Path(args.config_dir), progress=not args.no_progress)
    steps = tuple(args.only) if args.only else STEPS
    res = run_all(args.out, args.quick, steps, ctx, **engine_arguments(args))
    out = Path(args.out)
    summ = cl.summary(res["claims"])
    print(f"wrote {res['report']} ({res['seconds']:.1f} s): {summ['agree']} of {summ['n']} claims agree")
    for c in res["claims"]:
        if not c.agree:
            print(f"  disagrees: {c.id}: paper {c.paper}; ours {c.ours}")
    if args.docs:
        for f in copy_docs(out, Path(args.docs)):
            print(f"wrote {f}")
    print(json.dumps({"report": str(res["report"]), "files": sorted(str(p.name) for p in out.iterdir())}))
    return 0
