"""Named scenarios for ``TwinSat-v0``: a parameter set, optional environment-argument defaults and,
for the ``-dr`` variants, parameter ranges sampled at every reset (domain randomization).

The definitions below are the source of truth; ``configs/env/<name>.yaml`` hold the same data
(:func:`scenario_to_dict` writes them, :func:`load_scenario` reads and validates one, and the
test suite checks that the files and this module agree). ``get_scenario`` also accepts a path to
a YAML file of that layout::

    name: short-tether
    description: ...
    params: {C: 10000.0, f: 1.0, g: 1.0, Ir1: 1.0, Ir2: 1.0, a_hat: 0.1, lt0: 1.8}
    env_kwargs: {}
    randomize: {lt0: {low: 1.6, high: 2.0, dist: uniform}}

Passive stability of each scenario (exact eigenvalues at the true equilibrium, from
:func:`twinsat_gym.analysis.analyze_stability`; growth rate = max Re(eig), per rad of theta) is
tabulated in ``docs/environment.md``. Critical values (class 1, C = 1e4, a_hat = 0.1, lt0 = 5
unless varied): C_crit = 894.4, a_hat_crit = 0.02988, lt0_crit = 2.034 (class 2: 1.357).

Parameter ranges of the ``-dr`` variants are sampled in sorted field order, each with one draw
from the environment's ``np_random``: ``uniform`` -> U(low, high), ``log`` -> exp(U(ln low, ln high)).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from ..params import SystemParams
from ..presets import TABLE1

#: parameter fields a scenario may randomize
RANDOMIZABLE = ("C", "f", "g", "Ir1", "Ir2", "a_hat", "lt0")
DISTRIBUTIONS = ("uniform", "log")
#: environment keyword arguments a scenario may set (defaults for arguments left at their default)
SCENARIO_ENV_KWARGS = ("steps_per_orbit", "max_orbits", "rate_range", "length_range", "offset_range", "slew_orbits",
                       "angle_limit_deg", "max_strain", "min_separation")


@dataclass(frozen=True)
class Scenario:
    """A named environment configuration.

    Attributes
    ----------
    name : scenario name (``get_scenario(name)``).
    params : the nominal :class:`~twinsat_gym.SystemParams` (the centre of any randomization).
    description : one line on what it is and why.
    env_kwargs : defaults for :class:`~twinsat_gym.envs.twinsat_env.TwinSatEnv` arguments (used only
        for arguments the caller leaves at their signature default).
    randomize : ``{field: (low, high, dist)}`` sampled at every reset, ``dist`` in ``uniform``/``log``.
    """

    name: str
    params: SystemParams
    description: str
    env_kwargs: dict = field(default_factory=dict)
    randomize: dict = field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.params, SystemParams):
            object.__setattr__(self, "params", SystemParams.from_dict(self.params))
        for k in self.env_kwargs:
            if k not in SCENARIO_ENV_KWARGS:
                raise ValueError(f"scenario {self.name!r}: env_kwargs key {k!r} is not one of {SCENARIO_ENV_KWARGS}")
        clean = {}
        for k, spec in self.randomize.items():
            if k not in RANDOMIZABLE:
                raise ValueError(f"scenario {self.name!r}: randomize key {k!r} is not one of {RANDOMIZABLE}")
            if isinstance(spec, dict):
                spec = (spec.get("low"), spec.get("high"), spec.get("dist", "uniform"))
            try:
                lo, hi, dist = spec
                lo, hi = float(lo), float(hi)
            except (TypeError, ValueError):
                raise ValueError(f"scenario {self.name!r}: randomize[{k!r}]={spec!r} must be (low, high, dist)") \
                    from None
            if dist not in DISTRIBUTIONS:
                raise ValueError(f"scenario {self.name!r}: randomize[{k!r}] dist={dist!r} is not one of "
                                 f"{DISTRIBUTIONS}")
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ValueError(f"scenario {self.name!r}: randomize[{k!r}] needs finite low <= high, got {lo}, {hi}")
            if dist == "log" and lo <= 0.0:
                raise ValueError(f"scenario {self.name!r}: randomize[{k!r}] log range needs low > 0, got {lo}")
            clean[k] = (lo, hi, dist)
        object.__setattr__(self, "randomize", dict(sorted(clean.items())))
        if self.randomize:  # the corners must be valid parameter sets
            for corner in (0, 1):
                self.params.replace(**{k: v[corner] for k, v in self.randomize.items()})

    @property
    def randomized(self) -> bool:
        return bool(self.randomize)

    def sample_params(self, rng: np.random.Generator) -> SystemParams:
        """Parameters for one episode: the nominal ones when not randomized (no draw), otherwise one
        draw per randomized field in sorted field order from ``rng``."""
        if not self.randomize:
            return self.params
        vals = {}
        for k, (lo, hi, dist) in self.randomize.items():
            if dist == "log":
                vals[k] = float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
            else:
                vals[k] = float(rng.uniform(lo, hi))
        return self.params.replace(**vals)


def _c1(**kw) -> SystemParams:
    return SystemParams(C=1e4, f=1.0, g=1.0, Ir1=1.0, Ir2=1.0, a_hat=0.1, lt0=5.0).replace(**kw)


_SHUTTLE = TABLE1["shuttle"].params(C=1e4, a_hat=0.1, lt0=5.0)
_C_LOG = (5e3, 2e4, "log")

_BASE = [
    Scenario("nominal", _c1(), "the paper's nominal class-1 system (Fig. 2): C = 1e4, Ir = 1, lt0 = 5, a_hat = 0.1; "
             "passively stable"),
    Scenario("short-tether", _c1(lt0=1.8), "class 1 with lt0 = 1.8 below its critical 2.034: passively unstable"),
    Scenario("soft-tether", _c1(C=600.0), "class 1 with C = 600 below its critical 894: passively unstable"),
    Scenario("small-offset", _c1(a_hat=0.02), "class 1 with a_hat = 0.02 below its critical 0.0299: passively "
             "unstable; with offset actuation (range 0.05) the commanded offset may cross zero"),
    Scenario("class2", _c1(f=2.0, g=5.0), "the paper's class-2 system f = 2, g = 5 (Figs. 2, 4): passively stable"),
    Scenario("shuttle", _SHUTTLE, "Table 1's shuttle-satellite pair (f = 2, g = 5, Ir1 = 0.288, Ir2 = 0.405) at "
             "C = 1e4, a_hat = 0.1, lt0 = 5: passively stable"),
]

_DR = {
    "nominal": dict(C=_C_LOG, a_hat=(0.07, 0.13, "uniform"), lt0=(4.0, 6.0, "uniform"), Ir1=(0.8, 1.0, "uniform"),
                    Ir2=(0.8, 1.0, "uniform")),
    "short-tether": dict(C=_C_LOG, a_hat=(0.08, 0.12, "uniform"), lt0=(1.6, 1.95, "uniform")),
    "soft-tether": dict(C=(400.0, 800.0, "log"), a_hat=(0.08, 0.12, "uniform"), lt0=(4.5, 5.5, "uniform")),
    "small-offset": dict(C=_C_LOG, a_hat=(0.01, 0.025, "uniform"), lt0=(4.0, 6.0, "uniform")),
    "class2": dict(C=_C_LOG, f=(1.5, 2.5, "uniform"), g=(4.0, 6.0, "uniform"), a_hat=(0.07, 0.13, "uniform"),
                   lt0=(4.0, 6.0, "uniform")),
    "shuttle": dict(C=_C_LOG, a_hat=(0.07, 0.13, "uniform"), lt0=(4.0, 6.0, "uniform"),
                    Ir1=(0.23, 0.35, "uniform"), Ir2=(0.32, 0.49, "uniform")),
}


def _build() -> dict:
    out = {}
    for s in _BASE:
        out[s.name] = s
        rng = _DR[s.name]
        desc = "domain-randomized " + s.name + ": " + ", ".join(
            f"{k} ~ {'logU' if d == 'log' else 'U'}({lo:g}, {hi:g})" for k, (lo, hi, d) in sorted(rng.items()))
        out[s.name + "-dr"] = Scenario(s.name + "-dr", s.params, desc, dict(s.env_kwargs), rng)
    return out


#: name -> :class:`Scenario`
SCENARIOS: dict[str, Scenario] = _build()


def get_scenario(name) -> Scenario:
    """A scenario by name (see :data:`SCENARIOS`), a :class:`Scenario` itself, or the path of a
    scenario YAML file. Unknown names raise ``ValueError`` listing the allowed ones."""
    if isinstance(name, Scenario):
        return name
    if isinstance(name, str) and name in SCENARIOS:
        return SCENARIOS[name]
    if isinstance(name, (str, os.PathLike)) and str(name).endswith((".yaml", ".yml")) and os.path.isfile(name):
        return load_scenario(name)
    raise ValueError(f"scenario={name!r} is not one of {sorted(SCENARIOS)} (or a path to a scenario YAML file)")


def scenario_to_dict(s: Scenario) -> dict:
    """Plain dict of a scenario (the YAML layout)."""
    params = {k: v for k, v in s.params.to_dict().items() if v is not None}
    return dict(name=s.name, description=s.description, params=params, env_kwargs=dict(s.env_kwargs),
                randomize={k: dict(low=lo, high=hi, dist=d) for k, (lo, hi, d) in s.randomize.items()})


def scenario_from_dict(d: dict) -> Scenario:
    """Validated :class:`Scenario` from the YAML layout (unknown keys raise ``ValueError``)."""
    if not isinstance(d, dict):
        raise ValueError(f"scenario must be a mapping, got {type(d).__name__}")
    allowed = {"name", "description", "params", "env_kwargs", "randomize"}
    unknown = sorted(set(d) - allowed)
    if unknown:
        raise ValueError(f"scenario: unknown key(s) {unknown}; allowed keys are {sorted(allowed)}")
    if "name" not in d or "params" not in d:
        raise ValueError("scenario: keys 'name' and 'params' are required")
    return Scenario(name=str(d["name"]), params=SystemParams.from_dict(dict(d["params"])),
                    description=str(d.get("description", "")), env_kwargs=dict(d.get("env_kwargs") or {}),
                    randomize=dict(d.get("randomize") or {}))


def load_scenario(path) -> Scenario:
    """Read a scenario YAML file with ``yaml.safe_load`` and validate it."""
    import yaml

    with open(path) as fh:
        return scenario_from_dict(yaml.safe_load(fh))


def write_scenario_yamls(directory) -> list:
    """Write every scenario as ``<directory>/<name>.yaml``; returns the paths."""
    import yaml

    os.makedirs(directory, exist_ok=True)
    paths = []
    for name, s in SCENARIOS.items():
        path = os.path.join(directory, f"{name}.yaml")
        with open(path, "w") as fh:
            fh.write(f"# TwinSat-v0 scenario {name!r}; generated by twinsat_gym.envs.scenarios.write_scenario_yamls\n")
            yaml.safe_dump(scenario_to_dict(s), fh, sort_keys=False, width=120)
        paths.append(path)
    return paths


__all__ = ["SCENARIOS", "Scenario", "get_scenario", "load_scenario", "scenario_from_dict", "scenario_to_dict",
           "write_scenario_yamls"]
