"""Provenance of generated files: the exact command, package versions and git commit."""

from __future__ import annotations

import importlib.metadata
import platform
import shlex
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

PACKAGES = ("twinsat_gym", "numpy", "scipy", "numba", "gymnasium", "stable-baselines3", "torch", "matplotlib")


def command_line() -> str:
    """The command that is running, as a user would type it (``twinsat ...`` for the CLI)."""
    argv = list(sys.argv)
    if argv and Path(argv[0]).name in ("twinsat", "twinsat.exe"):
        argv[0] = "twinsat"
    elif argv and argv[0].endswith(".py"):
        argv = ["python", argv[0]] + argv[1:]
    return " ".join(shlex.quote(a) for a in argv)


def versions(packages=PACKAGES) -> dict:
    """Installed versions of the packages that shape the numbers (missing ones are skipped)."""
    out = {"python": platform.python_version()}
    for name in packages:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            continue
    return out


def git_commit(path=None) -> str | None:
    """Current git commit of the checkout holding this package (with ``-dirty``), or None."""
    root = Path(path) if path is not None else Path(__file__).resolve().parent.parent
    try:
        sha = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return sha + ("-dirty" if dirty else "")


def record(extra: dict | None = None) -> dict:
    """A provenance record: command, UTC time, versions, git commit, machine, and ``extra``."""
    rec = {
        "command": command_line(),
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "versions": versions(),
        "git_commit": git_commit(),
        "machine": f"{platform.machine()} {platform.system()} ({platform.processor() or 'cpu'})",
    }
    if extra:
        rec.update(extra)
    return rec


def header_lines(rec: dict) -> list:
    """Provenance as short text lines (for CSV ``#`` headers and plot footers)."""
    vers = ", ".join(f"{k} {v}" for k, v in rec["versions"].items())
    lines = [f"command: {rec['command']}", f"created: {rec['created_utc']}", f"versions: {vers}",
             f"git: {rec['git_commit']}"]
    for k, v in rec.items():
        if k not in ("command", "created_utc", "versions", "git_commit", "machine"):
            lines.append(f"{k}: {v}")
    return lines
