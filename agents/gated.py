"""Gated tilt control of the whole-system pitch for stiff (real) tethers (``agents.make("gated", env)``).

At real stiffness (C of order 1e8) every kick makes the tethers go slack and snap taut: each
satellite's pitch relative to the tether line, phi_i = alpha_i - beta, rattles in the V-shaped
potential of its tether pair (one tether of the pair carries the tension), and the only slow
motion is the whole system pitching as one body. This agent controls that slow motion, in the
stiff (rigid) limit:

    theta_c = (alpha1 + alpha2 / g + I_d beta) / I_t,   I_d = l^2 / k,   I_t = 1 + 1/g + I_d
    I_t theta_c'' = kappa theta_c + b phi                (phi: a common tilt of both satellites)
    kappa = 3 (S - I_d),   b = 3 (S - (S - I_d)(1 + 1/g) / I_t),   S = Ir1 + Ir2 / g

(the gravity-gradient torques on the satellites and the dumbbell; the tether forces are internal).
The wanted tilt is a PD law, phi* = -(kp theta_c + kd theta_c'), with kp, kd placing the rigid
model's poles at ``omega`` (rad per rad of orbit) with damping ratio ``zeta`` (kp >= 0: a system
stiffer than that keeps its own stiffness and is only damped). A tilt phi of
satellite i is made by a differential length change of its pair: l_i1 shorter and l_i2 longer by
s t_i each (the length actions a_i1 = -t_i, a_i2 = +t_i, s the length per unit action), with
t_i = a_i l sin(phi) / (l_i0 s).

The gate. Moving the vertex of a V-shaped potential away from the satellite it holds adds that
satellite's rattle energy (about a_i times the pair's tension times the move), and a sampled
command moves it in jumps: an ungated PD heats the rattle until the satellites tumble. So each
satellite's tilt command moves toward phi* only when the satellite itself is on that side of the
current vertex, by at most ``reach`` times its distance from it (so the potential energy at the
sample does not grow) or ``creep`` (a satellite pressed against the wall follows it); otherwise
it is held. A move that pays out a tether that is taut at the sample (and reels in its slack
partner) takes tension off and so drains energy: it may go faster, at ``release``. The vertex is
read back from the observed actuator positions and the strains from the observed state and
lengths, so the law is memoryless and works on batches.

What it needs: action mode ``"length"`` on a circular orbit, slew-limited actuators no faster than
``max_tilt_rate``, a whole-system pitch that is
passively unstable (kappa > 0, l_t0 below critical; ``allow_stable=True`` overrides), and a length
box large enough for the tilt to hold it (``ValueError`` otherwise, naming ``length_range``).
"""

from __future__ import annotations

import math

import numpy as np

from .base import ControlSpec, ModelBasedPolicy


def rigid_pitch_model(params, l: float):
    """The stiff-limit model of the whole-system pitch, I_t theta_c'' = kappa theta_c + b phi.

    Parameters
    ----------
    params : SystemParams
        The system (k, g, Ir1, Ir2).
    l : float
        Separation, L_ref.

    Returns
    -------
    I_t : float
        Pitch inertia of the whole system, units of Ix1.
    kappa : float
        Gravity-gradient stiffness (positive: unstable), per rad of pitch, units of Ix1 Omega^2.
    b : float
        Torque per rad of common tilt of both satellites relative to the tether line, same units.
    """
    g, k = float(params.g), float(params.k)
    i_d = l * l / k
    i_t = 1.0 + 1.0 / g + i_d
    s = float(params.Ir1) + float(params.Ir2) / g
    kappa = 3.0 * (s - i_d)
    b = 3.0 * (s - (s - i_d) * (1.0 + 1.0 / g) / i_t)
    return i_t, kappa, b


def tilt_actuation(spec, l: float, agent: str):
    """How the length actions tilt each satellite against the tether line (a consistent differential).

    A tilt phi of satellite i is made by l_i1 shorter and l_i2 longer by s t_i each (actions
    a_i1 = -t_i, a_i2 = +t_i, s the length per unit action), with t_i = a_i l sin(phi) / (l_i0 s).

    Parameters
    ----------
    spec : ControlSpec
        The env's control loop; action mode ``"length"`` on a circular orbit, positive offsets
        (``ValueError`` otherwise, naming the agent).
    l : float
        Separation, L_ref.
    agent : str
        The agent's name, for the messages.

    Returns
    -------
    tilt_unit : numpy.ndarray, shape (2,)
        Action units t_i per unit sin(phi), per satellite.
    box_tilt : float
        The largest tilt of both satellites that the length box allows, rad.
    """
    if spec.action_mode != "length":
        raise ValueError(f"{agent}: action_mode={spec.action_mode!r} is not supported (the tilt is made by the "
                         "tether lengths: use action_mode='length')")
    if spec.params.eccentricity != 0.0:
        raise ValueError(f"{agent}: eccentricity={spec.params.eccentricity!r}: the rigid pitch model is that of a "
                         "circular orbit (eccentricity 0)")
    a = np.asarray(spec.params.a, dtype=float).reshape(2, 2).mean(axis=1)
    l0 = np.asarray(spec.params.l0, dtype=float).reshape(2, 2).mean(axis=1)
    s = spec.action_scale.reshape(2, 2).mean(axis=1)
    if np.any(a <= 0.0):
        raise ValueError(f"{agent}: tether offsets a_hat={a.tolist()!r} must be positive (a tilt needs a lever arm)")
    unit = a * l / (l0 * s)
    return unit, float(np.arcsin(np.minimum(1.0, 1.0 / unit)).min())


