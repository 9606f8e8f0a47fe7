"""Tests of ``twinsat reproduce`` (issue 4): every figure function in quick mode, the claims'
verdicts (the same objects the report prints), the report itself, and the fast sweep helpers
against the library functions they stand in for.

One quick run of all steps is shared by the module (``quick_run``); it takes ~15 s on 2 cores.
"""

from __future__ import annotations

import csv
import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from twinsat_gym.analysis import eq13_conditions, stability_map
from twinsat_gym.presets import CLASS1, CLASS2
from twinsat_gym.reproduction import claims as cl
from twinsat_gym.reproduction import configs, grids, outputs, reproduce, stability_maps
from twinsat_gym.simulate import simulate

#: the verdict each claim must have. The False ones are real disagreements with the paper,
#: explained in the report: the approximate C_cr = 750 (exact 894.4), the light pair's printed
#: (L_0)_min (0.9 m < exact 0.908 m), and the non-monotone amplitude in l_t0 past l_t0 ~ 5.
EXPECTED = {
    "fig2.small_amplitude": True, "fig2.low_all_cases": True, "fig2.beta_rate_larger": True,
    "fig3.ir_nearly_same": True,
    "fig4.stability": True, "fig4.longer_smaller": True,
    "fig5.C700_unstable": True, "fig5.C_crit_eq13_first": True, "fig5.C_crit_exact": False,
    "fig5.amplitude_falls": True, "fig5.rigid_like": True,
    "table1.L_ref": True, "table1.L0_min_eq13": True, "table1.L0_min_exact": False, "table1.short_tethers": True,
    "fig6.fraction_of_degree": True, "fig6.beta_rate_larger": True,
    "fig7.ir_low": True, "fig7.lt0_crit": True, "fig7.lt0_marginal": False, "fig7.a_crit": True,
    "fig7.a_little_effect": True,
    "maps.eq13_class1": True,
    "elliptic.e001_pitch": True,
    "elliptic.e003_slack_tumble": True,
    "elliptic.periodic_stable_0025": True,
    "stiffness.slack_from_1e6": True,
    "stiffness.events_jacobi": True,
    "three_axis.paper_pitch_not_roll_yaw": True, "three_axis.pitch_axis_largest_stable": True,
    "three_axis.radial_offset_restores": True,
}


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce_quick")
    ctx = outputs.Context(command=f"pytest tests/test_reproduce.py (quick, out {out})", progress=False)
    return reproduce.run_all(out, quick=True, context=ctx), out


def _claims(quick_run, step):
    return {c.id: c for c in quick_run[0]["results"][step]["claims"]}


# ----------------------------------------------------------------------------- per figure
@pytest.mark.parametrize("step", reproduce.STEPS)
def test_each_step_writes_its_files_and_expected_verdicts(quick_run, step):
    res = quick_run[0]["results"][step]
    assert res["files"], step
    for f in res["files"]:
        assert Path(f).is_file() and Path(f).stat().st_size > 200, f
    got = {c.id: c.agree for c in res["claims"]}
    assert got, f"{step} checks no claim"
    for cid, agree in got.items():
        assert cid in EXPECTED, f"new claim {cid}: add its expected verdict to EXPECTED"
        assert agree is EXPECTED[cid], f"{cid}: {res['claims']}"


def test_all_expected_claims_present(quick_run):
    ids = [c.id for c in quick_run[0]["claims"]]
    assert sorted(ids) == sorted(EXPECTED)
    assert len(ids) == len(set(ids))


def test_every_figure_png_exists(quick_run):
    out = quick_run[1]
    for name in ("fig2", "fig3", "fig4", "fig5", "fig6", "fig7", "stability_maps"):
        png = out / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        side = (out / f"{name}.json").read_text()
        assert "pytest tests/test_reproduce.py" in side and "config_sha256" in side


