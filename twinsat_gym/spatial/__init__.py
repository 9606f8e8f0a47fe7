"""The spatial (three-axis) model, beyond the paper: each satellite's pitch, roll and yaw relative to
the orbital frame, the line S1-S2's in-plane and out-of-plane angles and its length
(``docs/equations.md``, "Beyond the paper: three axes"; ``docs/three-axis.md``).

The model layer: imports neither gymnasium nor torch. Circular and elliptic orbits (on an elliptic
orbit the independent variable is the true anomaly, as in the planar model). Three-axis stability
margins, maps and critical offsets: :mod:`.stability`; Floquet stability on elliptic orbits:
:mod:`.periodic`.
"""

from __future__ import annotations

from .linear import SpatialModes, critical_radial_offset, linear_modes, radial_attachments
from .model import COORDINATES, equilibrium
from .params import SpatialParams, as_spatial, default_roll_ratio, planar_attachments
from .periodic import SpatialFloquet, critical_eccentricity, floquet
from .simulate import SpatialTrajectory, equilibrium_state, simulate
from .stability import (
           StabilityMap,
           StabilityPoint,
           critical_cross_track_offset,
           cross_track_attachments,
           stability_map,
           stability_margin,
)

__all__ = ["COORDINATES", "SpatialFloquet", "SpatialModes", "SpatialParams", "SpatialTrajectory", "StabilityMap",
           "StabilityPoint", "as_spatial", "critical_cross_track_offset", "critical_eccentricity",
           "critical_radial_offset", "cross_track_attachments", "default_roll_ratio", "equilibrium",
           "equilibrium_state", "floquet", "linear_modes", "planar_attachments", "radial_attachments", "simulate",
           "stability_map", "stability_margin"]
