"""Dependencies point one way: twinsat_gym works without agents, and names it nowhere in its code.

agents registers its subcommands, sweep task, warmup group and benchmark section through entry points
(twinsat_gym.plugins); the library must import, run ``twinsat --help`` and its own subcommands with
agents unimportable. Import statements are also checked by import-linter (pyproject.toml); this test
checks what import-linter cannot see: imports by string.
"""

from __future__ import annotations

import ast
import importlib
import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: run in a fresh interpreter: every twinsat_gym module imports, and the twinsat command works, while any
#: import of agents fails
WITHOUT_AGENTS = r"""
import contextlib, importlib, io, json, pkgutil, sys, warnings

class BlockAgents:
    def find_spec(self, name, path=None, target=None):
        if name == "agents" or name.startswith("agents."):
            raise ModuleNotFoundError(f"No module named {name!r} (blocked by the test)", name=name)
        return None

sys.meta_path.insert(0, BlockAgents())
import twinsat_gym

names = []
with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)  # the deprecated alias modules warn on import
    for mod in pkgutil.walk_packages(twinsat_gym.__path__, "twinsat_gym."):
        importlib.import_module(mod.name)
        names.append(mod.name)
assert not any(m == "agents" or m.startswith("agents.") for m in sys.modules), "agents was imported"

from twinsat_gym import cli

def run(argv):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        try:
            code = cli.main(argv)
        except SystemExit as exc:
            code = exc.code
    return code, out.getvalue()

help_code, help_text = run(["--help"])
dry_code, dry_text = run(["sweep", "--config", "tiny", "--dry-run"])
bench_code, bench_text = run(["benchmark", "--help"])
warm_code, warm_text = run(["warmup", "--help"])
print(json.dumps({"modules": names, "help": [help_code, help_text], "dry": [dry_code, dry_text],
                  "bench": [bench_code, bench_text], "warm": [warm_code, warm_text],
                  "agents_imported": any(m == "agents" or m.startswith("agents.") for m in sys.modules)}))
"""


def test_the_library_imports_and_runs_without_agents():
    out = subprocess.run([sys.executable, "-c", WITHOUT_AGENTS], capture_output=True, text=True, timeout=600,
                         cwd=ROOT)
    assert out.returncode == 0, out.stderr[-3000:]
    import json

    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert not res["agents_imported"]
    assert {"twinsat_gym.cli", "twinsat_gym.plugins", "twinsat_gym.commands.warmup", "twinsat_gym.benchmarks.speed",
            "twinsat_gym.sweep.tasks", "twinsat_gym.reproduction.grids"} <= set(res["modules"])
    code, text = res["help"]
    assert code == 0
    for name in ("simulate", "stability", "reproduce", "benchmark", "sweep", "warmup"):
        assert f"    {name}" in text, text
    # the registered subcommands are reported as not loadable, not silently dropped
    assert "registered subcommands that could not be loaded" in " ".join(text.split()) and "compare" in text
    code, text = res["dry"]
    assert code == 0 and "tasks" in text, text
    code, text = res["bench"]
    text = " ".join(text.split())  # argparse wraps the help
    assert code == 0 and "1 simulate vs SciPy" in text and "registered but not loadable: ppo-throughput" in text, text
    code, text = res["warm"]
    assert code == 0 and "--groups" in text, text


def _strings_outside_docstrings(tree: ast.AST):
    """Every string constant of ``tree`` that is not a module, class or function docstring."""
    docstrings = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = getattr(node, "body", [])
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                docstrings.add(id(body[0].value))
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings:
            yield node


def test_no_module_of_twinsat_gym_names_agents_in_code():
    """No import statement of agents and no string that names one of its modules (``"agents"``,
    ``"agents.x"``, ``"agents.x:f"``): a string import would hide the dependency from import-linter."""
    found = []
    for path in sorted((ROOT / "twinsat_gym").rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        rel = path.relative_to(ROOT)
        for node in ast.walk(tree):
            if isinstance(node, ast.Import) and any(a.name.split(".")[0] == "agents" for a in node.names):
                found.append(f"{rel}:{node.lineno}: import")
            if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").split(".")[0] == "agents":
                found.append(f"{rel}:{node.lineno}: from-import")
        for node in _strings_outside_docstrings(tree):
            if node.value.strip() == "agents" or re.search(r"\bagents[.:][A-Za-z_]", node.value):
                found.append(f"{rel}:{node.lineno}: string {node.value!r}")
    assert not found, "twinsat_gym names agents:\n" + "\n".join(found)


@pytest.mark.parametrize("old, new", [
    ("agents.robust", "agents.robust_lqr"),
    ("twinsat_gym.reproduction.sweeps", "twinsat_gym.reproduction.grids"),
    ("twinsat_gym.sweep.bench", "twinsat_gym.sweep.throughput"),
])
def test_renamed_modules_keep_a_deprecated_alias(old, new):
    sys.modules.pop(old, None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mod = importlib.import_module(old)
    assert mod is importlib.import_module(new)
    assert any(issubclass(w.category, DeprecationWarning) and new in str(w.message) for w in caught), caught
    sys.modules.pop(old, None)


def test_the_registry_reads_what_agents_registers():
    """The entry points of pyproject.toml (in the installed metadata) name loadable objects of the right kind."""
    from twinsat_gym import plugins
    from twinsat_gym.benchmarks.speed import all_sections
    from twinsat_gym.commands import warmup

    commands, unavailable = plugins.load("twinsat_gym.commands", plugins.Command)
    assert not unavailable and set(commands) == {"compare", "train", "rl-benchmark", "evaluate", "robustness"}
    assert all(importlib.util.find_spec(c.module) for c in commands.values())
    assert plugins.sweep_tasks() == {"evaluate": "agents.sweep_tasks:evaluate_task"}
    assert "agents" in warmup.GROUPS and "agents" in warmup.DEFAULT_GROUPS and not warmup.UNAVAILABLE
    assert "agents" in warmup.OWN_PACKAGES
    sections, unavailable = all_sections()
    assert not unavailable and sorted(sections) == [1, 2, 3, 4, 5, 6, 7, 8, 10]
    assert sections[5].title == "PPO training throughput" and sections[5].omp_rerun
    with pytest.raises(ValueError, match="group='twinsat_gym.nothing'"):
        plugins.registered("twinsat_gym.nothing")
