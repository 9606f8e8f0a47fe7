"""twinsat_gym: the tethered twin-satellite system of Kumar & Kumar, simulated, analyzed and
wrapped as the Gymnasium environment ``TwinSat-v0``.

Physics and analysis (``SystemParams``, ``simulate``, ``analyze_stability``, ``critical_value``,
``linearize``) need only numpy, scipy and numba. Importing the package also registers
``TwinSat-v0`` with Gymnasium when Gymnasium is installed, and does nothing else: no environment
variables, no file writes. The process settings of the ``twinsat`` command
(``OMP_WAIT_POLICY=PASSIVE``, the refresh of stale numba caches) are made by its entry point,
:func:`twinsat_gym.cli.configure_process`; a program using the library makes them itself if it
wants them (README, "Performance").
"""

from __future__ import annotations

from . import presets
from .params import SystemParams
from .simulate import Trajectory, simulate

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
