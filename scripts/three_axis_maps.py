"""Three-axis stability maps with margins, critical offsets and spatial Floquet stability
(``docs/three-axis.md``, "Stability maps and margins"): writes PNG figures and CSVs (each with its
``.provenance.json``) into one folder.

    python scripts/three_axis_maps.py                                  # docs/results/three-axis
    python scripts/three_axis_maps.py --quick --out /tmp/three-axis     # coarse grids, no e_cr bisection

Maps (the paper's C = 1e4, l_t0 = 5, a_hat = 0.1, class 1; both satellites alike):
(a) the paper's geometry over the classical inertia plane (k1, k3); (b) radial offset h against the
roll-inertia ratio jz for the paper's Ir = 1, with the critical-offset curve; (c) cross-track offset
w against h, with the pairs along track (turned out of the plane) and across track. Then a table
of critical offsets, a table of "crossed pairs" (satellite 1's pair along track, satellite 2's
across), the Floquet multipliers against the eccentricity, and critical eccentricities.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/results/three-axis", help="output folder (default docs/results/three-axis)")
    ap.add_argument("--quick", action="store_true", help="coarse grids, the Floquet scan at three eccentricities, "
                    "no critical-eccentricity bisection")
    return ap.parse_args(argv)


def _map_rows(m):
    return [dict(r) for r in m.rows()]


def main(argv=None) -> int:
    args = parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import twinsat_gym as tg
    from twinsat_gym import provenance, spatial
    from twinsat_gym.reproduction.three_axis import draw_map
    from twinsat_gym.spatial import SpatialParams
    from twinsat_gym.spatial import periodic as sfl
    from twinsat_gym.spatial import stability as st

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rec = provenance.record({"quick": bool(args.quick)})
    t0 = time.perf_counter()
    pl = tg.SystemParams()
    n = 20 if args.quick else 60  # even: no grid point exactly on k1 = 0 or k3 = 0 (marginal)

    # (a) the paper's geometry over (k1, k3)
    k = np.linspace(-0.98, 0.98, n)
    ma = st.stability_map(pl, x=("k1", k), y=("k3", k), progress=True)
    # (b) radial offset h against jz at Ir = 1
    mb = st.stability_map(pl, x=("jz", np.linspace(0.05, 1.95, n)), y=("h", np.linspace(0.0, 2.4, n)), progress=True)
    jz_curve = np.linspace(0.05, 0.95, 10 if args.quick else 19)
    h_cr = st.critical_radial_offset_curve(pl, "jz", jz_curve, h_max=2.4, tol=1e-4)
    # (c) cross-track offset w against h
    nc = 21 if args.quick else 41
    mc = st.stability_map(pl, x=("w", np.linspace(0.0, 1.0, nc)), y=("h", np.linspace(0.0, 1.2, nc)), along=True,
                          progress=True)
    md = st.stability_map(st.cross_track_attachments(pl, 0.0, 0.0, along=False), x=("w", np.linspace(0.0, 1.0, nc)),
                          y=("h", np.linspace(0.0, 1.2, nc)), along=False, progress=True)
    for name, m in (("map_paper_k1_k3", ma), ("map_radial_jz_h", mb), ("map_cross_track_w_h", mc),
                    ("map_across_track_pair_w_h", md)):
        rows = _map_rows(m)
        provenance.write_csv(out / f"{name}.csv", list(rows[0]), rows, rec, float_format=".8g")

    fig, axs = plt.subplots(2, 2, figsize=(11, 9))
    pcs = [draw_map(axs[0, 0], ma, "(a) the paper's geometry: satellites' classical inertia plane"),
           draw_map(axs[0, 1], mb, "(b) radial offset h, the paper's Ir = 1 (k1 = -1)")]
    axs[0, 0].plot([-1, 1], [-1, 1], "k:", lw=0.8)
    axs[0, 0].annotate("k1 = k3 (pitch neutral)", (0.45, 0.5), fontsize=7, rotation=40)
    axs[0, 1].plot(jz_curve, h_cr, "--", color="gold", lw=1.8, label="h_cr (bisection)")
    axs[0, 1].axvline(1.0, color="k", ls=":", lw=0.8)
    axs[0, 1].legend(loc="upper right", fontsize=7)
    pcs.append(draw_map(axs[1, 0], mc, "(c) cross-track offset w, pairs turned out of plane (along track kept)"))
    pcs.append(draw_map(axs[1, 1], md, "(c') pairs across track (no along-track offset)"))
    fig.colorbar(pcs[0], ax=axs, shrink=0.6, label="signed margin (orbit rates): -growth rate | spectral gap")
    fig.text(0.01, 0.005, provenance.footer(rec), fontsize=6)
    fig.savefig(out / "stability_maps.png", dpi=110)
    plt.close(fig)
    print(f"maps written ({time.perf_counter() - t0:.0f} s)", flush=True)

    # critical offsets
    crit = []
    for jz in (0.2, 0.5, 0.8, 0.95):
        sp_ = SpatialParams(pl, jz1=jz, jz2=jz)
        hc = spatial.critical_radial_offset(sp_)
        pt = st.stability_margin(spatial.radial_attachments(sp_, 2 * hc))
        crit.append({"system": f"Ir = 1, jz = {jz:g}", "quantity": "h_cr", "value": hc,
                     "margin_at_2x": pt.margin, "definite_at_2x": pt.definite, "mode_at_2x": pt.mode})
    for h in (0.5, 0.6, 0.8, 1.0):
        try:
            wc = st.critical_cross_track_offset(pl, h=h, w_max=1.0, tol=1e-5)
        except ValueError:
            wc = math.nan
        crit.append({"system": f"Ir = 1, jz = 0.5, h = {h:g}", "quantity": "w_max_stable", "value": wc,
                     "margin_at_2x": math.nan, "definite_at_2x": "", "mode_at_2x": ""})
    for h in (0.0, 0.3):
        try:
            wc = st.critical_cross_track_offset(pl, h=h, w_max=2.0, tol=1e-5)
        except ValueError:
            wc = math.nan  # no change of verdict: no stabilizing cross-track offset
        crit.append({"system": f"Ir = 1, jz = 0.5, h = {h:g}", "quantity": "w_cr (stabilizing)", "value": wc,
                     "margin_at_2x": math.nan, "definite_at_2x": "", "mode_at_2x": ""})
    provenance.write_csv(out / "critical_offsets.csv", list(crit[0]), crit, rec, float_format=".6g")

    # (d) crossed pairs: satellite 1's pair along track (the paper's), satellite 2's across track
    # (w2 = a_hat keeps the four points at one distance from their centres, so all tethers are taut;
    # a farther pair with equal unstretched lengths leaves the nearer one slack)
    crossed = []
    for h in (0.0, 0.3, 0.5, 0.6, 0.7, 0.8, 1.0):
        for w2 in (0.1, 0.2):
            d = spatial.planar_attachments(pl)
            d[:2, 1], d[2:, 1] = h, -h
            d[2:, 2] = 0.0
            d[2, 0], d[3, 0] = w2, -w2
            pt = st.stability_margin(SpatialParams(pl, attachments=d))
            crossed.append({"h": h, "w2": w2, "taut": pt.taut, "stable": pt.stable, "margin": pt.margin,
                            "definite": pt.definite, "mode": pt.mode})
    provenance.write_csv(out / "crossed_pairs.csv", list(crossed[0]), crossed, rec, float_format=".6g")
    print(f"critical offsets written ({time.perf_counter() - t0:.0f} s)", flush=True)

    # Floquet against e for the radial design h = 1 (and two inertias)
    designs = {"Ir = 1, jz = 0.5, h = 1": spatial.radial_attachments(pl, 1.0),
               "Ir = 1, jz = 0.2, h = 1": spatial.radial_attachments(SpatialParams(pl, jz1=0.2, jz2=0.2), 1.0),
               "k1 = 0.5, k3 = 0.2, paper geometry": st.with_value(st.with_value(pl, "k1", 0.5), "k3", 0.2)}
    es = np.array([0.0, 0.01, 0.02]) if args.quick else np.round(np.arange(0.0, 0.1001, 0.005), 4)
    fl_rows = []
    for label, sp_ in designs.items():
        guess, M = None, None
        for e in es:
            f = sfl.floquet(sp_.replace(planar=sp_.planar.replace(eccentricity=float(e))), guess=guess, newton_matrix=M)
            fl_rows.append({"design": label, "e": float(e), "converged": f.converged, "taut": f.taut,
                            "stable": f.stable, "planar_max_modulus": f.planar_max_modulus,
                            "out_of_plane_max_modulus": f.out_of_plane_max_modulus})
            print(f"  {label} e={e:g}: {f.message}, |mu| planar {f.planar_max_modulus:.8f}, "
                  f"out of plane {f.out_of_plane_max_modulus:.8f}", flush=True)
            if f.state0 is None:
                break
            guess, M = f.state0, f.monodromy
    provenance.write_csv(out / "floquet_scan.csv", list(fl_rows[0]), fl_rows, rec, float_format=".10g")
    fig, ax = plt.subplots(figsize=(7, 4))
    for label in designs:
        r = [x for x in fl_rows if x["design"] == label and x["converged"]]
        e = [x["e"] for x in r]
        ax.semilogy(e, [max(x["out_of_plane_max_modulus"] - 1, 1e-9) for x in r], "o-", label=f"{label}: out of plane")
        ax.semilogy(e, [max(x["planar_max_modulus"] - 1, 1e-9) for x in r], "x--", label=f"{label}: planar")
    ax.axhline(sfl.FLOQUET_TOL, color="k", ls=":", lw=0.8)
    ax.set_xlabel("eccentricity e")
    ax.set_ylabel("max |multiplier| - 1 (floor 1e-9)")
    ax.legend(fontsize=6)
    ax.set_title("Floquet multipliers of the forced periodic orbit (spatial model)", fontsize=9)
    fig.text(0.01, 0.005, provenance.footer(rec), fontsize=5)
    fig.tight_layout()
    fig.savefig(out / "floquet_scan.png", dpi=110)
    plt.close(fig)

    if not args.quick:
        from twinsat_gym.analysis import critical_eccentricity as planar_ecr

        ecr = [{"design": "planar model, paper geometry (class 1)", "model": "planar",
                "e_cr": planar_ecr(pl, rtol=1e-2)}]
        for label, sp_ in designs.items():
            try:
                v = sfl.critical_eccentricity(sp_, bracket=(0.0, 0.1), step=0.005, rtol=1e-2)
            except ValueError:
                v = math.nan
            ecr.append({"design": label, "model": "spatial", "e_cr": v})
            print(f"  e_cr {label}: {v:.4g}", flush=True)
        provenance.write_csv(out / "critical_eccentricity.csv", list(ecr[0]), ecr, rec, float_format=".4g")
    print(f"done ({time.perf_counter() - t0:.0f} s): {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
