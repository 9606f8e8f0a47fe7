"""``twinsat warmup``: compile the kernels a new installation runs first, into numba's disk cache.

numba compiles a kernel the first time a process calls it and keeps the machine code on disk
(``cache=True``, :mod:`twinsat_gym.jit`): from an empty cache the first calls of a fresh
installation pay their compilation, every later process loads the machine code.
This command pays that once, as the last step of the installation (the README's install command
runs it), on every core: the kernel groups below compile in parallel worker processes, each writing
its machine code to the cache, and a final check pass in one fresh process records every kernel it
still had to compile (none, unless two workers raced on one cache index; that pass compiles it).

Each group runs the cheapest calls that go through the same compiled functions, with the same
argument types, as a user's first calls: a group is complete when a fresh process that makes those
calls after the warmup compiles nothing (``tests/test_warmup.py`` checks this for ``env``).

The cache is machine-specific (numba keys it on the CPU and its own version) and lives beside the
sources (``__pycache__``, or ``NUMBA_CACHE_DIR`` when set), so the warmup belongs to the
installation, not to the package files: rerun it after upgrading numba or editing a kernel source.
"""

from __future__ import annotations

import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context

from ..plugins import WarmupGroup, load, providers
from ..validation import check_choices

DESCRIPTION = ("Compile the kernels that a new installation runs first (the environment's step, single, batched "
               "and batched over threads, simulate's integrators on circular and elliptic orbits, the linear "
               "analysis, the event-driven integrator, the classical controllers and, with --groups all, the "
               "Floquet shooting and the three-axis env) into numba's disk cache, on every core, so that a "
               "user's first calls load machine code instead of compiling it. Run once after installing (the "
               "README's install command does), and "
               "again after upgrading numba or editing a kernel source.")


def _warm_env():
    import gymnasium as gym
    import numpy as np

    import twinsat_gym  # noqa: F401  (registers TwinSat-v0)
    from twinsat_gym.envs.engine import PARALLEL_MIN_ENVS
    from twinsat_gym.envs.vector_env import TwinSatVectorEnv

    env = gym.make("TwinSat-v0")  # every action mode and orbit runs these same kernels
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape, np.float32))
    env.unwrapped.kick(np.zeros(3))
    env.close()
    for n in (4, PARALLEL_MIN_ENVS):  # the serial step and the step over threads
        venv = TwinSatVectorEnv(num_envs=n, max_orbits=0.01)  # one-step episodes: the compiled autoreset too
        venv.reset(seed=0)
        for _ in range(2):
            venv.step(np.zeros(venv.action_space.shape, np.float32))
        venv.close()


def _warm_elliptic():
    import gymnasium as gym
    import numpy as np

    import twinsat_gym  # noqa: F401
    from twinsat_gym import SystemParams, simulate

    env = gym.make("TwinSat-v0", scenario="eccentric")
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape, np.float32))
    env.close()
    simulate(SystemParams(eccentricity=0.01), orbits=0.05)


def _warm_simulate():
    from twinsat_gym import SystemParams, simulate

    p = SystemParams()
    for method in ("dop853", "rk4", "etd4", "auto"):
        simulate(p, orbits=0.05, method=method)
    simulate(p, orbits=0.05, angle_limit_deg=45.0, max_strain=0.03)


def _warm_events():
    from twinsat_gym import SystemParams, simulate

    # slack and snap at real stiffness: every part of the event location runs
    simulate(SystemParams(C=1e8), orbits=0.005, method="events", angle_limit_deg=45.0)


def _warm_analysis():
    from twinsat_gym import SystemParams
    from twinsat_gym.analysis import analyze_stability, linearize

    p = SystemParams()
    analyze_stability(p)
    linearize(p)


def _warm_floquet():
    import numpy as np

    from twinsat_gym import SystemParams
    from twinsat_gym.analysis import floquet, floquet_batch

    p = SystemParams(eccentricity=0.005)
    floquet(p)
    floquet_batch([SystemParams(eccentricity=e) for e in np.linspace(0.001, 0.01, 64)])


def _warm_env3d():
    import gymnasium as gym
    import numpy as np

    import twinsat_gym  # noqa: F401  (registers TwinSat3D-v0)
    from twinsat_gym.envs.config3d import PARALLEL_MIN_ROWS3D
    from twinsat_gym.envs.vector3d_env import TwinSat3DVectorEnv

    env = gym.make("TwinSat3D-v0")
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape, np.float32))
    env.close()
    venv = TwinSat3DVectorEnv(num_envs=PARALLEL_MIN_ROWS3D)  # the step over threads
    venv.reset(seed=0)
    venv.step(np.zeros(venv.action_space.shape, np.float32))
    venv.close()


#: group name -> (the calls it makes, what they stand for); in the order the default runs them
GROUPS = {
    "env": (_warm_env, "gym.make('TwinSat-v0'), reset, step; the vector env, serial and over threads, with autoreset"),
    "simulate": (_warm_simulate, "simulate() with DOP853, RK4 and ETDRK4, with stop tests"),
    "elliptic": (_warm_elliptic, "the env on scenario 'eccentric' and simulate() on an elliptic orbit"),
    "analysis": (_warm_analysis, "the equilibrium, the Jacobian, eigenvalues (analyze_stability, linearize)"),
    "events": (_warm_events, "simulate(method='events'): the event-driven integrator at real stiffness"),
    "floquet": (_warm_floquet, "periodic orbits and Floquet multipliers, one orbit and a batch (elliptic science)"),
    "env3d": (_warm_env3d, "gym.make('TwinSat3D-v0'), reset, step; its vector env over threads (three axes)"),
}


#: what ``twinsat warmup`` compiles without ``--groups``: everything but the Floquet shooting and the
#: three-axis env
DEFAULT_GROUPS = ("env", "simulate", "elliptic", "analysis", "events")


