"""twinsat_gym: the tethered twin-satellite system of Kumar & Kumar, simulated, analyzed and
wrapped as the Gymnasium environment ``TwinSat-v0``.

Physics and analysis (``SystemParams``, ``simulate``, ``analyze_stability``, ``critical_value``,
``linearize``) need only numpy, scipy and numba. Importing the package also registers
``TwinSat-v0`` with Gymnasium when Gymnasium is installed.
"""

from __future__ import annotations

import os

# numba's OpenMP threads spin while idle by default; on a shared or oversubscribed machine (PPO
# with torch threads, other jobs) a parallel step then costs milliseconds instead of
# microseconds (measured: 0.3x vs 1.8x of Pendulum-v1 at N = 1024 under load). Sleeping idle
# threads cost ~30 % on an idle machine. Set OMP_WAIT_POLICY yourself to choose otherwise; this
# only takes effect when the OpenMP runtime is not yet loaded (import twinsat_gym first).
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from ._kernel_cache import refresh_stale_caches  # noqa: E402

refresh_stale_caches()  # before any kernel module is imported: numba must not load a stale cache

from . import presets  # noqa: E402
from .params import SystemParams  # noqa: E402
from .simulate import Trajectory, simulate  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "SystemParams", "Trajectory", "analyze_stability", "critical_value", "linearize", "presets", "simulate",
    "__version__",
]


def __getattr__(name):  # lazy: analysis pulls in scipy.linalg/optimize only when asked for
    if name in ("analyze_stability", "critical_value", "linearize", "StabilityReport", "stability_map"):
        from . import analysis

        return getattr(analysis, name)
    raise AttributeError(f"module 'twinsat_gym' has no attribute {name!r}")


try:  # register the environment only when gymnasium is importable (the physics does not need it)
    import gymnasium as _gym  # noqa: F401
except ImportError:  # pragma: no cover - physics-only installs
    pass
else:
    from .envs.registration import register_envs as _register_envs

    _register_envs()
