"""``twinsat rl-benchmark``: PPO and SAC learn TwinSat-v0 from scratch, against passive and a model-based agent.

    twinsat rl-benchmark --quick                         # the whole pipeline on 2 cases and 2 seeds
    twinsat rl-benchmark [--out rl-benchmark] [--algos ppo,sac] [--cases short-tether,...] [--seeds 0-9]
                         [--backend local|ray] [--workers N] [--resume] [--report-only]
    twinsat rl-benchmark --design elliptic --out rl-benchmark-elliptic   # the eccentric orbit
    twinsat rl-benchmark --design real --out rl-benchmark-real --workers 1   # real stiffness, C >= 1e8

The design is fixed (:data:`FULL`: both algorithms, every circular-orbit case, seeds 0-9;
:data:`ELLIPTIC`: the same on the eccentric orbit; :data:`REAL`: real stiffness, seeds 0-2;
``--quick`` has its own); ``--algos``,
``--cases`` and ``--seeds`` choose the part of it that this invocation runs and reports, so a
study can be run in parts into one store (the later parts with ``--resume``).

Every (algorithm, case, seed) is one task of the sweep engine (:func:`twinsat_gym.sweep.run_tasks`:
local process pool or Ray, results in ``<out>/results-<algo>.sqlite``, one store per algorithm, as
each run finishes; a run that crashes is stored with its error while the others go on;
``--resume`` reruns only what is missing). A task trains the algorithm with the hyperparameters of
``configs/rl-zoo/<algo>.yml``
(the same file rl-zoo3 reads; :mod:`agents.zoo`) on the batched env and evaluates the
deterministic policy every ``eval_every`` env steps on the same 32 seeded episodes (seeds
10000.., disjoint from training) on which the passive system and the case's reference agent
(:attr:`Case.reference`: the discrete LQR, or at real stiffness, where no linear design exists,
the attitude-hold agent) are scored.

Cases (:data:`CASES`): the passively unstable scenarios, subcritical systems that no scenario
names, the stable nominal system (where the target is a lower peak pitch than passive) and the
domain-randomized variants; at real stiffness (:data:`REAL_CASES`) a passively unstable system, the
stable nominal geometry and a real preset, each with a rated tension enforced. The normalized
score of a run is its final mean evaluation return mapped so that 0 is the passive system and 1
the reference agent on the same episodes (above 1: better than the reference on the env's reward).

Outputs in ``<out>``: ``summary.md`` (the survival table: per algorithm and case how many seeds
reached 95 % survival and at how many steps; the rliable table: IQM, optimality gap and
probability of improvement with stratified-bootstrap 95 % intervals; the exact commands),
``learning_curves.png`` (evaluation return and survival against env steps, mean with a 95 %
bootstrap band across seeds), ``curves.csv`` and ``summary.csv`` (plain CSV, each with its
``.provenance.json``), ``rl_benchmark.json`` (everything, with provenance), ``baselines.json``
(passive and reference; ``summary.md`` adds the peak tensions against the rated tension where
one is enforced),
and per run ``runs/<algo>/<case>/seed<N>/`` (``model.zip``, ``vecnormalize.pkl``, ``run.json``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import time
import warnings
from dataclasses import asdict, dataclass, field

import numpy as np

from twinsat_gym.sweep import Execution, add_execution_arguments
from twinsat_gym.validation import check_choices

DESCRIPTION = __doc__.split("\n\n")[0]
#: first seed of the evaluation episodes (sub-env i starts from EVAL_SEED + i); training seeds are 0..
EVAL_SEED = 10_000
#: survival that counts as "learned"
TARGET_SURVIVAL = 0.95
TASK_PATH = "agents.rl_benchmark:train_eval_task"
STORE_FILE = "results-{algo}.sqlite"


@dataclass(frozen=True)
class Case:
    """One benchmark case: the env, what kind of system it is, and each algorithm's budget.

    Attributes
    ----------
    name : str
        Case name.
    env_kwargs : dict
        Keyword arguments of ``TwinSat-v0``.
    kind : str
        ``"unstable"`` (a shipped scenario), ``"subcritical"`` (no scenario names it),
        ``"stable"`` or ``"randomized"``.
    description : str
        One line for the report.
    budget : dict
        Algorithm -> env-step budget.
    eval_every : dict
        Algorithm -> env steps between evaluations.
    reference : str
        The reference agent of the normalized score (score 1; :func:`agents.make` name): the best
        model-based agent that can be designed for the case (``"lqr"``; ``"hold"`` at real
        stiffness, where the linear designs raise ``ValueError``).
    reference_kwargs : dict
        Options of the reference agent (:func:`agents.make` keyword arguments).
    """

    name: str
    env_kwargs: dict
    kind: str  #: "unstable" (a shipped scenario), "subcritical" (no scenario names it), "stable", "randomized"
    description: str
    budget: dict = field(default_factory=lambda: {"ppo": 500_000, "sac": 200_000})
    eval_every: dict = field(default_factory=lambda: {"ppo": 50_000, "sac": 20_000})
    reference: str = "lqr"
    reference_kwargs: dict = field(default_factory=dict)


#: env-step budgets and evaluation intervals of the real-stiffness cases (smaller than the paper's cases':
#: an env step at C = 1e8 resolves the stiff stretch mode, see docs/real-tethers.md)
REAL_BUDGET = {"ppo": 300_000, "sac": 100_000}
REAL_EVAL_EVERY = {"ppo": 50_000, "sac": 20_000}
#: the attitude-hold agent's option on the passively stable cases: the faster tilt that the 0.3 % length box
#: gives at l_t0 = 5 (docs/real-tethers.md)
HOLD_STABLE = {"max_tilt_rate": 3.0}

CASES = {c.name: c for c in (
    Case("short-tether", {"scenario": "short-tether", "action_mode": "length"}, "unstable",
         "l_t0 = 1.8 < 2.034 (critical), length control"),
    Case("soft-tether", {"scenario": "soft-tether", "action_mode": "length"}, "unstable",
         "C = 600 < 894 (critical), length control"),
    Case("small-offset", {"scenario": "small-offset", "action_mode": "offset"}, "unstable",
         "a_hat = 0.02 < 0.0299 (critical), offset control"),
    Case("lt0-1.9", {"params": {"lt0": 1.9}, "action_mode": "length"}, "subcritical",
         "l_t0 = 1.9 (no scenario), length control"),
    Case("ahat-0.025", {"params": {"a_hat": 0.025}, "action_mode": "offset"}, "subcritical",
         "a_hat = 0.025 (no scenario), offset control"),
    Case("nominal", {"scenario": "nominal", "action_mode": "length"}, "stable",
         "the paper's Fig. 2 system (passively stable): lower the peak pitch"),
    Case("short-tether-dr", {"scenario": "short-tether-dr", "action_mode": "length"}, "randomized",
         "short-tether with randomized C, a_hat, l_t0", budget={"ppo": 2_000_000}, eval_every={"ppo": 200_000}),
    Case("soft-tether-dr", {"scenario": "soft-tether-dr", "action_mode": "length"}, "randomized",
         "soft-tether with randomized C, a_hat, l_t0", budget={"ppo": 2_000_000}, eval_every={"ppo": 200_000}),
    Case("small-offset-dr", {"scenario": "small-offset-dr", "action_mode": "offset"}, "randomized",
         "small-offset with randomized C, a_hat, l_t0", budget={"ppo": 2_000_000}, eval_every={"ppo": 200_000}),
    Case("eccentric", {"scenario": "eccentric", "action_mode": "length"}, "unstable",
         "e = 0.04 > e_cr = 0.036 (nominal class 1), length control; time-varying, the orbit phase is observed"),
    # real stiffness (:data:`REAL`): tethers go slack and snap, the linear designs raise ValueError,
    # the reference is the attitude-hold agent; every case enforces a rated tension
    Case("stiff-short-tether", {"scenario": "stiff-short-tether", "action_mode": "length"}, "unstable",
         "C = 1e8, l_t0 = 1.8 < 2.0025 (critical), rated tension 1.32e6, length control",
         budget=dict(REAL_BUDGET), eval_every=dict(REAL_EVAL_EVERY), reference="hold"),
    Case("stiff-nominal", {"params": {"C": 1e8, "rated_tension": 1.32e6}, "action_mode": "length"}, "stable",
         "the nominal geometry l_t0 = 5 at C = 1e8 (passively stable), rated tension 1.32e6: lower the peak pitch",
         budget=dict(REAL_BUDGET), eval_every=dict(REAL_EVAL_EVERY), reference="hold",
         reference_kwargs=dict(HOLD_STABLE)),
    Case("dyneema-pair", {"scenario": "dyneema-pair", "action_mode": "length"}, "stable",
         "real hardware: 500 kg pair, 1 mm Dyneema, C = 2.74e8, l_t0 = 5 (passively stable), rated load 1.04 kN",
         budget=dict(REAL_BUDGET), eval_every=dict(REAL_EVAL_EVERY), reference="hold",
         reference_kwargs=dict(HOLD_STABLE)),
)}
#: the cases of the circular-orbit study (:data:`FULL`); the eccentric orbit, beyond the paper, is its
#: own design (:data:`ELLIPTIC`, ``--design elliptic``), so that the circular study's stores stay resumable
#: the real-stiffness cases (:data:`REAL`, ``--design real``), beyond the paper's C
REAL_CASES = ("stiff-short-tether", "stiff-nominal", "dyneema-pair")
CIRCULAR_CASES = tuple(c for c in CASES if c != "eccentric" and c not in REAL_CASES)
DEFAULT_ALGOS = ("ppo", "sac")
#: what --quick runs: two cases, two seeds, short budgets (a check of the pipeline, not of learning)
QUICK = {"cases": ("short-tether", "small-offset"), "seeds": (0, 1), "budget": {"ppo": 16_384, "sac": 3_000},
         "eval_every": {"ppo": 8_192, "sac": 1_500}, "eval_episodes": 8}


# ------------------------------------------------------------------------------------ evaluation
def evaluate(policy, env_kwargs: dict, episodes: int, seed: int = EVAL_SEED, policy_kwargs: dict | None = None) -> dict:
    """Deterministic episodes of ``policy`` on ``episodes`` seeded sub-envs (sub-env i: ``seed + i``).

    Parameters
    ----------
    policy : str or callable
        An agent name, or a factory ``venv -> policy`` of a :class:`~agents.base.Policy`.
    env_kwargs : dict
        Keyword arguments of ``TwinSat-v0``.
    episodes : int
        Number of episodes.
    seed : int
        Seed of the first episode.
    policy_kwargs : dict, optional
        Options of a named agent (:func:`agents.make` keyword arguments).

    Returns
    -------
    dict
        ``survival`` (fraction), mean ``return``, ``peak_pitch_deg`` (deg: the mean over episodes of
        the largest abs(alpha1), abs(alpha2)), ``slack_fraction``, ``effort`` (RMS action),
        ``peak_tension`` and ``max_peak_tension`` (the mean and the largest over episodes of an
        episode's largest step-end tension C max(eps, 0), units of m2 L_ref Omega^2),
        ``rated_tension`` (the same units, None when no load limit is enforced) and
        ``tether_break`` (fraction of episodes ended by ``tether_break``).
    """
    from twinsat_gym.envs.vector_env import TwinSatVectorEnv

    from . import make
    from .metrics import episode_metrics
    from .rollout import run_episodes

    venv = TwinSatVectorEnv(episodes, **env_kwargs)
    pol = make(policy, venv, **(policy_kwargs or {})) if isinstance(policy, str) else policy(venv)
    ep = run_episodes(pol, venv, seed)
    m = episode_metrics(ep)
    peak = np.maximum(m["max_alpha1_deg"], m["max_alpha2_deg"])
    C = np.array([p.C for p in venv.params])
    tension = C * np.maximum(m["peak_strain"], 0.0)
    rated = venv.nominal_params.rated_tension
    return {"survival": float(np.mean(m["survived"])), "return": float(np.mean(m["return"])),
            "peak_pitch_deg": float(np.mean(peak)), "slack_fraction": float(np.mean(m["slack_fraction"])),
            "effort": float(np.mean(m["effort"])), "peak_tension": float(np.mean(tension)),
            "max_peak_tension": float(np.max(tension)), "rated_tension": None if rated is None else float(rated),
            "tether_break": float(np.mean(ep.reason == "tether_break"))}


def baselines(env_kwargs: dict, episodes: int, case: Case | None = None) -> dict:
    """Passive and reference-agent evaluations of a case on the benchmark's evaluation episodes.

    Parameters
    ----------
    env_kwargs : dict
        The case's keyword arguments of ``TwinSat-v0``.
    episodes : int
        Number of evaluation episodes.
    case : Case, optional
        The case, whose ``reference`` agent is scored (default the discrete LQR).

    Returns
    -------
    dict
        ``"passive"`` and the reference's name (``"lqr"``, ``"hold"``) -> :func:`evaluate` results,
        and ``"reference"``: that name.
    """
    ref = case.reference if case is not None else "lqr"
    kw = case.reference_kwargs if case is not None else {}
    return {"passive": evaluate("passive", env_kwargs, episodes), ref: evaluate(ref, env_kwargs, episodes,
                                                                                 policy_kwargs=kw),
            "reference": ref}


def reference_name(base: dict) -> str:
    """The name of a case's reference agent in its :func:`baselines` (``"lqr"`` when not recorded).

    Parameters
    ----------
    base : dict
        The case's :func:`baselines`.

    Returns
    -------
    str
        The reference's key in ``base``.
    """
    return base.get("reference", "lqr")


def normalized_score(ret: float, base: dict) -> float:
    """The normalized score (return - passive) / (reference - passive).

    Parameters
    ----------
    ret : float
        A mean return.
    base : dict
        The case's :func:`baselines`.

    Returns
    -------
    float
        0 for the passive system, 1 for the reference agent (the LQR, or the attitude-hold agent at real
        stiffness).
    """
    ref = reference_name(base)
    lo, hi = base["passive"]["return"], base[ref]["return"]
    if not hi > lo:
        raise ValueError(f"normalized score undefined: the reference {ref}'s return {hi!r} is not above the "
                         f"passive {lo!r}")
    return (ret - lo) / (hi - lo)


# ------------------------------------------------------------------------------------ one run
def train_eval_task(algo: str, case: str, seed: int, budget: int, eval_every: int, eval_episodes: int,
                    run_dir: str, hyperparams: dict | None = None, numba_threads: int = 1,
                    env_overrides: dict | None = None) -> dict:
    """Train ``algo`` from scratch on a case for ``budget`` env steps, evaluating every ``eval_every``.

    A sweep-engine task (see the module description). Writes ``model.zip``, ``vecnormalize.pkl``
    (when normalizing) and ``run.json`` into ``run_dir``.

    Parameters
    ----------
    algo : str
        ``"ppo"`` or ``"sac"``.
    case : str
        A key of :data:`CASES`.
    seed : int
        Seed of the run.
    budget : int
        Env steps of training.
    eval_every : int
        Env steps between evaluations.
    eval_episodes : int
        Episodes per evaluation.
    run_dir : str
        The run folder.
    hyperparams : dict, optional
        The validated rl-zoo entry (default :func:`agents.zoo.load_zoo_hyperparams`).
    numba_threads : int
        Numba threads of the batched env.
    env_overrides : dict, optional
        Env keyword arguments on top of the case's (an ablation of the interface).

    Returns
    -------
    dict
        The curve (``steps``, ``survival``, ``return``, ``peak_pitch_deg``, ``peak_tension``, ``wall_s``
        lists), the
        final evaluation and ``steps_to_target`` (first evaluation with survival >= 0.95, or None).
    """
    import torch

    from twinsat_gym.provenance import record

    from .config import limit_threads
    from .ppo import PPOPolicy
    from .zoo import load_zoo_hyperparams, make_model

    if case not in CASES:
        raise ValueError(f"case={case!r} is not one of {sorted(CASES)}")
    for name, v in (("budget", budget), ("eval_every", eval_every), ("eval_episodes", eval_episodes)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{name}={v!r} is outside the allowed range [1, inf)")
    env_kwargs = {**CASES[case].env_kwargs, **(env_overrides or {})}
    hp = hyperparams if hyperparams is not None else load_zoo_hyperparams(algo)
    limit_threads(numba_threads, torch_threads=1)
    torch.set_num_threads(1)
    os.makedirs(run_dir, exist_ok=True)
    t0 = time.perf_counter()
    model, env = make_model(algo, hp, env_kwargs, seed)
    curve = {"steps": [], "survival": [], "return": [], "peak_pitch_deg": [], "peak_tension": [], "wall_s": []}

    def checkpoint():
        obs_rms = getattr(env, "obs_rms", None)
        ev = evaluate(lambda venv: PPOPolicy(venv, model=model, obs_rms=obs_rms), env_kwargs, eval_episodes)
        curve["steps"].append(int(model.num_timesteps))
        curve["wall_s"].append(round(time.perf_counter() - t0, 2))
        for k in ("survival", "return", "peak_pitch_deg", "peak_tension"):
            curve[k].append(ev[k])
        return ev

    ev = checkpoint()  # the untrained policy
    while model.num_timesteps < budget:
        # PPO collects whole rollouts (n_envs x n_steps), so a checkpoint may land past the interval
        model.learn(min(eval_every, budget - model.num_timesteps), reset_num_timesteps=False)
        ev = checkpoint()
    model.save(os.path.join(run_dir, "model.zip"))
    if hasattr(env, "obs_rms"):
        env.save(os.path.join(run_dir, "vecnormalize.pkl"))
    reached = [s for s, v in zip(curve["steps"], curve["survival"], strict=True) if v >= TARGET_SURVIVAL]
    out = {"algo": algo, "case": case, "seed": int(seed), "budget": int(budget), "timesteps": int(model.num_timesteps),
           "wall_time_s": round(time.perf_counter() - t0, 1), "curve": curve, "final": ev,
           "steps_to_target": reached[0] if reached else None}
    rec = record({"algo": algo, "env_kwargs": env_kwargs, "hyperparameters": hp, "seed": int(seed),
                  "eval_seed": EVAL_SEED, "eval_episodes": int(eval_episodes), **out})
    with open(os.path.join(run_dir, "run.json"), "w") as fh:
        json.dump(rec, fh, indent=2, default=str)
    return out


# ------------------------------------------------------------------------------------ the design
@dataclass(frozen=True)
class Design:
    """What one ``twinsat rl-benchmark`` invocation runs.

    Attributes
    ----------
    algos, cases, seeds : tuple
        Algorithms, case names (:data:`CASES`) and seeds.
    eval_episodes : int
        Episodes per evaluation.
    budget : dict or None
        Algorithm -> env steps, overriding every case's budget (``--quick``).
    eval_every : dict or None
        Algorithm -> env steps between evaluations, overriding the cases'.
    env_overrides : dict
        Env keyword arguments on top of every case's (ablations).
    zoo : dict
        Algorithm -> hyperparameter file in ``configs/rl-zoo/`` (default ``<algo>.yml``).
    """

    algos: tuple
    cases: tuple
    seeds: tuple
    eval_episodes: int = 32
    budget: dict | None = None  #: algo -> steps, overriding every case's budget (--quick)
    eval_every: dict | None = None
    env_overrides: dict = field(default_factory=dict)  #: env keyword arguments on top of every case's (ablations)
    zoo: dict = field(default_factory=dict)  #: algo -> file in configs/rl-zoo/ (default <algo>.yml)

    def hyperparams(self, algo: str) -> dict:
        """The validated hyperparameters of an algorithm in this design.

        Parameters
        ----------
        algo : str
            ``"ppo"`` or ``"sac"``.

        Returns
        -------
        dict
            :func:`agents.zoo.load_zoo_hyperparams` of ``zoo[algo]`` (default ``configs/rl-zoo/<algo>.yml``).
        """
        from .zoo import load_zoo_hyperparams, zoo_config_path

        if algo not in self.zoo:
            return load_zoo_hyperparams(algo)
        return load_zoo_hyperparams(algo, zoo_config_path(algo).parent / self.zoo[algo])

    def env_kwargs(self, case: str) -> dict:
        """The env keyword arguments of a case in this design.

        Parameters
        ----------
        case : str
            A key of :data:`CASES`.

        Returns
        -------
        dict
            The case's ``env_kwargs`` with ``env_overrides`` on top.
        """
        return {**CASES[case].env_kwargs, **self.env_overrides}

    def runs(self) -> list:
        """Every run of the design, seed-major (an interrupted benchmark has every case at its first seeds).

        Returns
        -------
        list of tuple
            ``(algo, case, seed, budget, eval_every)``.
        """
        out = []
        for seed in self.seeds:
            for case in self.cases:
                c = CASES[case]
                for algo in self.algos:
                    if algo not in c.budget and self.budget is None:
                        continue  # e.g. SAC on the randomized cases: not part of the benchmark
                    b = (self.budget or c.budget)[algo]
                    e = min((self.eval_every or c.eval_every)[algo], b)
                    out.append((algo, case, int(seed), int(b), int(e)))
        return out


def store_path(out: str, algo: str) -> str:
    """The store of one algorithm (its hyperparameters are part of its design).

    Parameters
    ----------
    out : str
        The benchmark's output folder.
    algo : str
        ``"ppo"`` or ``"sac"``.

    Returns
    -------
    str
        ``<out>/results-<algo>.sqlite``.
    """
    return os.path.join(os.path.abspath(out), STORE_FILE.format(algo=algo))


def run_benchmark(design: Design, out: str, *, select=None, execution=None, command: str | None = None,
                  numba_threads: int = 1) -> list:
    """Run the tasks of a design through the sweep engine, one store per algorithm (:func:`store_path`).

    One run per worker call. A store belongs to the whole design of its algorithm, so the rest can
    run into it later (``Execution(resume=True)``).

    Parameters
    ----------
    design : Design
        The study.
    out : str
        The output folder.
    select : callable, optional
        ``select(algo, case, seed) -> bool``: the runs of this invocation (default all).
    execution : Execution, optional
        How the runs execute (:class:`~twinsat_gym.sweep.Execution`, default all local cores).
    command : str, optional
        Recorded in the stores.
    numba_threads : int
        Numba threads of each run's batched env.

    Returns
    -------
    list of SweepOutcome
        One per algorithm that had something selected.
    """
    from twinsat_gym.sweep import run_tasks

    ex = (execution or Execution()).replace(chunk_size=1)  # one run per call: stored as soon as it ends
    out = os.path.abspath(out)
    os.makedirs(out, exist_ok=True)
    outcomes = []
    for algo in design.algos:
        hp = design.hyperparams(algo)
        tasks, labels, chosen = [], [], []
        for a, case, seed, budget, every in design.runs():
            if a != algo:
                continue
            if select is None or select(algo, case, seed):
                chosen.append(len(tasks))
            task = {"algo": algo, "case": case, "seed": seed, "budget": budget, "eval_every": every,
                    "eval_episodes": design.eval_episodes, "hyperparams": hp,
                    "run_dir": os.path.join(out, "runs", algo, case, f"seed{seed}"),
                    "numba_threads": int(numba_threads)}
            if design.env_overrides:  # (absent otherwise, so the tasks of the plain design keep their keys)
                task["env_overrides"] = dict(design.env_overrides)
            tasks.append(task)
            labels.append(f"{algo}/{case}/seed{seed}")
        if not chosen:
            continue
        outcomes.append(run_tasks(
            TASK_PATH, tasks, out_store=store_path(out, algo), execution=ex, labels=labels,
            points=[{"algo": t["algo"], "case": t["case"], "seed": t["seed"]} for t in tasks],
            config={"task": TASK_PATH, "design": asdict(design), "algo": algo, "hyperparameters": hp},
            command=command, desc=f"rl-benchmark {algo}", select=chosen))
        if outcomes[-1].interrupted:
            break
    return outcomes


def stored_invocations(out: str) -> list:
    """Every invocation that wrote into the stores of a benchmark folder.

    Parameters
    ----------
    out : str
        The benchmark's output folder.

    Returns
    -------
    list of dict
        The store, the exact command, when it started, its state and how many runs it computed.
    """
    from twinsat_gym.sweep import ResultStore

    rows = []
    for a in DEFAULT_ALGOS:
        if os.path.isfile(store_path(out, a)):
            with ResultStore(store_path(out, a)) as st:
                rows += [{"store": os.path.basename(st.path), **r} for r in st.runs()]
    return rows


def stored_results(out: str) -> tuple[list, list]:
    """The results in every algorithm's store of a benchmark folder.

    Parameters
    ----------
    out : str
        The benchmark's output folder.

    Returns
    -------
    results : list of dict
        The metrics of the runs that finished.
    failed : list of (str, str)
        ``(label, error)`` of the failed runs.
    """
    from twinsat_gym.sweep import ResultStore

    paths = [store_path(out, a) for a in DEFAULT_ALGOS if os.path.isfile(store_path(out, a))]
    if not paths:
        raise ValueError(f"--out={out!r}: no results-<algo>.sqlite there (run the benchmark first)")
    ok, failed = [], []
    for path in paths:
        with ResultStore(path) as st:
            for r in st.results():
                if r.status == "ok":
                    ok.append(r.metrics)
                else:
                    failed.append((r.label, r.error))
    return ok, failed


# ------------------------------------------------------------------------------------ the report
@contextlib.contextmanager
def _seeded_rliable(seed: int):
    """Around rliable's bootstrap calls, reproducibly. rliable's ``StratifiedBootstrap`` draws its
    resamples from numpy's global generator (``np.random.choice`` in ``update_indices``) whatever
    ``random_state`` it is handed, so two reports from the same runs had different intervals in
    their last digit. The global generator is seeded with ``seed`` here and restored afterwards
    (the caller's stream is untouched). Also silences arch's FutureWarning about the RandomState
    that rliable hands it (deprecated in arch >= 7; results unchanged)."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", category=FutureWarning, module="arch.bootstrap")
            yield
    finally:
        np.random.set_state(state)


def _aggregates(mat: np.ndarray, reps: int, poi_reps: int, seed: int = 0) -> dict:
    """IQM, optimality gap (gamma = 1: the reference agent's level) and the probability of improvement
    over the reference (a constant score of 1; ties count one half; stored as ``p_over_lqr``, the
    reference of the paper's cases) of one algorithm's normalized scores
    ``mat`` (n_seeds, n_cases), with stratified-bootstrap 95 % intervals (rliable); with one
    seed the point values only."""
    from rliable import library as rly
    from rliable import metrics

    iqm, gap = metrics.aggregate_iqm(mat), metrics.aggregate_optimality_gap(mat, 1.0)
    p_lqr = metrics.probability_of_improvement(mat, np.ones_like(mat))
    out = {"iqm": float(iqm), "optimality_gap": float(gap), "p_over_lqr": float(p_lqr),
           "iqm_ci": None, "optimality_gap_ci": None, "p_over_lqr_ci": None}
    if mat.shape[0] < 2:
        return out
    rs = np.random.RandomState(seed)
    agg = lambda x: np.array([metrics.aggregate_iqm(x), metrics.aggregate_optimality_gap(x, 1.0)])  # noqa: E731
    with _seeded_rliable(seed):
        _, ci = rly.get_interval_estimates({"a": mat}, agg, reps=reps, random_state=rs)
        out["iqm_ci"] = [float(ci["a"][0, 0]), float(ci["a"][1, 0])]
        out["optimality_gap_ci"] = [float(ci["a"][0, 1]), float(ci["a"][1, 1])]
        out["p_over_lqr_ci"] = _poi_ci(mat, np.ones_like(mat), poi_reps, rs)
    return out


def _poi_ci(x: np.ndarray, y: np.ndarray, reps: int, rs) -> list:
    """95 % stratified-bootstrap interval of rliable's probability of improvement P(X > Y)."""
    from rliable import library as rly
    from rliable import metrics

    _, ci = rly.get_interval_estimates({"p": (x, y)}, metrics.probability_of_improvement, reps=reps,
                                       random_state=rs)
    lo, hi = (float(v) for v in np.ravel(ci["p"])[:2])
    return [lo, hi]


def _rliable_table(per_algo: dict, reps: int = 5000, poi_reps: int = 500, seed: int = 0) -> dict:
    """rliable's statistics of the normalized scores. ``per_algo``: algo -> {"cases", "seeds",
    "matrix" (n_seeds, n_cases)} (its own complete runs). Per algorithm: :func:`_aggregates` over its
    own cases and seeds. Per pair of algorithms: the probability of improvement over their shared
    cases and seeds (at least two), P(Y > X) = 1 - P(X > Y). Each pair is bootstrapped once; the
    probability of improvement is the costly statistic (a Mann-Whitney statistic per case and
    resample), hence its fewer resamples."""
    from rliable import metrics

    aggregates = {a: {"cases": v["cases"], "seeds": v["seeds"], **_aggregates(v["matrix"], reps, poi_reps, seed)}
                  for a, v in per_algo.items()}
    pairs = {}
    names = sorted(per_algo)
    rs = np.random.RandomState(seed)
    for i, x in enumerate(names):
        for y in names[i + 1:]:
            vx, vy = per_algo[x], per_algo[y]
            cases = [c for c in vx["cases"] if c in vy["cases"]]
            seeds = [s for s in vx["seeds"] if s in vy["seeds"]]
            if not cases or len(seeds) < 2:
                continue

            def sub(v, cases=cases, seeds=seeds):
                return v["matrix"][np.ix_([v["seeds"].index(s) for s in seeds], [v["cases"].index(c) for c in cases])]

            mx, my = sub(vx), sub(vy)
            p = float(metrics.probability_of_improvement(mx, my))
            with _seeded_rliable(seed):
                lo, hi = _poi_ci(mx, my, poi_reps, rs)
            pairs[f"{x}>{y}"] = {"p": p, "ci": [lo, hi], "cases": cases, "seeds": seeds}
            pairs[f"{y}>{x}"] = {"p": 1.0 - p, "ci": [1.0 - hi, 1.0 - lo], "cases": cases, "seeds": seeds}
    return {"aggregates": aggregates, "probability_of_improvement": pairs, "reps": reps, "poi_reps": poi_reps}


def _band(values: np.ndarray, seed: int = 0) -> tuple:
    """Mean and 95 % bootstrap band across seeds, per checkpoint (values (n_seeds, n_points))."""
    from rliable import library as rly

    if values.shape[0] < 2:
        m = values.mean(axis=0)
        return m, m, m
    with _seeded_rliable(seed):
        point, ci = rly.get_interval_estimates({"x": values}, lambda x: np.mean(x, axis=0), reps=2000,
                                               random_state=np.random.RandomState(seed))
    return point["x"], ci["x"][0], ci["x"][1]


def _tension_summary(finals: list) -> dict:
    """Mean peak tension, largest peak tension, rated tension and tether_break fraction over final
    evaluations (None where the evaluations do not record them)."""
    if not finals or not all("peak_tension" in f for f in finals):
        return dict.fromkeys(("final_peak_tension", "final_max_peak_tension", "rated_tension", "final_tether_break"))
    return {"final_peak_tension": float(np.mean([f["peak_tension"] for f in finals])),
            "final_max_peak_tension": float(max(f["max_peak_tension"] for f in finals)),
            "rated_tension": finals[0]["rated_tension"],
            "final_tether_break": float(np.mean([f["tether_break"] for f in finals]))}


def build_report(results: list, failed: list, base: dict, prov: dict, reps: int = 5000, poi_reps: int = 500) -> dict:
    """Aggregate the stored runs into the report.

    Per (algo, case) the survival summary and the curves, per algo the rliable scores.

    Parameters
    ----------
    results : list of dict
        :func:`stored_results`' finished runs.
    failed : list of (str, str)
        Its failed runs.
    base : dict
        Case -> :func:`baselines`.
    prov : dict
        Provenance record.
    reps : int
        Bootstrap resamples of the rliable intervals.
    poi_reps : int
        Bootstrap resamples of the probability of improvement.

    Returns
    -------
    dict
        The report: ``provenance``, ``rows``, ``curves``, ``rliable``, ``baselines``, ``failed``.
    """
    groups: dict = {}
    for r in results:
        groups.setdefault((r["algo"], r["case"]), []).append(r)
    rows, curves = [], {}
    for (algo, case), runs in sorted(groups.items(), key=lambda kv: (kv[0][0], list(CASES).index(kv[0][1]))):
        runs = sorted(runs, key=lambda r: r["seed"])
        reached = [r["steps_to_target"] for r in runs if r["steps_to_target"] is not None]
        final_ok = [r for r in runs if r["final"]["survival"] >= TARGET_SURVIVAL]
        try:
            score = [normalized_score(r["final"]["return"], base[case]) for r in runs]
        except ValueError:  # e.g. an ablation whose reward ranks the passive system above the reference
            score = [math.nan] * len(runs)
        rows.append({"algo": algo, "case": case, "kind": CASES[case].kind, "seeds": len(runs),
                     "budget": runs[0]["budget"], "reached_target": len(reached),
                     "final_at_target": len(final_ok),
                     "median_steps_to_target": float(np.median(reached)) if reached else None,
                     "final_survival": float(np.mean([r["final"]["survival"] for r in runs])),
                     "final_peak_pitch_deg": float(np.mean([r["final"]["peak_pitch_deg"] for r in runs])),
                     "normalized_score": float(np.mean(score)) if score else math.nan,
                     "wall_time_s": float(np.mean([r["wall_time_s"] for r in runs])),
                     "scores": score, "seed_list": [r["seed"] for r in runs],
                     "finals": [r["final"] for r in runs], "reference": reference_name(base[case]),
                     **_tension_summary([r["final"] for r in runs])})
        steps = runs[0]["curve"]["steps"]
        same = [r for r in runs if r["curve"]["steps"] == steps]
        curves[f"{algo}/{case}"] = {
            "steps": steps, "n_seeds": len(same),
            **{k: np.array([r["curve"][k] for r in same], dtype=float).tolist()
               for k in ("survival", "return", "peak_pitch_deg", "peak_tension")
               if all(k in r["curve"] for r in same)}}
    per_algo = {}
    for algo in sorted({r["algo"] for r in rows}):
        # seeds x cases: the largest complete block (cases with finite scores x seeds all of them
        # finished), e.g. the cases that ran seeds 0-4 rather than every case at seed 0
        rows_a = [r for r in rows if r["algo"] == algo and all(math.isfinite(v) for v in r["scores"])]
        best = (0, [], [])
        for cand in {tuple(r["seed_list"]) for r in rows_a}:
            mine_c = [r for r in rows_a if set(cand) <= set(r["seed_list"])]
            if len(mine_c) * len(cand) > best[0]:
                best = (len(mine_c) * len(cand), mine_c, sorted(cand))
        _, mine, seeds = best
        if not seeds:
            continue
        mat = np.array([[r["scores"][r["seed_list"].index(s)] for r in mine] for s in seeds])
        per_algo[algo] = {"cases": [r["case"] for r in mine], "seeds": seeds, "matrix": mat}
    stats = _rliable_table(per_algo, reps, poi_reps) if per_algo else {}
    return {"provenance": prov, "rows": rows, "curves": curves, "rliable": stats, "baselines": base,
            "failed": [{"run": lab, "error": err} for lab, err in failed]}


def _fmt(v, spec=".3g"):
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def survival_table(rep: dict) -> str:
    """The markdown table of survival, steps to 95 %, peak pitch (deg) and score per algorithm and case.

    Parameters
    ----------
    rep : dict
        The report, as :func:`build_report` returns it.

    Returns
    -------
    str
        The table.
    """
    lines = ["| algorithm | case | kind | budget | seeds >= 95 % survival (any eval / final) | median steps to 95 % | "
             "final survival | peak pitch (deg) | normalized score | wall s/run |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rep["rows"]:
        b = rep["baselines"][r["case"]]
        lines.append(f"| {r['algo']} | {r['case']} | {r['kind']} | {r['budget']:,} | "
                     f"{r['reached_target']}/{r['seeds']} / {r['final_at_target']}/{r['seeds']} | "
                     f"{_fmt(r['median_steps_to_target'], ',.0f')} | "
                     f"{100 * r['final_survival']:.0f} % | {r['final_peak_pitch_deg']:.2f} (passive "
                     f"{b['passive']['peak_pitch_deg']:.2f}, {_label(reference_name(b))} "
                     f"{b[reference_name(b)]['peak_pitch_deg']:.2f}) | "
                     f"{_fmt(r['normalized_score'], '.2f')} | {r['wall_time_s']:.0f} |")
    return "\n".join(lines)


def _label(ref: str) -> str:
    return "LQR" if ref == "lqr" else ref


def _reference_label(rep: dict) -> str:
    """The reference agent's name for a report's headers: one name if every case has the same, else
    ``"reference"``."""
    refs = {reference_name(b) for b in rep["baselines"].values()}
    return _label(refs.pop()) if len(refs) == 1 else "reference"


def tension_table(rep: dict) -> str:
    """The markdown table of survival, peak pitch and peak tension against the rated tension, per case,
    for passive, the reference agent and each algorithm (mean over seeds of the final evaluations).

    Peak tension: an episode's largest step-end tension C max(eps, 0), units of m2 L_ref Omega^2; the
    table gives its mean and largest value over the evaluation episodes (over seeds too for an
    algorithm) and the episodes ended by ``tether_break`` (the rated tension, or the strain limit,
    exceeded at a step end).

    Parameters
    ----------
    rep : dict
        The report, as :func:`build_report` returns it.

    Returns
    -------
    str
        The table; empty when no case's evaluation records a peak tension.
    """
    lines = ["| case | agent | seeds | survival | peak pitch (deg) | peak tension, mean / max | rated tension | "
             "max / rated | episodes ended by tether_break |", "|---|---|---|---|---|---|---|---|---|"]
    n = 0
    for case in [c for c in CASES if c in rep["baselines"]]:
        b = rep["baselines"][case]
        if "peak_tension" not in b["passive"]:
            continue
        rated = b["passive"].get("rated_tension")
        entries = [("passive", "-", [b["passive"]]), (_label(reference_name(b)), "-", [b[reference_name(b)]])]
        for r in rep["rows"]:
            if r["case"] == case and r.get("finals") and all("peak_tension" in f for f in r["finals"]):
                entries.append((r["algo"].upper(), str(r["seeds"]), r["finals"]))
        for name, seeds, evs in entries:
            top = max(e["max_peak_tension"] for e in evs)
            ratio = "-" if rated is None else f"{top / rated:.1e}"
            lines.append(f"| {case} | {name} | {seeds} | {100 * np.mean([e['survival'] for e in evs]):.0f} % | "
                         f"{np.mean([e['peak_pitch_deg'] for e in evs]):.2f} | "
                         f"{np.mean([e['peak_tension'] for e in evs]):.4g} / {top:.4g} | "
                         f"{'none' if rated is None else format(rated, '.4g')} | {ratio} | "
                         f"{100 * np.mean([e['tether_break'] for e in evs]):.0f} % |")
            n += 1
    return "\n".join(lines) if n else ""


def _ci(v) -> str:
    return "(one seed: no interval)" if v is None else f"[{v[0]:.3f}, {v[1]:.3f}]"


def rliable_markdown(rep: dict) -> str:
    """The markdown of the rliable aggregates (IQM, optimality gap, P(algorithm > reference)).

    Parameters
    ----------
    rep : dict
        The report, as :func:`build_report` returns it.

    Returns
    -------
    str
        The text and table.
    """
    st = rep["rliable"]
    if not st:
        return "(no complete runs to aggregate)"
    ref = _reference_label(rep)
    what = "discrete LQR" if ref == "LQR" else f"{ref} agent" if ref != "reference" else "reference agent"
    lines = [f"Normalized score 0 = passive, 1 = {what}; 95 % stratified-bootstrap intervals (rliable), over "
             "each algorithm's own cases and seeds.", "",
             f"| algorithm | cases x seeds | IQM | optimality gap (to {'the ' if ref == 'LQR' else ''}{ref}) | "
             f"P(algorithm > {ref}) |",
             "|---|---|---|---|---|"]
    for a, v in st["aggregates"].items():
        lines.append(f"| {a} | {len(v['cases'])} x {len(v['seeds'])} | {v['iqm']:.3f} {_ci(v['iqm_ci'])} | "
                     f"{v['optimality_gap']:.3f} {_ci(v['optimality_gap_ci'])} | "
                     f"{v['p_over_lqr']:.3f} {_ci(v['p_over_lqr_ci'])} |")
    if st["probability_of_improvement"]:
        lines += ["", "| probability of improvement | shared cases x seeds | P | 95 % CI |", "|---|---|---|---|"]
        for k, v in st["probability_of_improvement"].items():
            lines.append(f"| P({k.replace('>', ' > ')}) | {len(v['cases'])} x {len(v['seeds'])} | {v['p']:.3f} | "
                         f"{_ci(v['ci'])} |")
    return "\n".join(lines)


def plot_curves(rep: dict, path: str) -> None:
    """Learning curves (return and survival against env steps, with bands over seeds), one column per case.

    Where every curve records them (the real-stiffness study), two more rows: the peak pitch (deg)
    and the peak step-end tension (log scale, with the rated tension).

    Parameters
    ----------
    rep : dict
        The report, as :func:`build_report` returns it.
    path : str
        The PNG to write.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = [c for c in CASES if any(k.endswith("/" + c) for k in rep["curves"])]
    if not cases:
        return
    keys = ["return", "survival"]
    if all("peak_tension" in cv for cv in rep["curves"].values()) and all(
            "peak_tension" in rep["baselines"][c]["passive"] for c in cases):
        keys += ["peak_pitch_deg", "peak_tension"]
    nk = len(keys)
    labels = {"return": "eval return", "survival": "eval survival (%)", "peak_pitch_deg": "eval peak pitch (deg)",
              "peak_tension": "eval peak tension"}
    ncol = min(5, len(cases))
    blocks = -(-len(cases) // ncol)  # cases wrap into blocks of nk rows (return, survival, ...)
    fig, axes = plt.subplots(nk * blocks, ncol, figsize=(3.2 * ncol, 2.7 * nk * blocks), squeeze=False)
    for k in range(len(cases), blocks * ncol):
        for i in range(nk):
            axes[nk * (k // ncol) + i, k % ncol].set_visible(False)
    colors = {"ppo": "tab:blue", "sac": "tab:orange"}
    for j, case in enumerate(cases):
        b = rep["baselines"][case]
        for i, key in enumerate(keys):
            ax = axes[nk * (j // ncol) + i, j % ncol]
            for algo in sorted({k.split("/")[0] for k in rep["curves"]}):
                cv = rep["curves"].get(f"{algo}/{case}")
                if not cv or not cv["steps"]:
                    continue
                vals = np.array(cv[key]) * (100.0 if key == "survival" else 1.0)
                m, lo, hi = _band(vals)
                x = np.array(cv["steps"]) / 1e3
                ax.plot(x, m, color=colors.get(algo), label=f"{algo} (n={cv['n_seeds']})")
                ax.fill_between(x, lo, hi, color=colors.get(algo), alpha=0.25, lw=0)
            for name, style in (("passive", ":"), (reference_name(b), "--")):
                v = b[name][key] * (100.0 if key == "survival" else 1.0)
                ax.axhline(v, color="k", ls=style, lw=1, label=name)
            if key == "peak_tension":
                ax.set_yscale("log")
                if b["passive"].get("rated_tension") is not None:
                    ax.axhline(b["passive"]["rated_tension"], color="tab:red", lw=1, label="rated")
                    ax.legend(fontsize=6)
            ax.set_xlabel("env steps (1e3)")
            ax.set_ylabel(labels[key])
            if i == 0:
                ax.set_title(f"{case} ({CASES[case].kind})", fontsize=9)
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    prov = rep["provenance"]
    fig.text(0.01, 0.005, f"{prov['command']}  |  git {prov['git_commit']}  |  {prov['created_utc']}", fontsize=6)
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(rep: dict, out: str) -> list:
    """Write ``summary.md``, ``summary.csv``, ``curves.csv``, ``rl_benchmark.json``, ``learning_curves.png``.

    Parameters
    ----------
    rep : dict
        The report, as :func:`build_report` returns it.
    out : str
        The output folder.

    Returns
    -------
    list of str
        The paths written.
    """
    paths = []
    prov = rep["provenance"]
    zoo = (prov.get("design") or {}).get("zoo") or {}
    files = ", ".join(f"`configs/rl-zoo/{zoo[a]}`" for a in sorted(zoo))
    hp = "`configs/rl-zoo/<algo>.yml`" + (f" (here {files} for {', '.join(sorted(zoo))})" if zoo else "")
    md = ["# TwinSat-v0 RL benchmark: learning from scratch", "",
          f"Command: `{prov['command']}`  ", f"git commit {prov['git_commit']}, {prov['created_utc']}, "
          f"{prov['machine']}", "", f"Hyperparameters: {hp}; evaluation: deterministic policy on "
          f"the same seeded episodes as the baselines (seeds {EVAL_SEED}..).", "",
          "## Survival", "", survival_table(rep), ""]
    tt = tension_table(rep)
    if tt:
        md += ["## Tensions (step ends) against the rated load", "", tt, ""]
    md += ["## Aggregate scores", "", rliable_markdown(rep), "",
          "![learning curves](learning_curves.png)", ""]
    inv = prov.get("invocations") or []
    if inv:
        md += ["## The commands that computed these runs", "",
               "Each invocation that wrote into the stores (a study run in parts has several):", ""]
        md += [f"- `{r.get('command')}` ({r.get('store')}, started {r.get('started_at')}, {r.get('state')}, "
               f"{r.get('n_computed')} run(s))" for r in inv]
        md += [""]
    if rep["failed"]:
        md += ["## Failed runs (rerun with --resume --retry-errors)", ""]
        md += [f"- {f['run']}: {f['error'].strip().splitlines()[-1] if f['error'] else '?'}" for f in rep["failed"]]
    p = os.path.join(out, "summary.md")
    with open(p, "w") as fh:
        fh.write("\n".join(md) + "\n")
    paths.append(p)
    cols = ["algo", "case", "kind", "seeds", "budget", "reached_target", "final_at_target", "median_steps_to_target",
            "final_survival", "final_peak_pitch_deg", "normalized_score", "wall_time_s", "reference",
            "final_peak_tension", "final_max_peak_tension", "rated_tension", "final_tether_break"]
    from twinsat_gym.provenance import write_csv

    paths += [str(f) for f in write_csv(os.path.join(out, "summary.csv"), cols,
                                        ([r[c] for c in cols] for r in rep["rows"]), prov)]

    def _curve_rows():
        for key, cv in rep["curves"].items():
            algo, case = key.split("/")
            for s in range(cv["n_seeds"]):
                for k, st in enumerate(cv["steps"]):
                    yield [algo, case, s, st, cv["survival"][s][k], cv["return"][s][k], cv["peak_pitch_deg"][s][k]]

    paths += [str(f) for f in write_csv(os.path.join(out, "curves.csv"), ["algo", "case", "seed_index", "steps",
                                        "survival", "return", "peak_pitch_deg"], _curve_rows(), prov)]
    p = os.path.join(out, "rl_benchmark.json")
    with open(p, "w") as fh:
        json.dump({k: v for k, v in rep.items()}, fh, indent=2, default=lambda o: np.asarray(o).tolist())
    paths.append(p)
    p = os.path.join(out, "learning_curves.png")
    plot_curves(rep, p)
    paths.append(p)
    return paths


# ------------------------------------------------------------------------------------ shipping
#: the cases whose seed-0 PPO run ships in ``models/`` (the compare cases)
SHIP_CASES = ("nominal", "short-tether", "small-offset")


def ship_runs(out: str, models_dir: str, algo: str = "ppo", seeds=range(5), cases=SHIP_CASES) -> list:
    """Copy, for each case, the best finished run of ``algo`` to ``models_dir``.

    As ``<algo>-scratch-<scenario>-<mode>.zip`` with its ``.vecnormalize.pkl`` and its run record
    (``.json``, marked ``"training": "from scratch"``). Best = the highest final (survival, return)
    on the benchmark's own evaluation episodes (seeds 10000..), which are disjoint from
    ``twinsat compare``'s and the tests' episodes.

    Parameters
    ----------
    out : str
        The benchmark's output folder.
    models_dir : str
        Where the models go.
    algo : str
        ``"ppo"`` or ``"sac"``.
    seeds : iterable of int
        The seeds to choose from.
    cases : sequence of str
        The cases to ship.

    Returns
    -------
    list of str
        The model paths written.
    """
    import shutil

    written = []
    for case in cases:
        c = CASES[case]
        found = []
        for seed in seeds:
            run_dir = os.path.join(os.path.abspath(out), "runs", algo, case, f"seed{seed}")
            rec_path = os.path.join(run_dir, "run.json")
            if os.path.isfile(rec_path):
                with open(rec_path) as fh:
                    rec = json.load(fh)
                found.append(((rec["final"]["survival"], rec["final"]["return"]), seed, run_dir, rec))
        if not found:
            raise ValueError(f"ship: no finished run of {algo}/{case} with seeds {list(seeds)} in {out}")
        _, seed, run_dir, rec = max(found, key=lambda f: (f[0], -f[1]))
        dest = os.path.join(models_dir, f"{algo}-scratch-{c.env_kwargs.get('scenario', case)}-"
                                        f"{c.env_kwargs['action_mode']}")
        os.makedirs(models_dir, exist_ok=True)
        shutil.copyfile(os.path.join(run_dir, "model.zip"), dest + ".zip")
        norm = os.path.join(run_dir, "vecnormalize.pkl")
        if os.path.isfile(norm):
            shutil.copyfile(norm, dest + ".vecnormalize.pkl")
        rec = {**rec, "training": "from scratch (no behaviour cloning): twinsat rl-benchmark; the best final "
               f"evaluation of seeds {sorted(f[1] for f in found)} (evaluation seeds {EVAL_SEED}..)",
               "shipped_from": run_dir, "candidates": {f"seed{f[1]}": f[3]["final"] for f in found}}
        with open(dest + ".json", "w") as fh:
            json.dump(rec, fh, indent=2, default=str)
        written.append(dest + ".zip")
    return written


# ------------------------------------------------------------------------------------ command line
def add_arguments(parser) -> None:
    """Add the options of ``twinsat rl-benchmark`` to a parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("--out", default=None, help="output folder (results-<algo>.sqlite, runs/, report); "
                        "default rl-benchmark, or rl-benchmark-quick with --quick")
    parser.add_argument("--quick", action="store_true",
                        help=f"cases {','.join(QUICK['cases'])}, seeds 0-1, short budgets: the pipeline in minutes "
                        "(its own design, so its own --out)")
    parser.add_argument("--algos", default=None, help="run and report only these algorithms (default ppo,sac)")
    parser.add_argument("--design", default="circular", choices=tuple(DESIGNS),
                        help=f"the study: 'circular' (cases {','.join(CIRCULAR_CASES)}) or, beyond the paper, "
                        f"'elliptic' (case eccentric) or 'real' (C >= 1e8: {','.join(REAL_CASES)}; seeds 0-2); "
                        "each its own stores, so its own --out")
    parser.add_argument("--cases", default=None, help="run and report only these cases of the design (default all)")
    parser.add_argument("--seeds", default=None, help="run and report only these seeds, e.g. 0-4 (default 0-9; "
                        "the rest of the design can follow later with --resume)")
    parser.add_argument("--eval-episodes", type=int, default=None, help="evaluation episodes per checkpoint "
                        "(default 32; --quick 8)")
    add_execution_arguments(parser, what="runs", resume_help="run only what is missing from the stores in OUT")
    parser.add_argument("--report-only", action="store_true",
                        help="no training: write the report from what the stores in OUT hold (e.g. mid-run)")
    parser.add_argument("--env-override", action="append", default=[], metavar="KEY=VALUE",
                        help="an env keyword argument on top of every case's (YAML value, e.g. length_range=0.1 or "
                        "'reward_weights={survival: 0}'): an ablation of the interface, its own design (own --out)")
    parser.add_argument("--ship", default=None, metavar="DIR",
                        help=f"after the report, copy the best of seeds 0-4 of PPO on {', '.join(SHIP_CASES)} "
                        "(by their final evaluation) to DIR (e.g. models) as ppo-scratch-<scenario>-<mode>.zip")
    parser.add_argument("--numba-threads", type=int, default=1, help="numba threads per run")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


FULL = Design(DEFAULT_ALGOS, CIRCULAR_CASES, tuple(range(10)))
ELLIPTIC = Design(DEFAULT_ALGOS, ("eccentric",), tuple(range(10)))
#: real stiffness (C >= 1e8, rated tension enforced): three seeds, PPO with the minibatch of
#: configs/ppo/stiff-short-tether.yaml (configs/rl-zoo/ppo-real.yml)
REAL = Design(DEFAULT_ALGOS, REAL_CASES, (0, 1, 2), zoo={"ppo": "ppo-real.yml"})
#: --design: the studies a run belongs to (each its own stores, so its own --out)
DESIGNS = {"circular": FULL, "elliptic": ELLIPTIC, "real": REAL}


def quick_design(eval_episodes: int | None = None) -> Design:
    """The design of ``--quick``: the quick cases, seeds, budgets and evaluation intervals.

    Parameters
    ----------
    eval_episodes : int, optional
        Episodes per evaluation (default the quick design's).

    Returns
    -------
    Design
        The quick study.
    """
    return Design(DEFAULT_ALGOS, QUICK["cases"], QUICK["seeds"], eval_episodes or QUICK["eval_episodes"],
                  dict(QUICK["budget"]), dict(QUICK["eval_every"]))


def parse_overrides(items) -> dict:
    """Env keyword arguments from ``KEY=VALUE`` items (YAML values), validated by the env.

    Parameters
    ----------
    items : sequence of str or None
        The items.

    Returns
    -------
    dict
        The keyword arguments.
    """
    import yaml

    from twinsat_gym.envs.vector_env import TwinSatVectorEnv

    out = {}
    for item in items or ():
        key, sep, val = str(item).partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--env-override={item!r} must be KEY=VALUE")
        if key.strip() in ("scenario", "params", "action_mode"):
            raise ValueError(f"--env-override={item!r}: {key.strip()} belongs to the case, not to an override")
        out[key.strip()] = yaml.safe_load(val)
    if out:
        TwinSatVectorEnv(1, **out)  # a ValueError naming the argument, its value and the allowed range
    return out


def design_from_args(args):
    """The study and the part of it this invocation runs.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options.

    Returns
    -------
    design : Design
        The whole study (:data:`FULL`, or the quick one).
    selection : tuple
        ``(algos, cases, seeds)`` this invocation runs and reports (subsets of the design).
    """
    from .multiseed import parse_seeds

    over = parse_overrides(getattr(args, "env_override", None))
    if args.quick:
        design = quick_design(args.eval_episodes)
    else:
        full = DESIGNS[getattr(args, "design", "circular")]
        design = dataclasses.replace(full, eval_episodes=args.eval_episodes or full.eval_episodes)
    if over:
        design = dataclasses.replace(design, env_overrides=over)
    algos = check_choices("--algos", args.algos, design.algos) if args.algos else design.algos
    cases = check_choices("--cases", args.cases, design.cases) if args.cases else design.cases
    seeds = tuple(parse_seeds(args.seeds)) if args.seeds else design.seeds
    bad = [s for s in seeds if s not in design.seeds]
    if bad:
        raise ValueError(f"--seeds={args.seeds!r}: {bad} are outside the design's seeds "
                         f"{design.seeds[0]}-{design.seeds[-1]}")
    return design, (algos, cases, seeds)


def run(args) -> int:
    """Run ``twinsat rl-benchmark``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`).

    Returns
    -------
    int
        Exit code: 0, 1 when runs failed, 130 when interrupted.
    """
    from twinsat_gym.provenance import record

    from .config import limit_threads

    if args.eval_episodes is not None and not 1 <= args.eval_episodes <= 10_000:
        raise ValueError(f"--eval-episodes={args.eval_episodes!r} is outside the allowed range [1, 10000]")
    execution = Execution.from_args(args)
    design, (algos, cases, seeds) = design_from_args(args)
    limit_threads(args.numba_threads)
    if args.out is None:
        args.out = "rl-benchmark-quick" if args.quick else "rl-benchmark"
    out = os.path.abspath(args.out)
    prov = record({"design": asdict(design), "selection": {"algos": algos, "cases": cases, "seeds": seeds},
                   "out": out})

    def select(a, c, s):
        return a in algos and c in cases and s in seeds

    wanted = {(a, c, s) for a, c, s, _, _ in design.runs() if select(a, c, s)}
    interrupted = False
    if not args.report_only:
        print(f"rl-benchmark: {len(wanted)} of the design's {len(design.runs())} runs ({', '.join(algos)} x "
              f"{len(cases)} cases x {len(seeds)} seeds) on backend {execution.backend} -> {out}")
        outcomes = run_benchmark(design, out, select=select, execution=execution, command=prov["command"],
                                 numba_threads=args.numba_threads)
        interrupted = any(o.interrupted for o in outcomes)
        for o in outcomes:
            print(f"{os.path.basename(o.store_path)}: {o.n_computed} run(s) in {o.wall_time:.0f} s "
                  f"({o.n_errors_run} failed), {o.n_skipped} already stored")
    results, failed = stored_results(out)
    results = [r for r in results if (r["algo"], r["case"], r["seed"]) in wanted]
    prov["invocations"] = stored_invocations(out)
    if not results:
        print("no finished runs to report")
        return 1
    cases = sorted({r["case"] for r in results}, key=list(CASES).index)
    ep = design.eval_episodes
    base = {c: baselines(design.env_kwargs(c), ep, CASES[c]) for c in cases}
    with open(os.path.join(out, "baselines.json"), "w") as fh:
        json.dump(base, fh, indent=2)
    rep = build_report(results, failed, base, prov)
    paths = write_report(rep, out)
    print(survival_table(rep))
    print()
    print(rliable_markdown(rep))
    print("\nwrote " + ", ".join(os.path.relpath(p) for p in paths))
    if args.ship:
        for p in ship_runs(out, args.ship):
            print(f"shipped {os.path.relpath(p)}")
    if interrupted:
        print(f"interrupted: continue with the same command and --resume (--out {args.out})")
        return 130
    return 1 if failed else 0


__all__ = ["CASES", "Case", "Design", "EVAL_SEED", "baselines", "build_report", "evaluate", "normalized_score",
           "run_benchmark", "train_eval_task", "write_report"]