def test_response_numbers(quick_run):
    c2 = _claims(quick_run, "fig2")
    assert c2["fig2.small_amplitude"].values["max_deg"] == pytest.approx(0.113, abs=0.005)
    assert c2["fig2.beta_rate_larger"].values["ratio"] == pytest.approx(4.0, abs=0.3)
    c3 = _claims(quick_run, "fig3")
    assert 0.05 < c3["fig3.ir_nearly_same"].values["spread"] < 0.2
    c4 = quick_run[0]["results"]["fig4"]["summary"]
    by = {(r["system"].split(" (")[0], r["params"]["lt0"]): r for r in c4}
    assert not by[("class 1", 2.0)]["stable_exact"] and by[("class 1", 2.0)]["growth_rate"] == pytest.approx(0.2204,
                                                                                                             rel=1e-3)
    assert by[("class 2", 2.0)]["stable_exact"] and by[("class 2", 2.0)]["stable_simulated"]
    for r in c4:  # the passive runs conserve the Jacobi integral
        if r["stable_exact"]:
            assert r["jacobi_rel_drift"] < 1e-6, r


def test_critical_values(quick_run):
    c5 = _claims(quick_run, "fig5")
    assert c5["fig5.C_crit_exact"].values["ours"] == pytest.approx(894.44, rel=1e-4)
    assert c5["fig5.C_crit_exact"].values["eq13_all"] == pytest.approx(750.0 / 0.84, rel=1e-6)
    assert c5["fig5.C_crit_eq13_first"].values["ours"] == pytest.approx(750.0, rel=1e-6)
    c7 = _claims(quick_run, "fig7")
    assert c7["fig7.a_crit"].values["ours"] == pytest.approx(0.029883, rel=1e-4)
    assert c7["fig7.lt0_crit"].values["ours"] == pytest.approx(2.03360, rel=1e-4)
    assert c7["fig7.lt0_crit"].values["sweep_consistent"] and c7["fig7.a_crit"].values["sweep_consistent"]
    crit = {r["quantity"].split(" (")[0] + r["quantity"][-8:]: r for r in quick_run[0]["extra"]["critical"]}
    class2 = [r for r in quick_run[0]["extra"]["critical"] if "class 2" in r["quantity"]][0]
    assert class2["exact"] == pytest.approx(1.35733, rel=1e-4)
    assert class2["eq13_paper"] == pytest.approx(math.sqrt(3.0), rel=1e-8)
    assert len(crit) == 4