# the groups other installed packages register (entry-point group ``twinsat_gym.warmup_groups``,
# :class:`~twinsat_gym.plugins.WarmupGroup`), after the library's own; UNAVAILABLE: name -> why
# a registered group could not be loaded
_REGISTERED, UNAVAILABLE = load("twinsat_gym.warmup_groups", WarmupGroup)
for _name in [n for n in _REGISTERED if n in GROUPS]:
    UNAVAILABLE[_name] = "the name is taken by a twinsat_gym group"
    del _REGISTERED[_name]
GROUPS.update({name: (group.calls, group.help) for name, group in _REGISTERED.items()})
DEFAULT_GROUPS = (*DEFAULT_GROUPS, *(name for name, group in _REGISTERED.items() if group.default))
#: the top-level packages whose compiled functions a group reports: this one and those registering groups
OWN_PACKAGES = tuple(sorted({"twinsat_gym", *providers("twinsat_gym.warmup_groups")}))


def parse_groups(text: str) -> list[str]:
    """The groups a ``--groups`` value names.

    Parameters
    ----------
    text : str
        Comma-separated group names, or ``"all"`` (every group of :data:`GROUPS`).

    Returns
    -------
    list of str
        ``ValueError`` naming unknown groups and the known ones otherwise.
    """
    return list(GROUPS) if text.strip() == "all" else list(check_choices("--groups", text, tuple(GROUPS)))


def run_group(name: str) -> tuple[str, float, list[str]]:
    """Run one group's calls in this process.

    Parameters
    ----------
    name : str
        A key of :data:`GROUPS`.

    Returns
    -------
    (str, float, list of str)
        The name, the wall time (s) and the qualified names of the functions of :data:`OWN_PACKAGES`
        that numba compiled meanwhile (those not in the disk cache).
    """
    from numba.core.event import install_recorder

    t0 = time.perf_counter()
    with install_recorder("numba:compile") as rec:
        GROUPS[name][0]()
    compiled = sorted({f"{ev.data['dispatcher'].py_func.__module__}.{ev.data['dispatcher'].py_func.__qualname__}"
                       for _, ev in rec.buffer if ev.is_start and _ours(ev.data["dispatcher"].py_func.__module__)})
    return name, time.perf_counter() - t0, compiled


def _ours(module: str) -> bool:
    return module.split(".")[0] in OWN_PACKAGES


def _check(names: list[str]) -> list[str]:
    """Every group once more, in this (fresh) process: the functions it still compiled."""
    missed: list[str] = []
    for name in names:
        missed += run_group(name)[2]
    return sorted(set(missed))


def warmup(names: list[str], workers: int | None = None, check: bool = True, progress: bool = True) -> dict:
    """Compile kernel groups into numba's disk cache on several processes.

    Parameters
    ----------
    names : list of str
        Keys of :data:`GROUPS`.
    workers : int, optional
        Processes (default one per core, at most one per group).
    check : bool
        Run every group once more in one fresh process afterwards.
    progress : bool
        A progress bar.

    Returns
    -------
    dict
        ``groups`` (name -> ``{"seconds", "compiled"}``), ``workers``, ``wall_s`` (s) and, with
        ``check``, ``check_missed`` (what the check pass still compiled).
    """
    from tqdm import tqdm

    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers={workers!r} must be an integer >= 1")
    n = min(len(names), workers or os.cpu_count() or 1)
    t0 = time.perf_counter()
    out: dict = {"groups": {}, "workers": n}
    # fresh interpreters (spawn): each compiles from what is on disk, not from a forked parent's memory
    with ProcessPoolExecutor(max_workers=n, mp_context=get_context("spawn")) as pool:
        futures = [pool.submit(run_group, g) for g in names]
        for fut in tqdm(as_completed(futures), total=len(futures), desc="warmup", disable=not progress,
                        file=sys.stderr):
            name, seconds, compiled = fut.result()
            out["groups"][name] = {"seconds": seconds, "compiled": compiled}
    if check:
        with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
            out["check_missed"] = pool.submit(_check, names).result()
    out["wall_s"] = time.perf_counter() - t0
    return out


def add_arguments(parser) -> None:
    """Add the options of ``twinsat warmup`` to a parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("--groups", default=",".join(DEFAULT_GROUPS),
                        help="comma-separated kernel groups, or 'all': "
                             + "; ".join(f"{k} ({v[1]})" for k, v in GROUPS.items())
                             + "".join(f"; [not loadable: {k}: {v}]" for k, v in UNAVAILABLE.items()))
    parser.add_argument("--workers", type=int, default=None,
                        help="worker processes (default: one per core, at most one per group)")
    parser.add_argument("--no-check", action="store_true",
                        help="skip the final pass that verifies that nothing is left to compile")
    parser.add_argument("--no-progress", action="store_true", help="disable the progress bar")


def run(args) -> int:
    """Run ``twinsat warmup``: compile the first-run kernels into numba's disk cache.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`).

    Returns
    -------
    int
        Exit code, 0.
    """
    names = parse_groups(args.groups)
    res = warmup(names, workers=args.workers, check=not args.no_check, progress=not args.no_progress)
    print("| group | compiled kernels | seconds |")
    print("|---|---|---|")
    for name in names:
        g = res["groups"][name]
        print(f"| {name} | {len(g['compiled'])} | {g['seconds']:.1f} |")
    print(f"\nnumba's cache is warm: {res['wall_s']:.1f} s on {res['workers']} process(es).")
    missed = res.get("check_missed")
    if missed:
        print(f"the check pass still compiled {len(missed)} function(s) (now cached): {', '.join(missed)}")
    elif missed is not None:
        print("check pass: a fresh process compiled nothing.")
    return 0
