"""Beyond the paper: three axes (``docs/three-axis.md``, "Stability maps and margins").

``run(out_dir, quick)`` reads ``configs/paper/three_axis.yaml`` and writes ``three_axis.png``, with
its JSON: the spatial model's three-axis stability margin for the paper's geometry over the
satellites' classical inertia plane (k1, k3), and over the radial attachment offset h against the
roll-inertia ratio jz for the paper's Ir = 1. It also writes ``three_axis_critical.csv``
(+ provenance; the critical radial offsets, the growth rate without offset and the margin at twice
h_cr) and returns ``{"files", "claims", "summary"}``. Its checks are the statements of issue 28's
first answer (the paper has no roll or yaw). The fuller maps, the cross-track offsets and the
Floquet analysis come from ``scripts/three_axis_maps.py``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .. import provenance
from ..analysis import analyze_stability
from ..spatial import SpatialParams, linear_modes, radial_attachments
from ..spatial.stability import critical_radial_offset_curve, stability_map, stability_margin
from . import configs, outputs
from .claims import Claim

NAME = "three_axis"
KEYS = ("system", "inertia_map", "radial_map", "radial_jz")


def draw_map(ax, m, title: str, vmax: float = 2.0):
    """Draw a :class:`~twinsat_gym.spatial.stability.StabilityMap`: the signed margin as colour (red
    unstable, blue stable), the stability boundary in black, stable points that are not energy
    minima hatched.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes.
    m : StabilityMap
        The map.
    title : str
        The axes' title.
    vmax : float
        Colour range of the margin, +-vmax orbit rates.

    Returns
    -------
    matplotlib.collections.QuadMesh
        The colour mesh (for a colour bar).
    """
    from matplotlib.colors import TwoSlopeNorm

    z = np.where(m.valid, np.clip(m.margin, -vmax, vmax), np.nan)
    pc = ax.pcolormesh(m.x, m.y, z, shading="nearest", cmap="RdBu", norm=TwoSlopeNorm(0.0, -vmax, vmax))
    ax.contour(m.x, m.y, m.stable.astype(float), levels=[0.5], colors="k", linewidths=1.2)
    gyro = m.valid & m.stable & ~m.definite
    if gyro.any():
        ax.contourf(m.x, m.y, gyro.astype(float), levels=[0.5, 1.5], colors="none", hatches=["///"])
    ax.set_xlabel(m.x_name)
    ax.set_ylabel(m.y_name)
    ax.set_title(title, fontsize=9)
    return pc


def _grid(cfg: dict, key: str, name: str) -> np.ndarray:
    spec = cfg[key].get(name) if isinstance(cfg[key], dict) else None
    if not (isinstance(spec, (list, tuple)) and len(spec) == 3):
        raise ValueError(f"{configs.where(cfg, f'{key}.{name}')} must be [start, stop, num]")
    return np.linspace(configs.number(spec[0], f"{key}.{name}[0]"), configs.number(spec[1], f"{key}.{name}[1]"),
                       int(configs.number(spec[2], f"{key}.{name}[2]", lo=2, integer=True)))


def run(out_dir, quick: bool = False, context: outputs.Context | None = None) -> dict:
    """Make the three-axis stability maps and check issue 28's first answer.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Folder of the outputs.
    quick : bool
        Use the config's coarser grids.
    context : Context, optional
        Where the run came from (:class:`~twinsat_gym.reproduction.outputs.Context`; default one
        naming this call).

    Returns
    -------
    dict
        ``name``, ``files``, ``claims``, ``summary`` (the numbers behind the claims), ``config``
        and ``seconds`` (wall time, s).
    """
    t0 = time.perf_counter()
    ctx = outputs.default_context(context, NAME, out_dir, quick)
    out = outputs.ensure_dir(out_dir)
    cfg = configs.load_config(NAME, quick, ctx, required=KEYS)
    pl = configs.system(cfg, "system", cfg["system"])
    ma = stability_map(pl, x=("k1", _grid(cfg, "inertia_map", "k1")), y=("k3", _grid(cfg, "inertia_map", "k3")),
                       progress=ctx.progress)
    mb = stability_map(pl, x=("jz", _grid(cfg, "radial_map", "jz")), y=("h", _grid(cfg, "radial_map", "h")),
                       progress=ctx.progress)
    jz_list = [configs.number(v, "radial_jz", lo=0.0, hi=1.0) for v in cfg["radial_jz"]]
    h_cr = critical_radial_offset_curve(pl, "jz", jz_list, tol=1e-5)

    # claim 1: the paper's geometry holds pitch (planar) but not roll and yaw
    modes = linear_modes(pl)
    pitch_ok = analyze_stability(pl).stable
    c1 = Claim("three_axis.paper_pitch_not_roll_yaw", "issue 28 (beyond the paper)",
               "The paper's geometry holds pitch but not roll and yaw (Ir = 1: no first-order tether roll or yaw "
               "stiffness)", "(the paper treats pitch only)",
               f"planar stable: {pitch_ok}; spatial growth {modes.growth:.4f} per orbit rate ({modes.dominant[0]})",
               bool(pitch_ok and not modes.stable and modes.dominant[0] in ("roll1", "roll2", "yaw1", "yaw2")),
               "planar equilibrium stable, spatial one unstable with a roll or yaw mode growing fastest",
               values={"growth": modes.growth, "mode": modes.dominant[0]})
    # claim 2: with the paper's geometry, pitch-axis-largest satellites (k1, k3 > 0) are three-axis stable
    q1 = (ma.x[None, :] > 0) & (ma.y[:, None] > 0) & ma.valid
    share = float(np.mean(ma.stable[q1] & ma.definite[q1])) if q1.any() else float("nan")
    outside = ma.valid & ~q1 & ma.stable & ma.definite
    c2 = Claim("three_axis.pitch_axis_largest_stable", "docs/three-axis.md, map (a)",
               "With the paper's geometry, satellites whose pitch axis has the largest inertia (k1 > 0, k3 > 0) are "
               "stable in three axes, as energy minima; nowhere else is an energy minimum", "(beyond the paper)",
               f"{100 * share:.0f} % of the quadrant's {int(q1.sum())} points; {int(outside.sum())} energy minima "
               "outside it", bool(share == 1.0 and not outside.any()),
               "every valid point with k1, k3 > 0 stable and K positive definite; none outside",
               values={"share": share, "outside": int(outside.sum())})
    # claim 3: a radial offset above h_cr restores three axes for jz < 1, bracketed by the verdicts
    brackets = []
    for jz, hc in zip(jz_list, h_cr, strict=True):
        sp_ = SpatialParams(pl, jz1=jz, jz2=jz)
        brackets.append(bool(np.isfinite(hc) and stability_margin(radial_attachments(sp_, 1.05 * hc)).stable
                             and not stability_margin(radial_attachments(sp_, 0.95 * hc)).stable))
    c3 = Claim("three_axis.radial_offset_restores", "issue 28; docs/three-axis.md, map (b)",
               "Attachment points offset towards the other satellite restore roll: above h_cr the paper's satellites "
               "(Ir = 1, roll inertia below pitch) are stable in three axes", "(beyond the paper)",
               ", ".join(f"jz {jz:g}: h_cr {hc:.3f}" for jz, hc in zip(jz_list, h_cr, strict=True)),
               all(brackets), "unstable at 0.95 h_cr and stable at 1.05 h_cr for every jz listed",
               values={"jz": jz_list, "h_cr": [float(v) for v in h_cr]})
    claims = [c1, c2, c3]

    rec = provenance.record({"config": configs.config_label(cfg["_path"]), "quick": bool(quick)},
                            command=ctx.command)
    rows = []
    for jz, hc in zip(jz_list, h_cr, strict=True):
        sp_ = SpatialParams(pl, jz1=jz, jz2=jz)
        at0, at2 = stability_margin(sp_), stability_margin(radial_attachments(sp_, 2.0 * hc))
        rows.append({"jz": jz, "Ir": pl.Ir1, "h_cr": float(hc), "growth_at_h0": at0.growth, "mode_at_h0": at0.mode,
                     "margin_at_2h_cr": at2.margin, "definite_at_2h_cr": at2.definite, "mode_at_2h_cr": at2.mode})
    csv_files = provenance.write_csv(Path(out) / f"{NAME}_critical.csv", list(rows[0]), rows, rec,
                                     float_format=".6g")
    summary = {"growth": modes.growth, "quadrant_share": share,
               "h_cr": {str(jz): float(hc) for jz, hc in zip(jz_list, h_cr, strict=True)}}
    files = outputs.save_figure(_plot(cfg, ma, mb, jz_list, h_cr), Path(out) / f"{NAME}.png", cfg, ctx,
                                extra={"claims": [c.to_dict() for c in claims], "summary": summary})
    return {"name": NAME, "files": [*files, *csv_files], "claims": claims, "summary": summary, "config": cfg,
            "seconds": time.perf_counter() - t0}


def _plot(cfg, ma, mb, jz_list, h_cr):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 2, figsize=(11, 4.8))
    pc = draw_map(axs[0], ma, "the paper's geometry over the inertia plane (k1, k3)")
    draw_map(axs[1], mb, "radial offset h against jz, Ir = 1 (k1 = -1)")
    axs[1].plot(jz_list, h_cr, "o--", color="gold", lw=1.5, label="h_cr (bisection)")
    axs[1].legend(loc="upper right", fontsize=7)
    fig.colorbar(pc, ax=axs, shrink=0.8, label="signed margin (orbit rates)")
    fig.suptitle(cfg.get("title", NAME), fontsize=10)
    return fig
