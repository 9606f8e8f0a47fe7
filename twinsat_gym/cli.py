"""The ``twinsat`` command: composes the library, never computes physics itself. The top layer.

Each subcommand lives in a module that provides ``add_arguments(parser)`` and ``run(args) -> int``.
Every module is imported by a plain ``import`` statement inside a loader function below (so
import-linter sees what the front end depends on), and only when its subcommand runs (so
``twinsat --help`` stays fast).

:func:`main` also owns the process settings that a library must not make at import time
(:func:`configure_process`): ``OMP_WAIT_POLICY`` and the refresh of stale numba caches.
"""

from __future__ import annotations

import argparse
import os
import sys


def _compare():
    from agents import compare

    return compare


def _simulate():
    from .commands import simulate

    return simulate


def _stability():
    from .commands import stability

    return stability


def _train():
    from agents import train

    return train


def _rl_benchmark():
    from agents import rl_benchmark

    return rl_benchmark


def _evaluate():
    from agents import evaluate

    return evaluate


def _robustness():
    from agents import robustness

    return robustness


def _reproduce():
    from .reproduction import reproduce

    return reproduce


def _benchmark():
    from .benchmarks import speed

    return speed


def _sweep():
    from .commands import sweep

    return sweep


def _warmup():
    from .commands import warmup

    return warmup


#: subcommand -> (loader of its module, one-line help)
COMMANDS = {
    "compare": (_compare, "the main job: passive vs PD vs LQR vs shipped PPO on the shipped scenarios"),
    "simulate": (_simulate, "simulate the nonlinear model; write a plot and a CSV"),
    "stability": (_stability, "linear stability: l_e, eigenvalues, Eq. 13, critical values"),
    "train": (_train, "train PPO on TwinSat-v0 from a YAML config"),
    "rl-benchmark": (_rl_benchmark, "PPO and SAC from scratch over seeds vs passive and LQR (rliable table)"),
    "evaluate": (_evaluate, "evaluate agents on seeded episodes with bootstrap confidence intervals"),
    "robustness": (_robustness, "every agent under noise, delay, bias, disturbances and model mismatch (seeded, CIs)"),
    "reproduce": (_reproduce, "reproduce the paper's Figs. 2-7, Table 1 and stability criteria"),
    "benchmark": (_benchmark, "measure simulator, environment and training speed"),
    "sweep": (_sweep, "parameter sweeps on a local process pool or Ray, resumable"),
    "warmup": (_warmup, "compile the kernels a new installation runs first into numba's cache, on every core"),
}


def configure_process() -> None:
    """Process-wide settings of the ``twinsat`` command (and of ``scripts/``), made before any
    kernel runs. A library user who wants them makes them in their own program (README, docs/performance.md):

    - ``OMP_WAIT_POLICY=PASSIVE`` unless already set: numba's OpenMP threads spin while idle by
      default; on a shared or oversubscribed machine (PPO with torch threads, other jobs) a parallel
      step then costs milliseconds instead of microseconds, while sleeping idle threads cost a little
      on an idle machine (docs/performance.md, "Design measurements"). It only takes
      effect before the OpenMP runtime is loaded (the first parallel kernel call); worker processes
      started from here inherit it.
    - :func:`twinsat_gym._kernel_cache.refresh_stale_caches`: numba keys each cached kernel on its
      own source file only, while the kernels inline functions of other modules (numba issue 6845);
      after an edit of one kernel source, every kernel source is re-stamped so that numba recompiles
      them all once. A no-op when nothing changed or the installation is read-only.
    """
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    from ._kernel_cache import refresh_stale_caches

    refresh_stale_caches()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="twinsat",
        description="Tethered twin-satellite pitch dynamics (Kumar & Kumar): simulation, stability analysis, "
        "the TwinSat-v0 environment and its agents.",
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"twinsat_gym {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (_loader, help_) in COMMANDS.items():
        sub.add_parser(name, help=help_, description=help_)
    return parser


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    # parse only the command name first, then let its module define the rest of its arguments
    if not argv:
        parser.print_help()
        return 0
    if argv[0] not in COMMANDS:
        parser.parse_args(argv)  # --help / --version exit here; anything else is an error
        parser.error(f"unknown command {argv[0]!r}; choose from {', '.join(COMMANDS)}")
    name = argv[0]
    loader, help_ = COMMANDS[name]
    configure_process()
    mod = loader()
    sp = argparse.ArgumentParser(prog=f"twinsat {name}", description=getattr(mod, "DESCRIPTION", help_),
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    mod.add_arguments(sp)
    args = sp.parse_args(argv[1:])
    try:
        return int(mod.run(args) or 0)
    except ValueError as exc:  # bad input: one clear line, no traceback
        print(f"twinsat {name}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
