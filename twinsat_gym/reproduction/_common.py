"""Shared plumbing of the paper reproduction: configs, provenance, figure saving.

Every figure module ``twinsat_gym/reproduction/figN.py`` reads ``configs/paper/figN.yaml`` through
:func:`load_config` (``yaml.safe_load`` + validation; bad entries raise ``ValueError`` naming the
file, the key, its value and what is allowed), and saves its figure with :func:`save_figure`,
which stamps the exact command, config file (with its SHA-256) and versions on the figure, in the
PNG metadata and in a JSON sidecar next to it. Provenance records come from
:mod:`twinsat_gym.provenance`; the configs are found by :mod:`twinsat_gym.resources`.
"""

from __future__ import annotations

import hashlib
import math
import os
import platform
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from twinsat_gym import configfile, resources
from twinsat_gym import provenance as _prov
from twinsat_gym.configfile import Key, Schema
from twinsat_gym.params import SystemParams

#: default directory of the per-figure configs (``configs/paper``, shipped as package data)
CONFIG_DIR = resources.config_dir("paper")

RUN_KEYS = {"orbits", "samples_per_orbit", "rtol", "atol", "angle_limit_deg"}
#: keys every figure config may hold (the figure's own keys are given by its module)
COMMON_KEYS = {"figure": Key(str, doc="the figure's name, equal to the file name"),
               "title": Key(str, doc="figure title"), "caption": Key(str, doc="figure caption"),
               "quick": Key(dict, nullable=True, doc="overrides of --quick runs (one level deep)"),
               "notes": Key(None, doc="free text")}


def paper_schema(required=(), optional=()) -> Schema:
    """The schema of a figure config (``configs/paper/<name>.yaml``): :data:`COMMON_KEYS` plus the
    figure's ``required`` and ``optional`` keys (their contents are checked by the figure module)."""
    keys = {**{k: Key(None) for k in optional}, **{k: Key(None, required=True) for k in required}, **COMMON_KEYS}
    return Schema("paper figure", keys)
GREEK = {"alpha1": r"$\alpha_1$", "alpha2": r"$\alpha_2$", "beta": r"$\beta$"}


# --------------------------------------------------------------------------- run context
@dataclass
class Context:
    """Where a reproduction run came from: recorded on every figure, table and the report.

    ``command`` is the exact command line; ``config_dir`` the directory the YAML configs were
    read from; ``progress`` enables tqdm bars on the long loops.
    """

    command: str = ""
    config_dir: Path = CONFIG_DIR
    progress: bool = False
    started: float = field(default_factory=time.time)

    def __post_init__(self):
        self.config_dir = Path(self.config_dir)
        if not self.command:
            self.command = " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv else "python"


def default_context(context: Context | None, module: str, out_dir, quick: bool) -> Context:
    """``context`` or, when a figure function is called directly, one naming that call."""
    if context is not None:
        return context
    return Context(command=f"python -c \"import twinsat_gym.reproduction.{module} as m; "
                           f"m.run({str(out_dir)!r}, quick={quick})\"")


def versions() -> dict:
    """Versions of Python and of the packages the reproduction depends on."""
    return _prov.versions(("twinsat_gym", "numpy", "scipy", "numba", "matplotlib", "pyyaml"))


