"""The ``twinsat`` command: composes the library, never computes physics itself.

Each subcommand lives in a module that provides ``add_arguments(parser)`` and ``run(args) -> int``;
modules are imported only when their subcommand runs, so ``twinsat --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: subcommand -> (module, one-line help)
COMMANDS = {
    "compare": ("agents.compare", "the main job: passive vs PD vs LQR vs shipped PPO on the shipped scenarios"),
    "simulate": ("twinsat_gym.commands.simulate", "simulate the nonlinear model; write a plot and a CSV"),
    "stability": ("twinsat_gym.commands.stability", "linear stability: l_e, eigenvalues, Eq. 13, critical values"),
    "train": ("agents.train", "train PPO on TwinSat-v0 from a YAML config"),
    "rl-benchmark": ("agents.rl_benchmark", "PPO and SAC from scratch over seeds vs passive and LQR (rliable table)"),
    "evaluate": ("agents.evaluate", "evaluate agents on seeded episodes with bootstrap confidence intervals"),
    "reproduce": ("scripts.reproduce", "reproduce the paper's Figs. 2-7, Table 1 and stability criteria"),
    "benchmark": ("scripts.benchmark", "measure simulator, environment and training speed"),
    "sweep": ("twinsat_gym.sweep.cli", "parameter sweeps on a local process pool or Ray, resumable"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="twinsat",
        description="Tethered twin-satellite pitch dynamics (Kumar & Kumar): simulation, stability analysis, "
        "the TwinSat-v0 environment and its agents.",
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"twinsat_gym {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_) in COMMANDS.items():
        sp = sub.add_parser(name, help=help_, description=help_)
        sp.set_defaults(_module=module)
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
    module_name, help_ = COMMANDS[name]
    mod = importlib.import_module(module_name)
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
