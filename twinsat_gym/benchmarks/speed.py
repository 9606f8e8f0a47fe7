"""``twinsat benchmark``: measured speed of the simulator, the environment and training.

Every figure is a ratio against a baseline measured in the same run, with medians over repeats;
candidate and baseline are timed alternately, repeat by repeat. Sections (``--sections``, by number):

1. :func:`simulate_vs_scipy`: ``simulate``, 10 orbits of the Fig. 2 case, against SciPy
   ``solve_ivp(DOP853, rtol=1e-9, atol=1e-12)`` with (a) a plain-Python, (b) a numpy and (c) the
   compiled right-hand side, each with its error against a tight reference.
2. :func:`env_vs_pendulum`: single ``TwinSat-v0`` steps/s (zero and random actions) against
   Gymnasium's ``Pendulum-v1``.
3. :func:`batched_env`: batched env-steps/s at N = 1, 16, 256, 1024, 4096 on one core and on all
   (numba threads).
4. :func:`cost_against_stiffness`: cost per simulated orbit and pitch-angle error against
   C = 1e3 ... 1e11, for each integrator path (dop853, rk4, etd4, auto), against a tight DOP853
   reference where that can run.
5. registered by another package (entry-point group ``twinsat_gym.benchmark_sections``): PPO
   training throughput, with the agents that train.
6. :func:`compile_and_import_time`: numba compile time cold (empty cache) and warm, and the import
   time (fresh subprocesses).
7. :func:`floquet_charts` (not run by default): Floquet charts of 1e4 points (1e3 with ``--quick``)
   in each of the planes (e, C), (e, l_t0) and (e, a_hat) of the class 1 system through
   :func:`~twinsat_gym.analysis.floquet_batch` on all cores, against
   :func:`~twinsat_gym.analysis.floquet` point by point on a seeded sample of the same points.
8. :func:`~twinsat_gym.benchmarks.stiffness.events_cost_against_stiffness`: cost per orbit of
   ``simulate`` against C = 1e4 ... 1e9 from the paper's kick, default method and ``"events"``, as
   ratios to C = 1e4.

Writes ``benchmark.md`` (docs-ready tables), ``benchmark.csv`` (one row per measurement, plain CSV),
``benchmark.provenance.json`` (the CSV's provenance) and ``benchmark.json`` (rows, configuration,
machine, exact command) into ``--out``.
Sections whose dependencies are missing print a "not available" row instead of failing.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from twinsat_gym.plugins import BenchmarkSection

from . import harness, spatial_env, stiffness
from .harness import Bench, Row, alternate, alternate_rates, not_available, progress, timed

DESCRIPTION = (
    "Measure simulator, environment and training speed (ratios against baselines measured in the same run, "
    "medians over repeats); print tables with pass/fail per target and write benchmark.md/.csv/.json to --out."
)

FIG2_RATES = (0.01, 0.0, 0.0, 0.0)
#: the stiff-path case: a common pitch rate keeps all four tethers taut at any C (the Fig. 2 rate on
#: satellite 1 alone excites the relative-pitch modes, whose strain swing exceeds the tiny
#: equilibrium pre-strain ~ 3 l_t0 / (4 k C) from C ~ 1e6 on: the tethers then go slack).
TAUT_RATES = (0.01, 0.01, 0.01, 0.0)


# ------------------------------------------------------------------------------ section 1
def plain_python_rhs(params):
    """The model's right-hand side in plain Python (math module, scalar loops over the tethers): the
    same equations as :func:`twinsat_gym.dynamics.kernel.rhs`, written out for the SciPy baseline
    (a) (``tests/test_benchmark_smoke.py`` checks it against the compiled one at random states).

    Parameters
    ----------
    params : SystemParams
        The system (dimensionless; circular orbit).

    Returns
    -------
    callable
        ``f(theta, y) -> list`` of the eight derivatives of ``y = [alpha1, alpha2, beta, l,
        alpha1', alpha2', beta', l']`` with respect to theta (rad, L_ref, per rad).
    """
    C, k, g, Ir1, Ir2 = float(params.C), float(params.k), float(params.g), float(params.Ir1), float(params.Ir2)
    aa = [float(v) for v in params.a.ravel()]  # a11, a12, a21, a22
    ll = [float(v) for v in params.l0.ravel()]  # l110, l120, l210, l220

    def f(t, y):
        a1, a2, b, l, da1, da2, db, dl = (float(v) for v in y)
        M = [0.0, 0.0]
        N = 0.0
        cs = [0.0, 0.0]
        for i in range(2):
            phi = (a1 if i == 0 else a2) - b
            s = math.sin(phi)
            cs[i] = math.cos(phi)
            for j in range(2):
                sg = -1.0 if j == 0 else 1.0
                a = aa[2 * i + j]
                l0 = ll[2 * i + j]
                q = a * a + l * l + 2.0 * sg * a * l * s  # the tether length squared (Eq. 14)
                r = math.sqrt(q) if q > 0.0 else 0.0
                e = r / l0 - 1.0
                if e > 0.0:
                    T = C * e / r
                    M[i] += sg * a * T
                    N += T * (l + sg * a * s)
        cb = math.cos(b)
        return [da1, da2, db, dl,
                3.0 * Ir1 * math.sin(a1) * math.cos(a1) - M[0] * l * cs[0],
                3.0 * Ir2 * math.sin(a2) * math.cos(a2) - g * M[1] * l * cs[1],
                -3.0 * math.sin(b) * cb - 2.0 * (1.0 + db) * dl / l + k * (M[0] * cs[0] + M[1] * cs[1]) / l,
                ((1.0 + db) ** 2 - (1.0 - 3.0 * cb * cb)) * l - k * N]

    return f


def numpy_rhs(params):
    """The right-hand side of :func:`plain_python_rhs` vectorised with numpy over the four tethers.

    SciPy baseline (b).

    Parameters
    ----------
    params : SystemParams
        The system.

    Returns
    -------
    callable
        ``fun(theta, y)`` (theta in rad, y (8,)) -> d/dtheta of y as an (8,) array.
    """
    C, k, g, Ir1, Ir2 = float(params.C), float(params.k), float(params.g), float(params.Ir1), float(params.Ir2)
    a = np.asarray(params.a, float).ravel()
    l0 = np.asarray(params.l0, float).ravel()
    sg = np.array([-1.0, 1.0, -1.0, 1.0])
    sat = np.array([0, 0, 1, 1])

    def f(t, y):
        phi = y[:2] - y[2]
        s = np.sin(phi)[sat]
        c = np.cos(phi)
        l = y[3]
        r = np.sqrt(np.maximum(a * a + l * l + 2.0 * sg * a * l * s, 0.0))
        e = r / l0 - 1.0
        T = np.where(e > 0.0, C * e / np.where(r > 0.0, r, 1.0), 0.0)
        Mt = sg * a * T
        M = np.array([Mt[0] + Mt[1], Mt[2] + Mt[3]])
        N = np.sum(T * (l + sg * a * s))
        cb = np.cos(y[2])
        return np.array([y[4], y[5], y[6], y[7],
                         3.0 * Ir1 * np.sin(y[0]) * np.cos(y[0]) - M[0] * l * c[0],
                         3.0 * Ir2 * np.sin(y[1]) * np.cos(y[1]) - g * M[1] * l * c[1],
                         -3.0 * np.sin(y[2]) * cb - 2.0 * (1.0 + y[6]) * y[7] / l + k * (M @ c) / l,
                         ((1.0 + y[6]) ** 2 - (1.0 - 3.0 * cb * cb)) * l - k * N])

    return f


def compiled_rhs(params):
    """The compiled :func:`twinsat_gym.dynamics.kernel.rhs` as a SciPy right-hand side (baseline (c)).

    Parameters
    ----------
    params : SystemParams
        The system.

    Returns
    -------
    callable
        ``fun(theta, y)`` (theta in rad, y (8,)) -> d/dtheta of y, as :func:`numpy_rhs`.
    """
    from twinsat_gym.dynamics.kernel import rhs

    pa = np.ascontiguousarray(params.as_array(), float)

    def f(t, y):
        dy = np.empty(8)
        rhs(t, y, pa, dy)
        return dy

    return f


def _angle_error(state, ref_state):
    """max |angle - reference| over the grid and the three pitch angles, divided by the reference's
    largest pitch amplitude (relative, dimensionless)."""
    n = min(len(state), len(ref_state))
    amp = float(np.max(np.abs(ref_state[:, :3])))
    return float(np.max(np.abs(state[:n, :3] - ref_state[:n, :3]))) / amp


def simulate_vs_scipy(b: Bench) -> None:
    """Section 1: ``simulate`` against SciPy ``solve_ivp`` with the three right-hand sides.

    Each with its pitch error against a tight reference.

    Parameters
    ----------
    b : Bench
        The run; the section adds its rows to it.
    """
    from scipy.integrate import solve_ivp

    from twinsat_gym import SystemParams, simulate
    from twinsat_gym.simulate import initial_state

    orbits = 2.0 if b.quick else 10.0
    spo = 200
    params = SystemParams()  # Fig. 2: C = 1e4, Ir = 1, lt0 = 5, a_hat = 0.1
    y0, _ = initial_state(params, FIG2_RATES)
    theta = np.linspace(0.0, 2 * math.pi * orbits, int(orbits * spo) + 1)
    ref = simulate(params, rates0=FIG2_RATES, orbits=orbits, samples_per_orbit=spo, method="dop853", rtol=1e-13,
                   atol=1e-16)

    def scipy_run(fun):
        sol = solve_ivp(fun, (0.0, theta[-1]), y0, method="DOP853", rtol=1e-9, atol=1e-12, t_eval=theta)
        if sol.status != 0:
            raise RuntimeError(f"solve_ivp failed: {sol.message}")
        return sol.y.T, sol.nfev

    fns = {
        "simulate (auto: dop853, rtol 1e-10)": lambda: simulate(params, rates0=FIG2_RATES, orbits=orbits,
                                                                samples_per_orbit=spo),
        "simulate (dop853, rtol 1e-11)": lambda: simulate(params, rates0=FIG2_RATES, orbits=orbits,
                                                          samples_per_orbit=spo, rtol=1e-11, atol=1e-13),
        "simulate (method='etd4')": lambda: simulate(params, rates0=FIG2_RATES, orbits=orbits, samples_per_orbit=spo,
                                                     method="etd4"),
        "simulate (method='etd4', 400 steps/orbit)": lambda: simulate(
            params, rates0=FIG2_RATES, orbits=orbits, samples_per_orbit=spo, method="etd4", etd4_steps_per_orbit=400),
        "scipy DOP853 + compiled rhs": lambda: scipy_run(compiled_rhs(params)),
        "scipy DOP853 + numpy rhs (b)": lambda: scipy_run(numpy_rhs(params)),
        "scipy DOP853 + plain-Python rhs (a)": lambda: scipy_run(plain_python_rhs(params)),
    }
    reps = max(1, b.repeats if not b.quick else min(b.repeats, 3))
    res = alternate(fns, reps)
    base = res["scipy DOP853 + plain-Python rhs (a)"]
    errs, nfevs = {}, {}
    for k, r in res.items():
        out = r["out"]
        if k.startswith("simulate"):
            errs[k] = _angle_error(out.state, ref.state)
            nfevs[k] = out.nfev
        else:
            errs[k] = _angle_error(out[0], ref.state)
            nfevs[k] = out[1]
    for k, r in res.items():
        b.add(1, k, r["median"] * 1e3, "ms", baseline="(a)", ratio=base["median"] / r["median"],
              note=f"max rel. pitch error {errs[k]:.2e}, nfev {nfevs[k]}, {orbits:g} orbits, median of {reps}")
    # The reference's own error: its distance from an independent tight solution (ETDRK4, 1600 steps per
    # orbit). Over 10 orbits both are limited by rounding at ~1e-10 of the amplitude, so errors that differ by
    # less than this cannot be ranked; "equal accuracy" means within it.
    ref2 = simulate(params, rates0=FIG2_RATES, orbits=orbits, samples_per_orbit=spo, method="etd4",
                    etd4_steps_per_orbit=1600)
    u = _angle_error(ref2.state, ref.state)
    b.add(1, "reference uncertainty (dop853 rtol 1e-13 vs etd4 1600 steps/orbit)", u, "rel.",
          note="errors closer than this to each other are not distinguishable")
    # the target: the fastest simulate configuration whose error is at most that of (a) (within u)
    err_a = errs["scipy DOP853 + plain-Python rhs (a)"]
    cands = [k for k in res if k.startswith("simulate") and errs[k] <= err_a + u]
    key = min(cands, key=lambda k: res[k]["median"]) if cands else "simulate (auto: dop853, rtol 1e-10)"
    ratio = base["median"] / res[key]["median"]
    ok = ratio >= 100.0 and errs[key] <= err_a + u
    span = "" if orbits == 10.0 else (f" [--quick: {orbits:g} orbits; the target is stated for 10, and simulate's "
                                      "fixed per-call cost (~3 ms) weighs more on a short span]")
    b.add(1, "TARGET simulate >= 100x faster than (a) at equal or better accuracy", ratio, "x", baseline="(a)",
          ratio=ratio, target=">= 100x and error <= error of (a)", passed=ok,
          note=f"fastest simulate setting at equal or better accuracy: {key}, error {errs[key]:.2e} vs (a) "
               f"{err_a:.2e} (+ reference uncertainty {u:.1e}){span}" if cands
          else f"no simulate setting reached the accuracy of (a) ({err_a:.2e} + {u:.1e})" + span)
    comp = base["median"] / res["scipy DOP853 + compiled rhs"]["median"]
    b.add(1, "context: compiling the rhs alone, (a) / (scipy + compiled rhs)", comp, "x", baseline="(a)", ratio=comp)


# ------------------------------------------------------------------------------ sections 2, 3 (env)
def _single_env_rate(env, n_steps: int, actions) -> float:
    """env steps/s over ``n_steps`` steps with ``actions`` (n_steps, m), resetting on episode end."""
    env.reset(seed=0)
    t0 = time.perf_counter()
    for i in range(n_steps):
        _, _, term, trunc, _ = env.step(actions[i])
        if term or trunc:
            env.reset()
    return n_steps / (time.perf_counter() - t0)


def _pendulum_rates(b: Bench) -> dict:
    if "pendulum" in b.cache:
        return b.cache["pendulum"]
    import gymnasium as gym

    n = 5000 if b.quick else 20000
    rng = np.random.default_rng(b.seed)
    env = gym.make("Pendulum-v1")
    zero = np.zeros((n, 1), np.float32)
    rand = rng.uniform(-2.0, 2.0, (n, 1)).astype(np.float32)
    out = alternate_rates({"zero": lambda: _single_env_rate(env, n, zero),
                            "random": lambda: _single_env_rate(env, n, rand)}, max(1, b.repeats))
    env.close()
    b.cache["pendulum"] = out
    return out


def env_vs_pendulum(b: Bench) -> None:
    """Section 2: single ``TwinSat-v0`` steps/s (zero and random actions) against ``Pendulum-v1``.

    Parameters
    ----------
    b : Bench
        The run; the section adds its rows to it.
    """
    why = harness.env_available()
    if why:
        not_available(b, 2, "single TwinSat-v0 steps/s", "steps/s", "TARGET single env >= 0.5x Pendulum-v1", "x",
                       ">= 0.5x", why)
        return
    import gymnasium as gym

    n = 2000 if b.quick else 10000
    rng = np.random.default_rng(b.seed)
    tw = gym.make("TwinSat-v0")
    pe = gym.make("Pendulum-v1")
    m = tw.action_space.shape[0]
    zt, rt = np.zeros((n, m), np.float32), rng.uniform(-1, 1, (n, m)).astype(np.float32)
    zp, rp = np.zeros((n, 1), np.float32), rng.uniform(-2, 2, (n, 1)).astype(np.float32)
    med = alternate_rates({
        "tw_zero": lambda: _single_env_rate(tw, n, zt), "pe_zero": lambda: _single_env_rate(pe, n, zp),
        "tw_rand": lambda: _single_env_rate(tw, n, rt), "pe_rand": lambda: _single_env_rate(pe, n, rp),
    }, max(1, b.repeats))
    b.cache["pendulum"] = {"zero": med["pe_zero"], "random": med["pe_rand"]}
    u = tw.unwrapped
    cfg = f"default kwargs (action_mode={u.action_mode!r}, {u.nsub} RK4 substeps/step), gym.make wrappers on both"
    b.add(2, "Pendulum-v1 steps/s, zero action", med["pe_zero"], "steps/s")
    b.add(2, "Pendulum-v1 steps/s, random actions", med["pe_rand"], "steps/s")
    r0 = med["tw_zero"] / med["pe_zero"]
    r1 = med["tw_rand"] / med["pe_rand"]
    b.add(2, "TwinSat-v0 steps/s, zero action", med["tw_zero"], "steps/s", baseline="Pendulum-v1 zero", ratio=r0,
          note=cfg)
    b.add(2, "TwinSat-v0 steps/s, random actions", med["tw_rand"], "steps/s", baseline="Pendulum-v1 random", ratio=r1,
          note=cfg)
    b.add(2, "TARGET single env >= 0.5x Pendulum-v1", min(r0, r1), "x", baseline="Pendulum-v1", ratio=min(r0, r1),
          target=">= 0.5x (worse of zero/random)", passed=min(r0, r1) >= 0.5)
    tw.close()
    pe.close()


def batched_env(b: Bench) -> None:
    """Section 3: batched env-steps/s against the number of sub-envs, on one thread and on all.

    Parameters
    ----------
    b : Bench
        The run; the section adds its rows to it.
    """
    why = harness.env_available()
    if why:
        not_available(b, 3, "batched env-steps/s", "env-steps/s", "TARGET batched N=1024 >= 5x Pendulum-v1 single",
                       "x", ">= 5x", why)
        return
    import numba

    from twinsat_gym.envs.vector_env import TwinSatVectorEnv

    pend = _pendulum_rates(b)
    pend_best = max(pend.values())
    sizes = (1, 16, 256, 1024) if b.quick else (1, 16, 256, 1024, 4096)
    max_threads = numba.config.NUMBA_NUM_THREADS
    thread_opts = sorted({1, max_threads})
    rng = np.random.default_rng(b.seed)
    budget = 0.15 if b.quick else 0.5  # s per measurement
    result = {}
    for n in progress(sizes, b, desc="section 3 (batched env)"):
        venv = TwinSatVectorEnv(n)
        m = venv.single_action_space.shape[0]
        acts = rng.uniform(-1, 1, (8, n, m)).astype(np.float32)
        venv.reset(seed=b.seed)
        numba.set_num_threads(1)
        venv.step(acts[0])  # warm-up
        t, _ = timed(lambda v=venv, a=acts: [v.step(a[i % 8]) for i in range(3)])
        numba.set_num_threads(max_threads)
        steps = int(min(2000, max(10, 3 * budget / max(t, 1e-9))))

        def go(threads, v=venv, a=acts, k=steps):
            numba.set_num_threads(threads)
            v.reset(seed=b.seed)
            t0 = time.perf_counter()
            for i in range(k):
                v.step(a[i % 8])
            return k * v.num_envs / (time.perf_counter() - t0)

        reps = max(1, min(b.repeats, 3))
        med = alternate_rates({th: (lambda th=th: go(th)) for th in thread_opts}, reps)
        numba.set_num_threads(max_threads)
        for th in thread_opts:
            result[(n, th)] = med[th]
            b.add(3, f"N={n}, {th} thread(s)", med[th], "env-steps/s", baseline="Pendulum-v1 single (best)",
                  ratio=med[th] / pend_best, note=f"{steps} steps, random actions, median of {reps}; OMP_WAIT_POLICY="
                                                  f"{os.environ.get('OMP_WAIT_POLICY', 'unset')}")
        venv.close()
    best = result.get((1024, max_threads))
    if best is not None:
        r = best / pend_best
        b.add(3, "TARGET batched N=1024 >= 5x Pendulum-v1 single", r, "x",
              baseline="Pendulum-v1 single (best)", ratio=r, target=f">= 5x with {max_threads} threads",
              passed=r >= 5.0)


# ------------------------------------------------------------------------------ section 4
def cost_against_stiffness(b: Bench, c_values=None, orbits=None) -> None:
    """Section 4: cost per orbit (ms) and pitch error of every integrator path against the rigidity C.

    Parameters
    ----------
    b : Bench
        The run (its rows grow).
    c_values : list of float, optional
        The values of C (default 1e3 ... 1e11 by decades; a subset with ``b.quick``).
    orbits : float, optional
        Orbits per run (default 1; 0.5 with ``b.quick``).
    """
    from twinsat_gym import SystemParams, simulate
    from twinsat_gym.dynamics import fastest_mode, rk4_substeps

    if c_values is None:
        c_values = [1e3, 1e4, 1e5, 1e6, 1e7, 1e9] if b.quick else [10.0 ** e for e in range(3, 12)]
    orbits = (0.5 if b.quick else 1.0) if orbits is None else orbits
    spo = 200
    budget = 15.0 if b.quick else 150.0  # s per single run (reference or rk4) before it is skipped
    cases = {"taut": TAUT_RATES, "fig2": FIG2_RATES}
    paths = ("dop853", "rk4", "etd4", "auto")
    store = {}
    jobs = [(case, C) for case in cases for C in c_values]
    for case, C in progress(jobs, b, desc="section 4 (C sweep)"):
        rates = cases[case]
        params = SystemParams(C=C)
        kw = dict(rates0=rates, orbits=orbits, samples_per_orbit=spo)
        # reference: DOP853 at rtol 1e-11 up to C = 1e6, 1e-10 above (where its cost explodes; at C = 1e7 the
        # two agree to 4e-11 of the amplitude), capped by a step budget (~1.5 us per DOP853 step here)
        rt = 1e-11 if C <= 1e6 else 1e-10
        t_ref, ref = timed(lambda params=params, rt=rt, kw=kw: simulate(
            params, method="dop853", rtol=rt, atol=rt * 1e-3, max_steps=int(budget / 1.5e-6), **kw))
        ref_ok = ref.completed
        ref_note = f"ref dop853 rtol {rt:g}: {t_ref:.2f} s" if ref_ok else f"ref not available ({ref.message})"
        for path in paths:
            if path == "rk4":
                nsub = rk4_substeps(fastest_mode(params), 2 * math.pi / spo, 0.25)
                est = nsub * spo * orbits * 4 * 1.1e-7
                if est > budget:
                    b.add(4, f"{case} C={C:.0e} rk4", None, "ms/orbit", note=f"skipped: estimated {est:.0f} s > budget")
                    continue
            if path == "dop853" or (path == "auto" and C < 1e6):
                reps = 1 if C >= 1e7 else max(1, min(b.repeats, 3))
            else:
                reps = max(1, min(b.repeats, 5))
            ts, walls = [], []
            tr = None
            for _ in range(reps + 1):  # first call warms caches and is not counted
                t, tr = timed(lambda p_=path, params=params, kw=kw: simulate(
                    params, method=p_, max_steps=int(budget / 1.5e-6), **kw))
                ts.append(t)
                walls.append(tr.wall_time)
                if t > budget / 4:
                    break
            # cost per orbit: the integrator's own wall time (Trajectory.wall_time, which includes the etd4
            # operator set-up and a failed etd4 attempt before an auto fallback), without simulate's fixed
            # per-call overhead (parameter checks, equilibrium, post-processing), reported in the note
            t_med = statistics.median(walls[1:]) if len(walls) > 1 else walls[0]
            t_call = statistics.median(ts[1:]) if len(ts) > 1 else ts[0]
            err = _angle_error(tr.state, ref.state) if (ref_ok and tr.completed) else None
            store[(case, C, path)] = (t_med / orbits, err, tr)
            st = "" if tr.completed else f" status: {tr.message}"
            used = tr.method + (f" [{tr.settings.get('auto')}]" if path == "auto" else "")
            b.add(4, f"{case} C={C:.0e} {path}", t_med / orbits * 1e3, "ms/orbit",
                  note=f"used {used}; max rel. pitch error {'n/a' if err is None else f'{err:.2e}'}; nfev "
                       f"{tr.nfev}; whole call {t_call * 1e3:.2f} ms for {orbits:g} orbit(s); {ref_note}{st}")
    # targets on the taut case (the Fig. 2 case goes slack at high C: the stiff path does not apply there)
    base = store.get(("taut", 1e4, "auto"))
    stiff = store.get(("taut", 1e9, "auto"))
    if base and stiff and stiff[2].method == "etd4":
        r = stiff[0] / base[0]
        b.add(4, "TARGET cost/orbit at C=1e9 within 10x of C=1e4 (auto, taut case)", r, "x",
              baseline="auto at C=1e4", ratio=r, target="<= 10x", passed=r <= 10.0,
              note=f"C=1e9 {stiff[0] * 1e3:.3f} ms/orbit ({stiff[2].method}) vs C=1e4 {base[0] * 1e3:.3f} ms/orbit "
                   f"({base[2].method})")
    errs = [(C, store[("taut", C, "etd4")][1]) for C in c_values
            if ("taut", C, "etd4") in store and store[("taut", C, "etd4")][1] is not None and C >= 1e5]
    if errs:
        worst = max(e for _, e in errs)
        span = f"C = {min(c for c, _ in errs):.0e} .. {max(c for c, _ in errs):.0e}"
        b.add(4, "TARGET etd4 pitch angles within 1% of the full model (taut case)", worst * 100, "%",
              target="<= 1% wherever the reference ran", passed=worst <= 0.01,
              note=f"worst over {span} ({len(errs)} values of C)")
    fig2 = [(C, store[("fig2", C, "etd4")][2]) for C in c_values if ("fig2", C, "etd4") in store]
    slack = [C for C, tr in fig2 if tr.message.startswith("tether slack")]
    if slack:
        b.add(4, "note: Fig. 2 case, etd4 not applicable", None, "",
              note=f"tethers go slack at C >= {min(slack):.0e} (the full model shows it too); "
                   "auto falls back to dop853")


# ------------------------------------------------------------------------------ section 6
_COLD_SCRIPT = r"""
import json, time
t0 = time.perf_counter()
import twinsat_gym
t1 = time.perf_counter()
from twinsat_gym import SystemParams, simulate
simulate(orbits=0.05, method="dop853")
t2 = time.perf_counter()
simulate(SystemParams(C=1e8), rates0=(0.01, 0.01, 0.01, 0.0), orbits=0.05, method="etd4")
t3 = time.perf_counter()
env_t = None
try:
    import gymnasium as gym
    e = gym.make("TwinSat-v0"); e.reset(seed=0); e.step(e.action_space.sample() * 0)
    env_t = time.perf_counter() - t3