def check_tilt_rate(spec, tilt_unit, max_tilt_rate: float, agent: str) -> None:
    """``ValueError`` (naming ``slew_orbits`` and the value needed) for actuators that tilt a satellite
    faster than ``max_tilt_rate`` rad per rad of orbit: they move the vertex more abruptly within a step
    and heat the rattle.

    Parameters
    ----------
    spec : ControlSpec
        The env's control loop (its slew rate, normalized action units per rad of orbit).
    tilt_unit : numpy.ndarray, shape (2,)
        From :func:`tilt_actuation`.
    max_tilt_rate : float
        The fastest tilt rate accepted, rad per rad of orbit (> 0).
    agent : str
        The agent's name, for the message.
    """
    if not (math.isfinite(max_tilt_rate) and max_tilt_rate > 0.0):
        raise ValueError(f"max_tilt_rate={max_tilt_rate!r} is outside the allowed range (0, inf)")
    tilt_rate = float(spec.slew_rate / np.min(tilt_unit))  # rad/rad of the fastest satellite tilt
    if not (tilt_rate <= max_tilt_rate):
        slew_orbits = 2.0 / (spec.slew_rate * 2.0 * math.pi)
        raise ValueError(f"{agent}: the actuators tilt a satellite at up to {tilt_rate:.3g} rad/rad (slew_orbits="
                         f"{slew_orbits:.3g} with this length box), above max_tilt_rate={max_tilt_rate:g}: use "
                         f"slew_orbits >= {slew_orbits * tilt_rate / max_tilt_rate:.3g}")