def test_table1_csv(quick_run):
    out = quick_run[1]
    with open(out / "table1.csv", newline="") as fh:  # a plain CSV: header row, then data
        rows = list(csv.DictReader(fh))
    side = json.loads((out / "table1.provenance.json").read_text())
    assert side["file"] == "table1.csv" and side["rows"] == len(rows) and side["columns"] == list(rows[0])
    assert side["provenance"]["config_file"].endswith("table1.yaml") and side["provenance"]["command"]
    arr = np.genfromtxt(out / "table1.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    assert arr.shape == (len(rows),) and np.all(arr["L_ref_m"] > 0)
    assert [r["system"] for r in rows] == ["light", "medium", "heavy", "light-medium", "shuttle"]
    for col in ("system", "L_ref_m", "L0_min_m_paper", "L0_min_m_approx", "L0_min_m_exact", "m1_kg", "Iz2_kgm2", "Ir1"):
        assert col in rows[0]
    by = {r["system"]: r for r in rows}
    # Eq. 13: L_ref sqrt(2k - a^2), k = 2 for class 1, 1.5 for class 2
    assert float(by["light"]["L0_min_m_approx"]) == pytest.approx(math.sqrt(0.2) * math.sqrt(4 - 0.01), rel=1e-9)
    assert float(by["light-medium"]["L0_min_m_approx"]) == pytest.approx(math.sqrt(3 - 0.01), rel=1e-9)
    assert float(by["light"]["lt0_cr_exact"]) == pytest.approx(2.03360, rel=1e-4)
    assert float(by["heavy"]["lt0_cr_exact"]) == pytest.approx(1.0802, rel=1e-3)
    assert float(by["shuttle"]["L0_min_m_paper"]) == 23.0
    assert float(by["light"]["L0_min_m_exact"]) > 0.9  # the printed light value is (slightly) short


# ----------------------------------------------------------------------------- report
def test_report_rows_match_claims(quick_run):
    text = quick_run[0]["report"].read_text()
    claims = quick_run[0]["claims"]
    rows = [line for line in text.splitlines() if re.match(r"^\| \d+ \|", line)]
    assert len(rows) == len(claims)
    for line, c in zip(rows, claims, strict=True):
        cells = [x.strip() for x in re.split(r"(?<!\\)\|", line)[1:-1]]
        assert cells[5] == ("yes" if c.agree else "**no**"), (line, c.id)
    summ = cl.summary(claims)
    assert f"**{summ['agree']} of {summ['n']} checkable claims agree; {summ['disagree']} do not.**" in text


def test_report_content(quick_run):
    text = quick_run[0]["report"].read_text()
    assert "pytest tests/test_reproduce.py" in text  # the exact command
    assert "numpy " in text and "numba " in text and "twinsat_gym 0.1.0" in text
    for name in ("fig2", "fig3", "fig4", "fig5", "fig6", "fig7", "stability_maps"):
        assert f"![{name}]({name}.png)" in text
    # the approximate C criterion differs from the exact one: both numbers are shown
    assert "894.4" in text and "750" in text and "the approximate criterion differs" in text
    for cid in ("fig5.C_crit_exact", "table1.L0_min_exact", "fig7.lt0_marginal"):
        assert f"**{cid}**" in text  # listed among the disagreements with the reason


def test_copy_docs(quick_run, tmp_path):
    files = reproduce.copy_docs(quick_run[1], tmp_path / "docs")
    for name in reproduce.PUBLISHED_FIGURES:
        assert (tmp_path / "docs" / f"{name}.png").is_file()
    md = (tmp_path / "docs" / "reproduction.md").read_text()
    assert "![fig2](fig2.png)" in md and "![stiffness](stiffness.png)" in md and "![fig3](fig3.png)" not in md
    assert "(elliptic_charts.png)" not in md and "`elliptic_charts.png` is written to the output directory" in md
    assert sorted(f.name for f in files) == ["fig2.png", "reproduction.md", "stiffness.png"]


def test_cli_help_and_subset(tmp_path, capsys):
    from twinsat_gym.cli import main

    with pytest.raises(SystemExit) as ex:
        main(["reproduce", "--help"])
    assert ex.value.code == 0
    assert "--quick" in capsys.readouterr().out
    out = tmp_path / "r"
    assert main(["reproduce", "--quick", "--out", str(out), "--only", "table1", "--no-progress"]) == 0
    text = (out / "report.md").read_text()
    assert "`twinsat reproduce --quick --out " in text and "--only table1`" in text
    assert (out / "table1.csv").is_file() and not (out / "fig2.png").exists()


# ----------------------------------------------------------------------------- configs
def _config_copy(tmp_path):
    d = tmp_path / "cfg"
    shutil.copytree(configs.CONFIG_DIR, d)
    return d


def test_config_validation(tmp_path):
    from twinsat_gym.reproduction import fig2

    d = _config_copy(tmp_path)
    text = (d / "fig2.yaml").read_text()
    (d / "fig2.yaml").write_text(text + "colour: red\n")
    with pytest.raises(ValueError, match="unknown key.*colour"):
        fig2.run(tmp_path / "o", quick=True, context=outputs.Context(config_dir=d))
    (d / "fig2.yaml").write_text(text.replace("orbits: 10,", "orbits: -1,"))
    with pytest.raises(ValueError, match=r"run\.orbits=-1 is outside the allowed range"):
        fig2.run(tmp_path / "o", quick=False, context=outputs.Context(config_dir=d))
    (d / "fig2.yaml").write_text(text.replace("Ir1: 1.0, Ir2: 1.0, lt0: 5.0, a_hat: 0.1}", "Ir1: 2.0, Ir2: 1.0, "
                                              "lt0: 5.0, a_hat: 0.1}", 1))
    with pytest.raises(ValueError, match="Ir1=2.0 is outside the allowed range"):
        fig2.run(tmp_path / "o", quick=True, context=outputs.Context(config_dir=d))
    with pytest.raises(ValueError, match="does not exist"):
        fig2.run(tmp_path / "o", quick=True, context=outputs.Context(config_dir=tmp_path / "nowhere"))


def test_quick_overrides_merge(tmp_path):
    ctx = outputs.Context()
    full = configs.load_config("fig7", False, ctx, required=("system", "rates0", "sweeps", "run"))
    quick = configs.load_config("fig7", True, ctx, required=("system", "rates0", "sweeps", "run"))
    assert quick["sweeps"]["lt0"]["num"] < full["sweeps"]["lt0"]["num"]
    assert quick["sweeps"]["lt0"]["start"] == full["sweeps"]["lt0"]["start"]
    assert quick["run"]["rtol"] == full["run"]["rtol"] and quick["run"]["orbits"] < full["run"]["orbits"]
    with pytest.raises(ValueError, match="spacing"):
        configs.grid(full, "x", {"start": 1, "stop": 2, "num": 3, "spacing": "cubic"})


# ----------------------------------------------------------------------------- helpers vs library
def test_stability_grid_matches_library():
    for base in (CLASS1, CLASS2):
        xs, ys = np.linspace(0.05, 8.0, 7), np.geomspace(0.5, 1e5, 6)  # includes invalid (slack) points
        a = stability_map(base, "lt0", xs, "C", ys)
        b = grids.stability_grid(base, "lt0", xs, "C", ys)
        assert np.array_equal(a["valid"], b["valid"]) and (~a["valid"]).any()
        assert np.array_equal(a["stable"], b["stable"]) and a["stable"].any() and (~a["stable"] & a["valid"]).any()
        assert np.allclose(a["growth"][a["valid"]], b["growth"][b["valid"]], atol=1e-9)
    a = stability_map(CLASS1, "Ir", [-1.0, 0.3, 1.0], "a_hat", [0.01, 0.03, 0.2])
    b = grids.stability_grid(CLASS1, "Ir", [-1.0, 0.3, 1.0], "a_hat", [0.01, 0.03, 0.2])
    assert np.array_equal(a["stable"], b["stable"])
    with pytest.raises(ValueError, match="unknown field"):
        grids.stability_rows(CLASS1, {"mass": [1.0]})


def test_the_grids_tether_geometry_is_the_models():
    """stability_rows starts Newton at a closed-form equilibrium separation: the inverse of the model's
    tether length at zero pitch (kernel.tether_length) applied to the symmetric equilibrium's tether
    length; it equals the model's equilibrium (params.equilibrium_length_symmetric)."""
    from twinsat_gym.dynamics import kernel
    from twinsat_gym.params import equilibrium_length_symmetric
    from twinsat_gym.tether import separation

    rng = np.random.default_rng(3)
    for _ in range(50):
        a, r = rng.uniform(0.01, 0.5), rng.uniform(0.6, 10.0)
        sep = float(separation(a, r))
        for sg in (-1.0, 1.0):
            assert kernel.tether_length(a, sep, 0.0, sg) == pytest.approx(r, rel=1e-14)
        p = CLASS1.replace(C=float(10 ** rng.uniform(3, 6)), a_hat=a, lt0=r)
        r_eq = p.lt0 / (1.0 - 3.0 * p.lt0 / (4.0 * p.k * p.C))
        le = equilibrium_length_symmetric(p.C, p.k, p.a, p.l0)
        assert float(separation(p.a_hat, r_eq)) == pytest.approx(le, rel=1e-12)


def test_amplitude_sweep_matches_simulate():
    systems = [CLASS1, CLASS2.replace(lt0=2.5), CLASS1.replace(lt0=2.0)]
    rates = np.array([[0.01, 0, 0, 0], [0.0, 0.02, 0.01, 0], [0.01, 0, 0, 0]])
    got = grids.amplitude_sweep(systems, rates, orbits=3, samples_per_orbit=100, angle_limit_deg=30.0, chunk=2)
    for i, (p, r) in enumerate(zip(systems, rates, strict=True)):
        tr = simulate(p, rates0=r, orbits=3, samples_per_orbit=100, angle_limit_deg=30.0)
        ref = tr.max_amplitudes_deg()
        assert got["amp_deg"][i] == pytest.approx([ref["alpha1"], ref["alpha2"], ref["beta"]], rel=1e-9)
        assert got["status"][i] == tr.status
    assert got["status"][2] == 1  # class 1 at l_t0 = 2 tumbles
    with pytest.raises(ValueError, match="rates0 must have shape"):
        grids.amplitude_sweep(systems, np.zeros((2, 4)))


def test_eq13_grid_and_boundaries_match_library():
    rng = np.random.default_rng(0)
    for p0 in (CLASS1, CLASS2):
        for _ in range(40):
            p = p0.replace(C=float(10 ** rng.uniform(2, 6)), a_hat=float(rng.uniform(0.005, 0.3)),
                           lt0=float(rng.uniform(1.0, 10.0)))
            ref = eq13_conditions(p)
            got = stability_maps.eq13_grid(p.k, p.C, p.a_hat, p.lt0)
            for name, cond in ref.items():
                assert bool(got[name]) == cond.holds, (name, p)
    # on Eq. 13's a_hat boundary curve the fourth inequality's margin vanishes
    b = stability_maps.boundaries(CLASS1.k, "lt0", "C", np.array([3.0, 5.0, 8.0]), {"a_hat": 0.1})
    x, y = b[r"Eq. 13, $\hat a$ inequality"]
    for lt, C in zip(x, y, strict=True):
        cond = eq13_conditions(CLASS1.replace(lt0=float(lt), C=float(C)))
        c4 = [c for n, c in cond.items() if n.startswith("a_hat >")][0]
        assert c4.margin == pytest.approx(0.0, abs=1e-9)


# ----------------------------------------------------------------------------- claims can fail
def test_claim_functions_can_disagree():
    c = cl.fig3_ir_nearly_same({1.0: {"alpha1": 1.0, "alpha2": 0.5, "beta": 0.1},
                                -1.0: {"alpha1": 0.4, "alpha2": 0.4, "beta": 0.1}})
    assert not c.agree and c.values["spread"] == pytest.approx(0.6)
    assert not cl.critical_claim("x", "s", "t", 750.0, 894.4, "C").agree
    assert cl.critical_claim("x", "s", "t", 0.03, 0.0299, "a").agree
    assert not cl.fig2_small_amplitude({"c": {"alpha1": 0.7, "alpha2": 0.1, "beta": 0.1}}).agree
    assert not cl.fig5_rigid_like({1e4: 0.5, 1e5: 0.6}).agree
    assert cl.sweep_consistent(np.array([1.0, 1.5, 2.5, 3.0]), np.array([False, False, True, True]), 2.0)
    assert not cl.sweep_consistent(np.array([1.0, 3.0]), np.array([True, True]), 2.0)
    lt = np.array([2.5, 5.0, 10.0])
    assert cl.fig7_lt0_marginal(lt, np.array([0.2, 0.15, 0.14])).agree
    assert not cl.fig7_lt0_marginal(lt, np.array([0.2, 0.11, 0.14])).agree
