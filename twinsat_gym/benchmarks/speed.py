"""``twinsat benchmark``: measured speed of the simulator, the environment and training.

Every figure is a ratio against a baseline measured in the same run (the machine is shared and
noisy), with medians over repeats; candidate and baseline are timed alternately, repeat by repeat.
Sections (``--sections``, default all):

1. ``simulate``, 10 orbits of the Fig. 2 case, against SciPy ``solve_ivp(DOP853, rtol=1e-9,
   atol=1e-12)`` with (a) a plain-Python, (b) a numpy and (c) the compiled right-hand side, each
   with its error against a tight reference.
2. single ``TwinSat-v0`` steps/s (zero and random actions) against Gymnasium's ``Pendulum-v1``.
3. batched env-steps/s at N = 1, 16, 256, 1024, 4096 on one core and on all (numba threads).
4. cost per simulated orbit and pitch-angle error against C = 1e3 ... 1e11, for each integrator
   path (dop853, rk4, etd4, auto), against a tight DOP853 reference where that can run.
5. PPO (SB3, MlpPolicy) throughput on the batched env against the same PPO on a trivial VecEnv
   with the same spaces: the share of training wall time the simulator costs, with the shipped
   hyperparameters of ``configs/ppo/small-offset.yaml`` (the target) and with a smaller setup.
   The two PPO runs learn in alternating chunks of two rollouts (64 pairs for the target, 24 for
   the smaller setup, 8 of one rollout with ``--quick``; ``--repeats`` does not apply), so the
   machine's drift is common to both sums.
6. numba compile time cold (empty cache) and warm, and the import time (fresh subprocesses).
7. Floquet charts: 1e4 points (1e3 with ``--quick``) in each of the planes (e, C), (e, l_t0) and
   (e, a_hat) of the class 1 system through :func:`~twinsat_gym.analysis.floquet_batch` on all
   cores, against :func:`~twinsat_gym.analysis.floquet` (the full API, tight tolerances) point by
   point on a seeded sample of the same points; with the number of verdicts that differ.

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
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

DESCRIPTION = (
    "Measure simulator, environment and training speed (ratios against baselines measured in the same run, "
    "medians over repeats); print tables with pass/fail per target and write benchmark.md/.csv/.json to --out."
)

FIG2_RATES = (0.01, 0.0, 0.0, 0.0)
#: the stiff-path case: a common pitch rate keeps all four tethers taut at any C (the Fig. 2 rate on
#: satellite 1 alone excites the relative-pitch modes, whose strain swing exceeds the tiny
#: equilibrium pre-strain ~ 3 l_t0 / (4 k C) from C ~ 1e6 on: the tethers then go slack).
TAUT_RATES = (0.01, 0.01, 0.01, 0.0)
SECTIONS = (1, 2, 3, 4, 5, 6, 7)


@dataclass
class Row:
    """One measurement. ``ratio`` is value / baseline (or the inverse for times; stated in
    ``unit``); ``target`` a human-readable criterion and ``passed`` its verdict (None: no target)."""

    section: int
    name: str
    value: float | None
    unit: str
    baseline: str = ""
    ratio: float | None = None
    target: str = ""
    passed: bool | None = None
    note: str = ""


@dataclass
class Bench:
    quick: bool
    repeats: int
    seed: int
    progress: bool
    prefix: str = ""  #: prepended to row names (the OMP_WAIT_POLICY=PASSIVE re-run)
    rows: list = field(default_factory=list)
    cache: dict = field(default_factory=dict)

    def add(self, section, name, *args, **kw) -> Row:
        if self.prefix and not name.startswith(self.prefix):
            if name.startswith("TARGET "):
                name = "TARGET " + self.prefix + name[len("TARGET "):]
            else:
                name = self.prefix + name
        r = Row(section, name, *args, **kw)
        self.rows.append(r)
        return r


# ------------------------------------------------------------------------------ timing helpers
def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def _alternate(fns: dict, repeats: int, warmup: bool = True) -> dict:
    """Time each callable of ``fns`` ``repeats`` times, interleaved (a b c a b c ...), after one
    untimed warm-up call each. Returns name -> {"median", "times", "out"}."""
    res = {k: {"times": [], "out": None} for k in fns}
    if warmup:
        for k, f in fns.items():
            res[k]["out"] = f()
    for _ in range(repeats):
        for k, f in fns.items():
            t, out = _timed(f)
            res[k]["times"].append(t)
            res[k]["out"] = out
    for k in res:
        res[k]["median"] = statistics.median(res[k]["times"])
    return res


def _tqdm(it, bench: Bench, **kw):
    if not bench.progress:
        return it
    from tqdm import tqdm

    return tqdm(it, **kw)


# ------------------------------------------------------------------------------ section 1
def _plain_python_rhs(p):
    """The model's right-hand side in plain Python (math module, scalar loops): the same
    equations as :func:`twinsat_gym.dynamics.kernel.rhs`."""
    C, k, g, Ir1, Ir2 = (float(v) for v in p[:5])
    aa = [float(v) for v in p[5:9]]
    ll = [float(v) for v in p[9:13]]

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
                q = a * a + l * l + 2.0 * sg * a * l * s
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


def _numpy_rhs(p):
    """The right-hand side vectorised with numpy over the four tethers."""
    C, k, g, Ir1, Ir2 = (float(v) for v in p[:5])
    a = np.asarray(p[5:9], float)
    l0 = np.asarray(p[9:13], float)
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


def _compiled_rhs(p):
    from twinsat_gym.dynamics.kernel import rhs

    pa = np.ascontiguousarray(p, float)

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


def section1(b: Bench) -> None:
    from scipy.integrate import solve_ivp

    from twinsat_gym import SystemParams, simulate
    from twinsat_gym.simulate import initial_state

    orbits = 2.0 if b.quick else 10.0
    spo = 200
    params = SystemParams()  # Fig. 2: C = 1e4, Ir = 1, lt0 = 5, a_hat = 0.1
    p = params.as_array()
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
        "scipy DOP853 + compiled rhs": lambda: scipy_run(_compiled_rhs(p)),
        "scipy DOP853 + numpy rhs (b)": lambda: scipy_run(_numpy_rhs(p)),
        "scipy DOP853 + plain-Python rhs (a)": lambda: scipy_run(_plain_python_rhs(p)),
    }
    reps = max(1, b.repeats if not b.quick else min(b.repeats, 3))
    res = _alternate(fns, reps)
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
def _env_available() -> str | None:
    try:
        import gymnasium as gym

        import twinsat_gym  # noqa: F401 -- registers TwinSat-v0

        if "TwinSat-v0" not in gym.registry:
            return "TwinSat-v0 is not registered"
        from twinsat_gym.envs.twinsat_env import TwinSatEnv  # noqa: F401
        from twinsat_gym.envs.vector_env import TwinSatVectorEnv  # noqa: F401
    except Exception as exc:  # the env layer is optional for this benchmark
        return f"{type(exc).__name__}: {exc}"
    return None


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
    out = _alternate_rates({"zero": lambda: _single_env_rate(env, n, zero),
                            "random": lambda: _single_env_rate(env, n, rand)}, max(1, b.repeats))
    env.close()
    b.cache["pendulum"] = out
    return out


def _alternate_rates(fns: dict, repeats: int) -> dict:
    """Like :func:`_alternate` but the callables return a rate; returns name -> median rate."""
    rates = {k: [] for k in fns}
    for f in fns.values():
        f()
    for _ in range(repeats):
        for k, f in fns.items():
            rates[k].append(f())
    return {k: statistics.median(v) for k, v in rates.items()}


def _not_available(b: Bench, section: int, name: str, unit: str, target_name: str, target_unit: str, target: str,
                   why: str) -> None:
    """The rows of a section whose dependencies are missing: its measurement and its target."""
    b.add(section, name, None, unit, note=f"not available: {why}")
    b.add(section, target_name, None, target_unit, target=target, passed=None, note="not available")


def section2(b: Bench) -> None:
    why = _env_available()
    if why:
        _not_available(b, 2, "single TwinSat-v0 steps/s", "steps/s", "TARGET single env >= 0.5x Pendulum-v1", "x",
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
    med = _alternate_rates({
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


def section3(b: Bench) -> None:
    why = _env_available()
    if why:
        _not_available(b, 3, "batched env-steps/s", "env-steps/s", "TARGET batched N=1024 >= 5x Pendulum-v1 single",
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
    for n in _tqdm(sizes, b, desc="section 3 (batched env)"):
        venv = TwinSatVectorEnv(n)
        m = venv.single_action_space.shape[0]
        acts = rng.uniform(-1, 1, (8, n, m)).astype(np.float32)
        venv.reset(seed=b.seed)
        numba.set_num_threads(1)
        venv.step(acts[0])  # warm-up
        t, _ = _timed(lambda v=venv, a=acts: [v.step(a[i % 8]) for i in range(3)])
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
        med = _alternate_rates({th: (lambda th=th: go(th)) for th in thread_opts}, reps)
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
def section4(b: Bench, c_values=None, orbits=None) -> None:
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
    for case, C in _tqdm(jobs, b, desc="section 4 (C sweep)"):
        rates = cases[case]
        params = SystemParams(C=C)
        kw = dict(rates0=rates, orbits=orbits, samples_per_orbit=spo)
        # reference: DOP853 at rtol 1e-11 up to C = 1e6, 1e-10 above (where its cost explodes; at C = 1e7 the
        # two agree to 4e-11 of the amplitude), capped by a step budget (~1.5 us per DOP853 step here)
        rt = 1e-11 if C <= 1e6 else 1e-10
        t_ref, ref = _timed(lambda params=params, rt=rt, kw=kw: simulate(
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
                t, tr = _timed(lambda p_=path, params=params, kw=kw: simulate(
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


# ------------------------------------------------------------------------------ section 5
def section5(b: Bench) -> None:
    why = _env_available()
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401

        from twinsat_gym.envs.sb3 import TwinSatSB3VecEnv
    except Exception as exc:
        why = why or f"{type(exc).__name__}: {exc}"
    if why:
        _not_available(b, 5, "PPO throughput", "steps/s", "TARGET simulator <= 10% of PPO wall time", "%", "<= 10%",
                       why)
        return
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv

    class TrivialVecEnv(VecEnv):
        """Same spaces, no physics: zero observations, zero reward, episodes of ``ep_len`` steps."""

        def __init__(self, num_envs, observation_space, action_space, ep_len):
            self.render_mode = None
            super().__init__(num_envs, observation_space, action_space)
            self.ep_len = ep_len
            self.t = 0
            self.obs = np.zeros((num_envs, *observation_space.shape), observation_space.dtype)

        def reset(self):
            self.t = 0
            return self.obs.copy()

        def step_async(self, actions):
            pass

        def step_wait(self):
            self.t += 1
            done = self.t % self.ep_len == 0
            dones = np.full(self.num_envs, done)
            infos = [{"terminal_observation": self.obs[0], "TimeLimit.truncated": True} if done else {}
                     for _ in range(self.num_envs)]
            return self.obs.copy(), np.zeros(self.num_envs, np.float32), dones, infos

        def close(self):
            pass

        def get_attr(self, attr_name, indices=None):
            return [getattr(self, attr_name)] * self.num_envs

        def set_attr(self, attr_name, value, indices=None):
            setattr(self, attr_name, value)

        def env_method(self, method_name, *args, indices=None, **kwargs):
            return [None] * self.num_envs

        def env_is_wrapped(self, wrapper_class, indices=None):
            return [False] * self.num_envs

    class Timed:
        """Accumulates the wall time spent in ``step_wait`` / ``reset`` of a VecEnv."""

        def __init__(self, venv):
            self.venv = venv
            self.t = 0.0
            sw, rs = venv.step_wait, venv.reset

            def step_wait():
                t0 = time.perf_counter()
                out = sw()
                self.t += time.perf_counter() - t0
                return out

            def reset():
                t0 = time.perf_counter()
                out = rs()
                self.t += time.perf_counter() - t0
                return out

            venv.step_wait = step_wait
            venv.reset = reset

    from stable_baselines3.common.vec_env import VecNormalize

    from agents.config import load_config, ppo_kwargs
    from twinsat_gym.resources import config_file

    cfg_path = config_file("ppo", "small-offset.yaml")
    cfg = load_config(cfg_path)
    torch.set_num_threads(int(cfg.get("torch_threads") or 1))
    ep_len = 500  # TwinSat's default episode: 5 orbits x 100 steps
    setups = [  # (label, n_envs, env kwargs, PPO kwargs, VecNormalize, is the target)
        ("shipped config configs/ppo/small-offset.yaml", cfg["n_envs"], cfg["env_kwargs"],
         ppo_kwargs(cfg), bool(cfg.get("normalize")), True),
        ("16 envs, nominal/length, batch 512, 5 epochs, lr 3e-4, [64, 64]", 16, {},
         dict(n_steps=128, batch_size=512, n_epochs=5, learning_rate=3e-4, policy_kwargs=dict(net_arch=[64, 64])),
         False, False),
    ]
    for label, n_envs, env_kwargs, kw, normalize, is_target in setups:
        n_steps = kw.get("n_steps", 2048)
        # PPO's own speed drifts by +-10 % over seconds on a shared machine, more than the few %
        # to be measured. Two PPO instances (TwinSat, trivial) therefore learn in alternating
        # chunks of `rollouts` rollouts each (learn(..., reset_num_timesteps=False) continues where
        # the last chunk ended), so the drift is common to both sums; the order alternates too.
        rollouts = 1 if b.quick else 2
        pairs = 8 if b.quick else (64 if is_target else 24)
        chunk = rollouts * n_envs * n_steps
        hp = dict(kw, seed=b.seed, device="cpu", verbose=0)
        tw = TwinSatSB3VecEnv(n_envs, **env_kwargs)
        triv = TrivialVecEnv(n_envs, tw.observation_space, tw.action_space, ep_len)
        tt = Timed(tw)
        models = {}
        for name, venv in (("twinsat", tw), ("trivial", triv)):
            env = VecNormalize(venv, gamma=hp.get("gamma", 0.99)) if normalize else venv
            models[name] = PPO("MlpPolicy", env, **hp)
            models[name].learn(total_timesteps=chunk)  # warm-up (compilation, torch init)
        walls = {"twinsat": [], "trivial": []}
        tt.t = 0.0
        for i in range(pairs):
            for name in ("twinsat", "trivial") if i % 2 == 0 else ("trivial", "twinsat"):
                t, _ = _timed(lambda m=models[name], c=chunk: m.learn(total_timesteps=c, reset_num_timesteps=False))
                walls[name].append(t)
        a, v = np.array(walls["twinsat"]), np.array(walls["trivial"])
        share_direct = float(tt.t / a.sum())
        share_diff = float((a.sum() - v.sum()) / a.sum())
        # spread: the difference method on 8 consecutive blocks of pairs
        blocks = [float((x.sum() - y.sum()) / x.sum()) for x, y in zip(np.array_split(a, 8), np.array_split(v, 8),
                                                                  strict=True)]
        total = pairs * chunk
        note = (f"{label}: PPO MlpPolicy, {n_envs} envs, torch threads {torch.get_num_threads()}"
                f"{', VecNormalize' if normalize else ''}; {pairs} alternating pairs of {chunk}-step chunks "
                f"({total} timesteps each); {a.sum() / total * 1e6:.1f} vs {v.sum() / total * 1e6:.1f} us per sample")
        b.add(5, f"PPO on TwinSat (batched env) steps/s [{n_envs} envs]", total / a.sum(), "steps/s", note=note)
        b.add(5, f"PPO on trivial VecEnv (same spaces) steps/s [{n_envs} envs]", total / v.sum(), "steps/s",
              baseline="", ratio=a.sum() / v.sum())
        b.add(5, f"simulator share of PPO wall time (time in step_wait/reset) [{n_envs} envs]", share_direct * 100,
              "%", note=f"difference method {share_diff * 100:.1f}% (8 blocks of pairs: "
                        f"{min(blocks) * 100:.1f}..{max(blocks) * 100:.1f}%)")
        share = max(share_direct, share_diff)
        if is_target:
            size = (f" [--quick: {pairs} pairs of one rollout; the difference method scatters by about +-10 % at "
                    "this size; the full run's 64 pairs of two decide]") if b.quick else ""
            b.add(5, "TARGET simulator <= 10% of PPO wall time", share * 100, "%",
                  target="<= 10% (worse of the two methods)", passed=share <= 0.10, note=label + size)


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


def section7(b: Bench, side: int | None = None) -> None:
    from twinsat_gym import SystemParams
    from twinsat_gym.analysis import floquet, floquet_batch

    side = (32 if b.quick else 100) if side is None else side
    base = SystemParams()
    es = np.linspace(0.0, 0.08, side)
    planes = {"C": np.geomspace(1e3, 1e5, side), "lt0": np.linspace(1.5, 10.0, side),
              "a_hat": np.geomspace(0.02, 0.5, side)}
    floquet_batch([base.replace(eccentricity=0.01)])  # compile
    rng = np.random.default_rng(b.seed)
    for name, vals in _tqdm(list(planes.items()), b, desc="section 7 (Floquet charts)"):
        ps = [base.replace(**{name: float(v), "eccentricity": float(e)}) for v in vals for e in es]
        t, r = _timed(lambda ps=ps: floquet_batch(ps))
        sample = rng.choice(len(ps), min(len(ps), 8 if b.quick else 24), replace=False)
        t_ref = 0.0
        differ = 0
        for k in sample:
            dt, f = _timed(lambda q=ps[k]: floquet(q))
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


def section6(b: Bench, cold: bool = True) -> None:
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


def tables_markdown(rows, sections) -> str:
    titles = {1: "1. simulate vs SciPy solve_ivp (Fig. 2 case)", 2: "2. single environment vs Pendulum-v1",
              3: "3. batched environment", 4: "4. cost per orbit and pitch error against C",
              5: "5. PPO training throughput", 6: "6. compile and import time",
              7: "7. Floquet charts (elliptic orbits)"}
    out = []
    for s in sections:
        rs = [r for r in rows if r.section == s]
        if not rs:
            continue
        out.append(f"### {titles[s]}\n")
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
    from twinsat_gym import provenance

    out_dir.mkdir(parents=True, exist_ok=True)
    names = list(Row.__dataclass_fields__)
    provenance.write_csv(out_dir / "benchmark.csv", names, [asdict(r) for r in bench.rows],
                         provenance.record({"config": config, "machine_details": mach, "elapsed_s": elapsed},
                                           command=command))
    mach_lines = "\n".join(f"- {k}: {v}" for k, v in mach.items())
    md = (f"## Benchmark\n\nCommand: `{command}`\n\nConfiguration: `{json.dumps(config)}`\n\n"
          f"Machine:\n{mach_lines}\n\nWall time of the run: {elapsed:.0f} s. Generated "
          f"{time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}.\n\n" + tables_markdown(bench.rows, sections))
    (out_dir / "benchmark.md").write_text(md)
    (out_dir / "benchmark.json").write_text(json.dumps(
        {"command": command, "config": config, "machine": mach, "elapsed_s": elapsed,
         "rows": [asdict(r) for r in bench.rows]}, indent=1, default=str))


# ------------------------------------------------------------------------------ CLI
def _sections(text: str):
    try:
        out = sorted({int(s) for s in text.split(",") if s.strip()})
    except ValueError:
        raise ValueError(f"--sections={text!r} must be a comma-separated list of {SECTIONS}") from None
    bad = [s for s in out if s not in SECTIONS]
    if bad or not out:
        raise ValueError(f"--sections={text!r}: allowed sections are {SECTIONS}")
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
    """Re-run the parallel sections in a fresh process with ``OMP_WAIT_POLICY=PASSIVE``.

    numba's OpenMP threading layer (GNU libgomp) lets idle worker threads spin (the ACTIVE default).
    On a machine whose cores are shared, every parallel launch then waits for the spinning threads,
    and torch's thread competes with them: measured here, ~10 ms per prange launch of a few
    microseconds of work, and PPO 18x slower. The policy is read when the OpenMP runtime starts, so
    it can only be compared in a new process.
    """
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
    parser.add_argument("--quick", action="store_true", help="smaller sizes and spans (minutes instead of tens)")
    parser.add_argument("--out", default="benchmark-results", help="directory for benchmark.md/.csv/.json")
    parser.add_argument("--sections", default="1,2,3,4,5,6", help="comma-separated sections to run (1-6)")
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats per measurement (median reported)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every random action and PPO run")
    parser.add_argument("--c-values", default=None,
                        help="section 4: comma-separated C values (default 1e3..1e11 by decades; quick: a subset)")
    parser.add_argument("--orbits4", type=float, default=None, help="section 4: orbits per run (default 1, quick 0.5)")
    parser.add_argument("--no-cold", action="store_true", help="section 6: skip the cold-cache compile (slow)")
    parser.add_argument("--no-progress", action="store_true", help="disable the tqdm progress bars")
    parser.add_argument("--omp-subprocess", action="store_true", help=argparse.SUPPRESS)


def run(args) -> int:
    sections = _sections(args.sections)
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
    runners = {1: section1, 2: section2, 3: section3,
               4: lambda b: section4(b, c_values, args.orbits4),
               5: section5, 6: lambda b: section6(b, cold=not args.no_cold), 7: section7}
    for s in sections:
        ts = time.perf_counter()
        try:
            runners[s](bench)
        except Exception as exc:  # one broken section must not hide the others; it is reported as a row
            bench.add(s, f"section {s} failed", None, "", note=f"{type(exc).__name__}: {exc}")
        if bench.progress:
            print(f"[benchmark] section {s} done in {time.perf_counter() - ts:.1f} s", file=sys.stderr)
    passive = [s for s in sections if s in (3, 5)]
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