class GatedTiltPolicy(ModelBasedPolicy):
    """Gated tilt PD on the whole-system pitch (module description).

    Parameters
    ----------
    env, spec, obs_to_state, obs_dim : optional
        As for :class:`~agents.base.ModelBasedPolicy`.
    omega : float
        Closed-loop frequency of the rigid whole-system pitch, rad per rad of orbit (> 0).
    zeta : float
        Its damping ratio (> 0).
    reach : float
        A tilt command moves toward the satellite by at most ``reach`` times the satellite's
        distance from the current vertex (in [0, 2]: up to 2 the sample's rattle energy does not grow).
    creep : float
        Or by at most this tilt rate, rad per rad of orbit (>= 0).
    release : float
        The tilt rate, rad per rad of orbit, of a move that pays out a taut tether (>= 0).
    tilt_limit_deg : float
        Largest tilt commanded, deg (within the box's own limit).
    gate : bool
        ``False`` commands the wanted tilt directly (the plain tilt PD, for comparison).
    max_tilt_rate : float
        The fastest tilt rate of the env's slew-limited actuators the law accepts, rad per rad of
        orbit; faster actuators move the vertex more abruptly within a step and heat the rattle, so
        they raise ``ValueError`` (naming ``slew_orbits``).
    allow_stable : bool
        Run on a system whose whole-system pitch is passively stable (kappa <= 0) too; by default
        that raises ``ValueError``, since there the law adds rattle energy that the passive
        system does not have (docs/real-tethers.md has the measurements).
    hold_deg : float
        The whole-system pitch, deg, that the largest tilt of the length box must be able to hold
        against the gravity gradient (an unstable system); a smaller box raises ``ValueError``.

    Attributes
    ----------
    kp, kd : float
        PD gains, rad of tilt per rad of pitch and per rad/rad of pitch rate.
    box_tilt, max_tilt : float
        Largest tilt the length box allows, and the largest commanded, rad.
    """

    name = "gated"

    def __init__(self, env=None, spec: ControlSpec | None = None, obs_to_state=None, obs_dim: int | None = None,
                 omega: float = 0.8, zeta: float = 0.35, reach: float = 2.0, creep: float = 0.017,
                 release: float = 0.086, hold_deg: float = 3.0, tilt_limit_deg: float = 90.0, gate: bool = True,
                 allow_stable: bool = False, max_tilt_rate: float = 1.0):
        super().__init__(env, spec=spec, obs_to_state=obs_to_state, obs_dim=obs_dim)
        sp = self.spec
        for name, v, lo in (("omega", omega, 0.0), ("zeta", zeta, 0.0)):
            if not (math.isfinite(v) and v > lo):
                raise ValueError(f"{name}={v!r} is outside the allowed range (0, inf)")
        if not (math.isfinite(reach) and 0.0 <= reach <= 2.0):
            raise ValueError(f"reach={reach!r} is outside the allowed range [0, 2]")
        for name, v in (("creep", creep), ("release", release)):
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name}={v!r} is outside the allowed range [0, inf)")
        if not (math.isfinite(hold_deg) and 0.0 <= hold_deg <= 45.0):
            raise ValueError(f"hold_deg={hold_deg!r} is outside the allowed range [0, 45]")
        l0 = np.asarray(sp.params.l0, dtype=float).reshape(2, 2).mean(axis=1)
        s = sp.action_scale.reshape(2, 2).mean(axis=1)
        l_e = float(self.x_eq[3])
        self._tilt_unit, self.box_tilt = tilt_actuation(sp, l_e, "gated")
        if not (math.isfinite(tilt_limit_deg) and tilt_limit_deg > 0.0):
            raise ValueError(f"tilt_limit_deg={tilt_limit_deg!r} is outside the allowed range (0, 90]")
        self.max_tilt = min(self.box_tilt, math.radians(min(tilt_limit_deg, 90.0)))
        i_t, kappa, b = rigid_pitch_model(sp.params, l_e)
        if b <= 0.0:
            raise ValueError(f"gated: a common tilt gives no restoring torque for these parameters (b={b:.3g}); "
                             "the law cannot apply")
        if kappa <= 0.0 and not allow_stable:
            raise ValueError(f"gated: the whole-system pitch is passively stable here (gravity-gradient stiffness "
                             f"kappa={kappa:.3g} <= 0, l_e={l_e:.4g}); the law is for unstable systems (l_t0 below "
                             "critical) -- fly passive, or pass allow_stable=True")
        need = max(kappa, 0.0) * math.radians(hold_deg) / b
        if self.box_tilt < need:
            lr = float(np.max(s / l0))
            raise ValueError(f"gated: the length box (length_range={lr:.3g}) tilts a satellite by at most "
                             f"{self.box_tilt:.3g} rad, but holding a whole-system pitch of {hold_deg} deg needs "
                             f"{need:.3g} rad: use length_range >= {lr * need / self.box_tilt:.3g}")
        check_tilt_rate(sp, self._tilt_unit, max_tilt_rate, "gated")
        self.kp = max((kappa + i_t * omega**2) / b, 0.0)  # never softer than the passive system
        self.kd = 2.0 * zeta * omega * i_t / b
        self.reach = float(reach)
        self.gate = bool(gate)
        self._creep = float(creep) * sp.dt * self._tilt_unit  # action units per step, per satellite
        self._release = float(release) * sp.dt * self._tilt_unit
        self._a = np.asarray(sp.params.a, dtype=float).reshape(4)
        self._l0 = np.asarray(sp.params.l0, dtype=float).reshape(4)
        self._k, self._g = float(sp.params.k), float(sp.params.g)

    def _act(self, obs: np.ndarray) -> np.ndarray:
        x, u = self.deviations(obs)
        y = x + self.x_eq
        l = y[:, 3]
        i_d = l * l / self._k
        i_t = 1.0 + 1.0 / self._g + i_d
        theta = (y[:, 0] + y[:, 1] / self._g + i_d * y[:, 2]) / i_t
        theta_d = (y[:, 4] + y[:, 5] / self._g + i_d * y[:, 6]) / i_t
        want = np.sin(np.clip(-(self.kp * theta + self.kd * theta_d), -self.max_tilt, self.max_tilt))
        target = want[:, None] * self._tilt_unit[None, :]  # (n, 2) action units
        # the satellites' own tilts relative to the line, in the same action units
        sat = np.sin(y[:, :2] - y[:, 2:3]) * self._tilt_unit[None, :] * (l[:, None] / self.x_eq[3])
        t = 0.5 * (u[:, 1::2] - u[:, 0::2])  # the current vertex, from the actuator positions
        if not self.gate:
            return np.repeat(np.clip(target, -1.0, 1.0), 2, axis=1) * np.array([-1.0, 1.0, -1.0, 1.0])
        d = target - t
        dm = sat - t
        # taut tethers at the sample: geometric length above the current unstretched length
        sin_rel = np.repeat(np.sin(y[:, :2] - y[:, 2:3]), 2, axis=1)  # (n, 4), tethers 11, 12, 21, 22
        sg = np.array([-1.0, 1.0, -1.0, 1.0])
        geo = np.sqrt(self._a**2 + l[:, None] ** 2 + 2.0 * sg * self._a * l[:, None] * sin_rel)
        taut = geo > self._l0 + self.spec.action_scale * u
        paid_out = np.where(d > 0.0, taut[:, 1::2], taut[:, 0::2])  # d > 0 lengthens l_i2, d < 0 lengthens l_i1
        reach = self.reach * np.abs(dm)
        step = np.where(paid_out, np.maximum(reach, self._release[None, :]),
                        np.where(d * dm > 0.0, np.maximum(reach, self._creep[None, :]), 0.0))
        t_new = np.clip(t + np.sign(d) * np.minimum(np.abs(d), step), -1.0, 1.0)
        out = np.empty((obs.shape[0], 4))
        out[:, 0::2] = -t_new
        out[:, 1::2] = t_new
        return out