except Exception:
    pass
print(json.dumps({"import": t1 - t0, "dop853": t2 - t1, "etd4": t3 - t2, "env": env_t}))
"""


def _subprocess_times(cache_dir: str) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", _COLD_SCRIPT], capture_output=True, text=True, env=env, timeout=900,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def floquet_charts(b: Bench, side: int | None = None) -> None:
    """Section 7: Floquet charts in three planes through ``floquet_batch``.

    Checked against ``floquet`` on a seeded sample of the points.

    Parameters
    ----------
    b : Bench
        The run; the section adds its rows to it.
    side : int or None
        Points per side of each chart (default 100; 32 with ``b.quick``).
    """
    from twinsat_gym import SystemParams
    from twinsat_gym.analysis import floquet, floquet_batch

    side = (32 if b.quick else 100) if side is None else side
    base = SystemParams()
    es = np.linspace(0.0, 0.08, side)
    planes = {"C": np.geomspace(1e3, 1e5, side), "lt0": np.linspace(1.5, 10.0, side),
              "a_hat": np.geomspace(0.02, 0.5, side)}
    floquet_batch([base.replace(eccentricity=0.01)])  # compile
    rng = np.random.default_rng(b.seed)
    for name, vals in progress(list(planes.items()), b, desc="section 7 (Floquet charts)"):
        ps = [base.replace(**{name: float(v), "eccentricity": float(e)}) for v in vals for e in es]
        t, r = timed(lambda ps=ps: floquet_batch(ps))
        sample = rng.choice(len(ps), min(len(ps), 8 if b.quick else 24), replace=False)
        t_ref = 0.0
        differ = 0
        for k in sample:
            dt, f = timed(lambda q=ps[k]: floquet(q))
            t_ref += dt
            differ += f.stable != bool(r["stable"][k])
        per_ref = t_ref / sample.size
        b.add(7, f"chart (e, {name}): {len(ps)} points", t, "s", baseline="floquet() per point, sampled",
              ratio=per_ref * len(ps) / t,
              note=f"{r['stable'].sum()} stable, {r['exists'].sum()} with a periodic orbit; floquet() "
                   f"{per_ref * 1e3:.1f} ms/point on {sample.size} sampled points, {differ} verdicts differ")
        b.add(7, f"TARGET chart (e, {name}): 1e4 points in <= 60 s", t * 1e4 / len(ps), "s",
              target="<= 60 s", passed=t * 1e4 / len(ps) <= 60.0,
              note="" if len(ps) == 10_000 else f"extrapolated from {len(ps)} points")


def compile_and_import_time(b: Bench, cold: bool = True) -> None:
    """Section 6: first-call times (s) in fresh processes, and the import time.

    Parameters
    ----------
    b : Bench
        The run; the section adds its rows to it.
    cold : bool
        Also time the first calls from an empty numba cache (else from a warm one only).
    """
    with tempfile.TemporaryDirectory(prefix="twinsat-numba-cache-") as d:
        if cold:
            c = _subprocess_times(d)
            for k, v in c.items():
                if v is not None and k != "import":
                    b.add(6, f"cold (empty numba cache): first {k} call", v, "s",
                          note="compile + run, fresh process, NUMBA_CACHE_DIR empty")
        else:
            _subprocess_times(d)  # populate
        warm = [_subprocess_times(d) for _ in range(max(1, min(b.repeats, 3)))]
        for k in warm[0]:
            vals = [w[k] for w in warm if w[k] is not None]
            if vals:
                label = "import twinsat_gym (warm cache)" if k == "import" else f"warm cache: first {k} call"
                b.add(6, label, statistics.median(vals), "s", note=f"median of {len(vals)} fresh processes")


# ------------------------------------------------------------------------------ output
def machine() -> dict:
    """The machine and the versions a benchmark ran on (CPU, cores, numba threads, package versions, load)."""
    import numba
    import scipy

    from twinsat_gym.provenance import cpu_model

    info = {"cpu": cpu_model(), "logical_cpus": os.cpu_count(), "numba_threads": numba.config.NUMBA_NUM_THREADS,
            "platform": platform.platform(), "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "numba": numba.__version__}
    for mod in ("gymnasium", "stable_baselines3", "torch"):
        try:
            info[mod] = __import__(mod).__version__
        except Exception:  # optional
            info[mod] = None
    try:
        info["loadavg"] = os.getloadavg()
    except OSError:
        info["loadavg"] = None
    return info


def _fmt(v, unit=""):
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return str(v)
    a = abs(v)
    if a != 0 and (a >= 1e5 or a < 1e-2):
        return f"{v:.3g}"
    return f"{v:.3f}" if a < 10 else f"{v:.1f}"


def tables_markdown(rows, sections, titles: dict | None = None) -> str:
    """The rows of some sections as one markdown table per section, headed by its title.

    Parameters
    ----------
    rows : list of Row
        The measurements.
    sections : iterable of int
        Section numbers.
    titles : dict or None
        Number -> title (default: the registered sections' titles).

    Returns
    -------
    str
        Markdown.
    """
    if titles is None:
        titles = {n: sec.title for n, sec in all_sections()[0].items()}
    out = []
    for s in sections:
        rs = [r for r in rows if r.section == s]
        if not rs:
            continue
        out.append(f"### {s}. {titles.get(s, f'section {s}')}\n")
        out.append("| measurement | value | unit | ratio | vs | target | pass | note |")
        out.append("|---|---|---|---|---|---|---|---|")
        for r in rs:
            verdict = "" if r.passed is None and not r.target else ("n/a" if r.passed is None else
                                                                    ("PASS" if r.passed else "FAIL"))
            out.append(f"| {r.name} | {_fmt(r.value)} | {r.unit} | {_fmt(r.ratio) if r.ratio is not None else ''} | "
                       f"{r.baseline} | {r.target} | {verdict} | {r.note} |")
        out.append("")
    return "\n".join(out)


def print_tables(rows, sections) -> None:
    """Print the rows of some sections as plain-text tables, one per section.

    Parameters
    ----------
    rows : list of Row
        The measurements.
    sections : iterable of int
        Section numbers.
    """
    for s in sections:
        rs = [r for r in rows if r.section == s]
        if not rs:
            continue
        print(f"\n== section {s} ==")
        w = max(len(r.name) for r in rs)
        for r in rs:
            verdict = "" if r.passed is None and not r.target else ("[n/a]" if r.passed is None else
                                                                    ("[PASS]" if r.passed else "[FAIL]"))
            ratio = f"  ratio {_fmt(r.ratio)}" if r.ratio is not None else ""
            print(f"  {r.name:<{w}}  {_fmt(r.value):>10} {r.unit:<11}{ratio} {verdict} {r.note}")


def write_outputs(out_dir: Path, bench: Bench, sections, command: str, config: dict, mach: dict,
                  elapsed: float) -> None:
    """Write ``benchmark.md``, ``benchmark.csv`` (+ ``.provenance.json``) and ``benchmark.json``.

    Parameters
    ----------
    out_dir : Path
        Directory to write into.
    bench : Bench
        The run whose rows are written.
    sections : iterable of int
        Section numbers run.
    command : str
        The command line that made the results.
    config : dict
        The run's settings.
    mach : dict
        The machine's description (:func:`machine`).
    elapsed : float
        Wall time of the run, s.
    """
    from twinsat_gym import provenance

    out_dir.mkdir(parents=True, exist_ok=True)
    names = list(Row.__dataclass_fields__)
    provenance.write_csv(out_dir / "benchmark.csv", names, [asdict(r) for r in bench.rows],
                         provenance.record({"config": config, "machine_details": mach, "elapsed_s": elapsed},
                                           command=command))
    mach_lines = "\n".join(f"- {k}: {v}" for k, v in mach.items())
    titles = {n: sec.title for n, sec in all_sections()[0].items()}
    md = (f"## Benchmark\n\nCommand: `{command}`\n\nConfiguration: `{json.dumps(config)}`\n\n"
          f"Machine:\n{mach_lines}\n\nWall time of the run: {elapsed:.0f} s. Generated "
          f"{time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}.\n\n"
          + tables_markdown(bench.rows, sections, titles))
    (out_dir / "benchmark.md").write_text(md)
    (out_dir / "benchmark.json").write_text(json.dumps(
        {"command": command, "config": config, "machine": mach, "elapsed_s": elapsed,
         "rows": [asdict(r) for r in bench.rows]}, indent=1, default=str))


# ------------------------------------------------------------------------------ sections and CLI
#: the library's own sections; other packages register theirs (entry-point group
#: ``twinsat_gym.benchmark_sections``, :class:`~twinsat_gym.plugins.BenchmarkSection`)
BUILTIN_SECTIONS = (
    BenchmarkSection(1, "simulate vs SciPy solve_ivp (Fig. 2 case)", simulate_vs_scipy),
    BenchmarkSection(2, "single environment vs Pendulum-v1", env_vs_pendulum),
    BenchmarkSection(3, "batched environment", batched_env, omp_rerun=True),
    BenchmarkSection(4, "cost per orbit and pitch error against C", cost_against_stiffness),
    BenchmarkSection(6, "compile and import time", compile_and_import_time),
    BenchmarkSection(7, "Floquet charts (elliptic orbits)", floquet_charts, default=False),
    stiffness.SECTION,
    spatial_env.SECTION,
)


def all_sections() -> tuple[dict, dict]:
    """Every section: the library's (:data:`BUILTIN_SECTIONS`) and the registered ones.

    Returns
    -------
    sections : dict
        Number -> :class:`~twinsat_gym.plugins.BenchmarkSection`, by number.
    unavailable : dict
        Entry name -> why a registered section could not be loaded (or its number is taken).
    """
    from twinsat_gym.plugins import load

    out = {sec.number: sec for sec in BUILTIN_SECTIONS}
    loaded, unavailable = load("twinsat_gym.benchmark_sections", BenchmarkSection)
    for name, sec in loaded.items():
        if sec.number in out:
            unavailable[name] = f"section number {sec.number} is taken by {out[sec.number].title!r}"
        else:
            out[sec.number] = sec
    return dict(sorted(out.items())), unavailable


def parse_sections(text: str, known) -> list:
    """Parse a comma-separated list of section numbers (``"1,4"`` -> ``[1, 4]``).

    Parameters
    ----------
    text : str
        The ``--sections`` value.
    known : iterable of int
        Allowed section numbers.

    Returns
    -------
    list of int
        The numbers, sorted, without duplicates.

    Raises
    ------
    ValueError
        Unless every number is one of ``known``.
    """
    known = tuple(sorted(known))
    try:
        out = sorted({int(s) for s in text.split(",") if s.strip()})
    except ValueError:
        raise ValueError(f"--sections={text!r} must be a comma-separated list of {known}") from None
    bad = [s for s in out if s not in known]
    if bad or not out:
        raise ValueError(f"--sections={text!r}: allowed sections are {known}")
    return out


def _c_values(text: str | None):
    if text is None:
        return None
    try:
        vals = [float(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise ValueError(f"--c-values={text!r} must be comma-separated numbers") from None
    for v in vals:
        if not (math.isfinite(v) and 1.0 <= v <= 1e12):
            raise ValueError(f"--c-values: C={v!r} is outside the allowed range [1, 1e12]")
    return vals


def _passive_rerun(bench: Bench, args, sections) -> None:
    """Re-run ``sections`` (numbers) in a fresh process with ``OMP_WAIT_POLICY=PASSIVE`` and add its
    rows (prefixed) to ``bench``; the policy is read when the OpenMP runtime starts, so it can only be
    compared in a new process."""
    with tempfile.TemporaryDirectory() as d:
        cmd = [sys.executable, "-m", "twinsat_gym.benchmarks.speed", "--sections", ",".join(map(str, sections)),
               "--out", d,
               "--repeats", str(args.repeats), "--seed", str(args.seed), "--no-progress", "--omp-subprocess"]
        if args.quick:
            cmd.append("--quick")
        # the child imports the same twinsat_gym as this process (a checkout on PYTHONPATH included)
        import twinsat_gym

        here = str(Path(twinsat_gym.__file__).resolve().parents[1])
        env = dict(os.environ, OMP_WAIT_POLICY="PASSIVE",
                   PYTHONPATH=os.pathsep.join([here, *filter(None, [os.environ.get("PYTHONPATH")])]))
        try:
            subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=3600, check=True, cwd=d)
            for r in json.loads((Path(d) / "benchmark.json").read_text())["rows"]:
                bench.rows.append(Row(**r))
        except (subprocess.SubprocessError, OSError, ValueError, KeyError) as exc:
            bench.add(sections[0], "[OMP_WAIT_POLICY=PASSIVE] re-run", None, "", note=f"subprocess failed: {exc}")


def add_arguments(parser) -> None:
    """Add the flags of ``twinsat benchmark``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The parser to add them to.
    """
    sections, unavailable = all_sections()
    listing = "; ".join(f"{n} {sec.title}" for n, sec in sections.items())
    missing = (" (registered but not loadable: " + "; ".join(f"{k}: {v}" for k, v in unavailable.items()) + ")"
               if unavailable else "")
    parser.add_argument("--quick", action="store_true", help="smaller sizes and spans (minutes instead of tens)")
    parser.add_argument("--out", default="benchmark-results", help="directory for benchmark.md/.csv/.json")
    parser.add_argument("--sections", default=",".join(str(n) for n, sec in sections.items() if sec.default),
                        help=f"comma-separated section numbers to run: {listing}{missing}")
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats per measurement (median reported)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every random action and PPO run")
    parser.add_argument("--c-values", default=None,
                        help="section 4: comma-separated C values (default 1e3..1e11 by decades; quick: a subset)")
    parser.add_argument("--orbits4", type=float, default=None, help="section 4: orbits per run (default 1, quick 0.5)")
    parser.add_argument("--no-cold", action="store_true", help="section 6: skip the cold-cache compile (slow)")
    parser.add_argument("--no-progress", action="store_true", help="disable the tqdm progress bars")
    parser.add_argument("--omp-subprocess", action="store_true", help=argparse.SUPPRESS)


def run(args) -> int:
    """Run ``twinsat benchmark``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed flags (:func:`add_arguments`).

    Returns
    -------
    int
        The exit status (0).
    """
    registry, _ = all_sections()
    sections = parse_sections(args.sections, registry)
    if isinstance(args.repeats, bool) or not isinstance(args.repeats, int) or not 1 <= args.repeats <= 100:
        raise ValueError(f"--repeats={args.repeats!r} is outside the allowed range [1, 100]")
    c_values = _c_values(args.c_values)
    if args.orbits4 is not None and not (math.isfinite(args.orbits4) and 0.0 < args.orbits4 <= 100.0):
        raise ValueError(f"--orbits4={args.orbits4!r} is outside the allowed range (0, 100]")
    command = " ".join(["twinsat", "benchmark", *sys.argv[2:]]) if len(sys.argv) > 1 and sys.argv[1] == "benchmark" \
        else " ".join(sys.argv) or "twinsat benchmark"
    config = {"quick": args.quick, "sections": sections, "repeats": args.repeats, "seed": args.seed,
              "c_values": c_values, "orbits4": args.orbits4, "no_cold": args.no_cold}
    bench = Bench(quick=args.quick, repeats=args.repeats, seed=args.seed, progress=not args.no_progress,
                  prefix="[OMP_WAIT_POLICY=PASSIVE] " if args.omp_subprocess else "")
    mach = machine()
    t0 = time.perf_counter()
    options = {4: dict(c_values=c_values, orbits=args.orbits4), 6: dict(cold=not args.no_cold)}
    for s in sections:
        ts = time.perf_counter()
        try:
            registry[s].run(bench, **options.get(s, {}))  # the registered sections take no options
        except Exception as exc:  # one broken section must not hide the others; it is reported as a row
            bench.add(s, f"section {s} failed", None, "", note=f"{type(exc).__name__}: {exc}")
        if bench.progress:
            print(f"[benchmark] section {s} done in {time.perf_counter() - ts:.1f} s", file=sys.stderr)
    passive = [s for s in sections if registry[s].omp_rerun]
    if passive and not args.omp_subprocess and "OMP_WAIT_POLICY" not in os.environ:
        _passive_rerun(bench, args, passive)
    elapsed = time.perf_counter() - t0
    mach["loadavg_end"] = os.getloadavg() if hasattr(os, "getloadavg") else None
    print_tables(bench.rows, sections)
    out = Path(args.out)
    write_outputs(out, bench, sections, command, config, mach, elapsed)
    targets = [r for r in bench.rows if r.name.startswith("TARGET")]
    print(f"\n{sum(r.passed is True for r in targets)} of {len(targets)} targets passed "
          f"({sum(r.passed is None for r in targets)} not available); wrote {out / 'benchmark.md'}, "
          f"{out / 'benchmark.csv'}, {out / 'benchmark.json'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    ap = argparse.ArgumentParser(description=DESCRIPTION)
    add_arguments(ap)
    sys.exit(run(ap.parse_args()))