def provenance(context: Context) -> dict:
    """The :func:`twinsat_gym.provenance.record` of a run (command from ``context``), plus
    platform, CPU count and the run's start time ``utc`` (JSON-serializable)."""
    return _prov.record({"platform": platform.platform(), "cpu_count": os.cpu_count(),
                         "utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(context.started))},
                        command=context.command)


def config_label(path) -> str:
    """A config file as ``configs/<kind>/<name>`` when it is a shipped one, else its path."""
    try:
        return str(Path("configs") / Path(path).resolve().relative_to(resources.config_dir().resolve()))
    except ValueError:
        return str(path)


# --------------------------------------------------------------------------- configs
def config_path(name: str, context: Context) -> Path:
    return context.config_dir / f"{name}.yaml"


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def load_config(name: str, quick: bool, context: Context, required=(), optional=()) -> dict:
    """Read ``<config_dir>/<name>.yaml`` with the one config loader (:func:`paper_schema`); merge its
    ``quick:`` section over it when ``quick`` (one level deep: ``quick: {run: {orbits: 3}}``
    replaces just ``run.orbits``). Returns the merged dict plus ``_path`` and ``_sha256``.
    """
    path = config_path(name, context)
    if not path.is_file():
        raise ValueError(f"config: {path} does not exist (expected one YAML file per figure in {context.config_dir})")
    cfg = configfile.load(path, paper_schema(required, optional))
    if cfg.get("figure", name) != name:
        raise ValueError(f"config {path}: figure={cfg.get('figure')!r} does not match the file name {name!r}")
    quick_cfg = cfg.pop("quick", None) or {}
    if quick:
        for key, val in quick_cfg.items():
            if key not in cfg:
                raise ValueError(f"config {path}: quick.{key} overrides a key that is not in the config; "
                                 f"allowed keys are {sorted(cfg)}")
            if isinstance(val, dict) and isinstance(cfg[key], dict):
                merged = dict(cfg[key])
                for k2, v2 in val.items():
                    if isinstance(v2, dict) and isinstance(merged.get(k2), dict):
                        merged[k2] = {**merged[k2], **v2}
                    else:
                        merged[k2] = v2
                cfg[key] = merged
            else:
                cfg[key] = val
    cfg["_path"] = str(path)
    cfg["_sha256"] = file_sha256(path)
    cfg["_quick"] = bool(quick)
    cfg.setdefault("title", name)
    cfg.setdefault("caption", "")
    return cfg


def where(cfg: dict, key: str) -> str:
    return f"config {cfg.get('_path', '?')}: {key}"


def number(cfg_value, what: str, lo=None, hi=None, integer=False) -> float:
    """A finite number in (lo, hi] ... or ValueError naming ``what``, the value and the range."""
    if isinstance(cfg_value, bool):
        raise ValueError(f"{what}={cfg_value!r} must be a number")
    try:
        x = float(cfg_value)
    except (TypeError, ValueError):
        raise ValueError(f"{what}={cfg_value!r} must be a number") from None
    rng = f"({'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]"
    if not math.isfinite(x) or (lo is not None and x <= lo) or (hi is not None and x > hi):
        raise ValueError(f"{what}={cfg_value!r} is outside the allowed range {rng}")
    if integer:
        if x != int(x):
            raise ValueError(f"{what}={cfg_value!r} must be an integer in {rng}")
        return int(x)
    return x


def system(cfg: dict, key: str, value, base: dict | None = None) -> SystemParams:
    """A :class:`SystemParams` from a mapping of its fields (merged over ``base``), validated."""
    if not isinstance(value, dict):
        raise ValueError(f"{where(cfg, key)} must be a mapping of SystemParams fields, got {value!r}")
    merged = {**(base or {}), **value}
    try:
        return SystemParams.from_dict(merged)
    except ValueError as err:
        raise ValueError(f"{where(cfg, key)}: {err}") from None


def run_settings(cfg: dict, key: str = "run") -> dict:
    """Validated simulate() settings of ``cfg[key]``: orbits, samples_per_orbit, rtol, atol,
    angle_limit_deg (None = no tumbling stop)."""
    r = cfg.get(key)
    if not isinstance(r, dict):
        raise ValueError(f"{where(cfg, key)} must be a mapping with keys {sorted(RUN_KEYS)}, got {r!r}")
    unknown = sorted(set(r) - RUN_KEYS)
    if unknown:
        raise ValueError(f"{where(cfg, key)}: unknown key(s) {unknown}; allowed are {sorted(RUN_KEYS)}")
    out = {
        "orbits": number(r.get("orbits", 5), f"{where(cfg, key)}.orbits", lo=0.0, hi=1e4),
        "samples_per_orbit": number(r.get("samples_per_orbit", 200), f"{where(cfg, key)}.samples_per_orbit",
                                    lo=0, hi=1e5, integer=True),
        "rtol": number(r.get("rtol", 1e-10), f"{where(cfg, key)}.rtol", lo=0.0, hi=1e-2),
        "atol": number(r.get("atol", 1e-12), f"{where(cfg, key)}.atol", lo=0.0, hi=1e-2),
        "angle_limit_deg": None,
    }
    if r.get("angle_limit_deg") is not None:
        out["angle_limit_deg"] = number(r["angle_limit_deg"], f"{where(cfg, key)}.angle_limit_deg", lo=0.0, hi=180.0)
    return out


def rates(cfg: dict, key: str, value) -> tuple:
    """Initial rates (alpha1', alpha2', beta', l'), per rad of orbit."""
    if not isinstance(value, (list, tuple)) or len(value) != 4:
        raise ValueError(f"{where(cfg, key)}={value!r} must be 4 numbers (alpha1', alpha2', beta', l')")
    return tuple(number(v, f"{where(cfg, key)}[{i}]", lo=-1.0, hi=1.0) for i, v in enumerate(value))


def grid(cfg: dict, key: str, value) -> np.ndarray:
    """A 1-D grid from ``{start, stop, num, spacing: linear|log}`` (both ends included)."""
    if not isinstance(value, dict) or not {"start", "stop", "num"} <= set(value):
        raise ValueError(f"{where(cfg, key)}={value!r} must be a mapping with start, stop, num "
                         "(and optional spacing: linear|log)")
    unknown = sorted(set(value) - {"start", "stop", "num", "spacing"})
    if unknown:
        raise ValueError(f"{where(cfg, key)}: unknown key(s) {unknown}")
    start = number(value["start"], f"{where(cfg, key)}.start")
    stop = number(value["stop"], f"{where(cfg, key)}.stop")
    num = number(value["num"], f"{where(cfg, key)}.num", lo=1, hi=1e5, integer=True)
    spacing = value.get("spacing", "linear")
    if spacing not in ("linear", "log"):
        raise ValueError(f"{where(cfg, key)}.spacing={spacing!r} must be 'linear' or 'log'")
    if not start < stop:
        raise ValueError(f"{where(cfg, key)}: start={start!r} must be below stop={stop!r}")
    if spacing == "log":
        if start <= 0.0:
            raise ValueError(f"{where(cfg, key)}.start={start!r} must be > 0 for log spacing")
        return np.geomspace(start, stop, num)
    return np.linspace(start, stop, num)


# --------------------------------------------------------------------------- output
def ensure_dir(out_dir) -> Path:
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"out_dir={str(out)!r} exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    return out


def stamp(cfg: dict, context: Context) -> str:
    """One line for a figure's foot: command, config file and hash, package version and commit."""
    g = _prov.git_commit()
    commit = (g or "no-git")[:10] + ("+dirty" if g and g.endswith("-dirty") else "")
    rel = config_label(cfg["_path"]) if cfg.get("_path") else "?"
    q = ", quick" if cfg.get("_quick") else ""
    return (f"{context.command}  |  {rel} (sha256 {cfg.get('_sha256', '?')[:12]}{q})"
            f"  |  twinsat_gym {versions().get('twinsat_gym', '?')} @ {commit}")


def save_figure(fig, path: Path, cfg: dict, context: Context, extra: dict | None = None) -> list:
    """Save ``fig`` as PNG with the provenance stamp drawn at its foot and stored in its metadata,
    plus ``<name>.json`` holding the full configuration and provenance. Returns both paths."""
    path = Path(path)
    line = stamp(cfg, context)
    fig.text(0.005, 0.003, line, fontsize=5.5, color="0.45", ha="left", va="bottom")
    meta = {"Title": cfg.get("title", path.stem), "Description": cfg.get("caption", ""), "Software": line}
    fig.savefig(path, dpi=130, metadata=meta)
    import matplotlib.pyplot as plt

    plt.close(fig)
    side = path.with_suffix(".json")
    write_json(side, {"file": path.name, "provenance": provenance(context),
                      "config": {k: v for k, v in cfg.items() if not k.startswith("_")},
                      "config_file": cfg.get("_path"), "config_sha256": cfg.get("_sha256"),
                      "quick": cfg.get("_quick"), **(extra or {})})
    return [path, side]


def write_json(path: Path, obj) -> Path:
    return _prov.write_json(path, obj)


def write_csv(path: Path, columns: dict, cfg: dict, context: Context) -> tuple:
    """Write equal-length columns (name -> sequence) as a plain CSV (floats ``.10g``) and its
    ``<name>.provenance.json`` (the run's provenance, the config file and its hash). Returns both paths."""
    rec = provenance(context)
    rec.update(config_file=cfg.get("_path"), config_sha256=cfg.get("_sha256"), quick=cfg.get("_quick"))
    return _prov.write_columns(path, columns, rec, float_format=".10g")


def tex(label: str) -> str:
    """Caption text with the paper's symbols as matplotlib mathtext (alpha1' -> $\\alpha_1'$, ...)."""
    out = str(label)
    for plain, math_ in (("alpha1'", r"$\alpha_1'$"), ("alpha2'", r"$\alpha_2'$"), ("beta'", r"$\beta'$"),
                         ("l_t0", r"$l_{t0}$"), ("a_hat", r"$\hat a$"), ("Ir", r"$I_r$")):
        out = out.replace(plain, math_)
    return out


def params_title(p: SystemParams, keys=("C", "Ir1", "Ir2", "lt0", "a_hat", "f", "g")) -> str:
    """Caption-style parameter list, e.g. ``C=1e4, Ir=1, l_t0=5, a_hat=0.1``."""
    names = {"C": "C", "Ir1": r"$I_{r1}$", "Ir2": r"$I_{r2}$", "lt0": r"$l_{t0}$", "a_hat": r"$\hat a$", "f": "f",
             "g": "g", "Ir": r"$I_r$"}
    d = p.to_dict()
    if "Ir1" in keys and "Ir2" in keys and p.Ir1 == p.Ir2:
        keys = [k for k in keys if k not in ("Ir2",)]
        keys = ["Ir" if k == "Ir1" else k for k in keys]
        d["Ir"] = p.Ir1
    return ", ".join(f"{names[k]}={_fmt(d[k])}" for k in keys)


def _fmt(v: float) -> str:
    v = float(v)
    if v != 0.0 and (abs(v) >= 1e4 or abs(v) < 1e-3):
        m, e = f"{v:.3g}".split("e") if "e" in f"{v:.3g}" else (f"{v:.3g}", "0")
        return f"{m}e{int(e)}"
    return f"{v:g}"
