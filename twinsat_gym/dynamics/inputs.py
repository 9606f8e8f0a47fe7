"""Input functions for the generic integrator: the actuator geometry as a function of time.

The fixed-step integrator :func:`~twinsat_gym.dynamics.integrators.rk4_lanes_for` is generic over
the model and over an input function ``u(lanes, tau, nl)`` that writes the geometry (a11, a12,
a21, a22, l110, l120, l210, l220) of lanes 0..nl-1 at time ``tau`` (rad of theta into the step)
into the field ``geom`` (8, TILE) of the tile record
(:data:`~twinsat_gym.dynamics.integrators.LANES`), from its parameters in the fields ``g0``,
``gcmd``, ``rate``. The input functions here are the slew-limited actuator ramp (a constant
geometry is the ramp with ``gcmd == g0``) and, for elliptic orbits, the ramp together with the
orbit factors of each lane's true anomaly (:func:`ramp_orbit_lanes`).
"""

from __future__ import annotations

from collections import namedtuple

from ..jit import jit
from .kernel import orbit_factors

#: The ramp's parameters, geometry entry by entry: ``g0`` the geometry at the step's start, ``gcmd``
#: the commanded geometry, ``rate`` the slew limit (per rad of theta). Arrays (8,) for one system,
#: (n, 8) for rows of systems.
Ramp = namedtuple("Ramp", ["g0", "gcmd", "rate"])


@jit(inline=True)
def ramp(g0, gcmd, rate, tau):
    """One actuator's ramp: from ``g0`` toward ``gcmd`` at most at ``rate`` (per rad of theta),
    reached and then held; its value ``tau`` rad into the step."""
    d = gcmd - g0
    m = rate * tau
    d = m if d > m else (-m if d < -m else d)
    return g0 + d


@jit(nrt=False)
def ramp_lanes(lanes, tau, nl):
    """The input function of the actuator ramp: :func:`ramp` of every geometry entry of lanes
    0..nl-1 at ``tau``, from the fields ``g0``, ``gcmd``, ``rate`` (8, TILE) of the tile record
    ``lanes`` into its field ``geom`` (8, TILE)."""
    g0 = lanes.g0
    gcmd = lanes.gcmd
    rate = lanes.rate
    geom = lanes.geom
    for e in range(nl):  # lanes outside, rows inside (integrators.py, the lane operations)
        for i in range(8):
            geom[i, e] = ramp(g0[i, e], gcmd[i, e], rate[i, e], tau)


@jit(nrt=False)
def ramp_orbit_lanes(lanes, tau, nl):
    """:func:`ramp_lanes`, and the orbit factors (psi, 1/kappa, w) of
    :func:`~twinsat_gym.dynamics.kernel.orbit_factors` at the true anomaly ``nu + tau`` of each lane
    (``nu`` (1, TILE): the anomaly at the step's start; the eccentricity in row 5 of ``par``) into
    the field ``orb`` (3, TILE): the input of :data:`~twinsat_gym.dynamics.kernel.rhs_lanes_orbit`."""
    ramp_lanes(lanes, tau, nl)
    nu = lanes.nu
    par = lanes.par
    orb = lanes.orb
    for e in range(nl):
        f = orbit_factors(nu[0, e] + tau, par[5, e])
        orb[0, e] = f[0]
        orb[1, e] = f[1]
        orb[2, e] = f[2]


__all__ = ["Ramp", "ramp", "ramp_lanes", "ramp_orbit_lanes"]
