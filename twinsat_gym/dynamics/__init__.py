"""Compiled physics kernel and integrators (numpy + numba only; see :mod:`.kernel`)."""

from __future__ import annotations

import functools

import numpy as np

from ..params import SystemParams, equilibrium_length_symmetric
from . import integrators, kernel
from .integrators import STATUS_MESSAGES
from .kernel import jacobi, jacobian, rhs, tether_geometry

__all__ = [
    "STATUS_MESSAGES", "equilibrium", "equilibrium_state", "fastest_mode", "integrators", "jacobi",
    "jacobian", "kernel", "rhs", "rk4_substeps", "tether_geometry",
]


def equilibrium(params: SystemParams) -> np.ndarray:
    """Exact equilibrium configuration ``(alpha1, alpha2, beta, l)`` (rad, rad, rad, -).

    Raises ``ValueError`` when Newton's method fails or a tether is slack there. Memoized per
    parameter set (a new array each call).
    """
    return np.array(_equilibrium(params))


@functools.lru_cache(maxsize=4096)
def _equilibrium(params: SystemParams) -> tuple:
    p = params.as_array()
    guess = equilibrium_length_symmetric(params.C, params.k, params.a.ravel(), params.l0.ravel())
    q, ok = kernel.equilibrium(p, guess)
    if not ok:
        raise ValueError(f"params: no equilibrium with all four tethers taut was found for {params}")
    return tuple(float(v) for v in q)


def equilibrium_state(params: SystemParams) -> np.ndarray:
    """The 8-vector state at equilibrium (all rates zero)."""
    y = np.zeros(8)
    y[:4] = equilibrium(params)
    return y


def fastest_mode(params: SystemParams) -> float:
    """Largest linear frequency at equilibrium, rad per rad of orbit (|eigenvalue| of the
    analytic Jacobian); about sqrt(4 k C / l_t0) -- the tether-stretch mode."""
    y = equilibrium_state(params)
    J = np.empty((8, 8))
    kernel.jacobian(y, params.as_array(), J)
    return float(np.max(np.abs(np.linalg.eigvals(J))))


def rk4_substeps(omega_max: float, dt: float, omega_h: float = 0.5) -> int:
    """Number of RK4 substeps so that ``omega_max * h <= omega_h`` over an interval ``dt``
    (rad of theta). RK4 is stable for omega h < 2.83; 0.5 keeps its phase error per substep
    below 3e-4 rad on the fastest mode and far smaller on the pitch modes."""
    if not (np.isfinite(omega_h) and 0.0 < omega_h < 2.8):
        raise ValueError(f"omega_h={omega_h!r} is outside the allowed range (0, 2.8)")
    return max(1, int(np.ceil(omega_max * dt / omega_h)))
