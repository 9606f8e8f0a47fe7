"""Attitude hold through the tether pairs, for tethers of any stiffness (``agents.make("hold", env)``).

In the stiff limit each satellite sits at the vertex of the V-shaped potential of its tether pair:
its pitch relative to the tether line, alpha_i - beta, is the tilt phi_i that the pair's
differential length sets (the rattle about the vertex shrinks as C grows). The pair
therefore places each satellite's attitude directly. This law places it near the local vertical:

    phi_i = -line_gain * beta - rate_gain * alpha_i'        (rad; alpha_i', beta' in rad per rad of orbit)

so that alpha_i = (1 - line_gain) beta - rate_gain alpha_i'. A satellite held level carries
none of its own gravity-gradient torque, which is what destabilizes a short pair: the whole system's
pitch stiffness becomes

    kappa_hold = 3 ((1 - line_gain) S - I_d),   S = Ir1 + Ir2 / g,   I_d = l^2 / k

(units of Ix1 Omega^2, negative = restoring), restoring at any tether length once
line_gain > 1 - I_d / S, with the dumbbell's own libration left to do the work. The rate term feeds
each satellite's own pitch rate back through its pair, a rate damper on its attitude. The tilt is made
as in :mod:`.gated`: l_i1 shorter and l_i2 longer by the same amount, a_i1 = -t_i, a_i2 = +t_i with
t_i = a_i l sin(phi_i) / (l_i0 s). Unlike the gated law, the command is not gated on the rattle: the
tilt follows the line, which moves slowly, and the rattle energy a vertex move adds stays far below
what would tumble the satellites (docs/real-tethers.md has the measurements).

Nothing in the law depends on C, so the same gains serve soft and real tethers. What no law can do
with internal forces is stated by :func:`peak_pitch_floor`.

What it needs: action mode ``"length"`` on a circular orbit, positive attachment offsets, a line gain
that restores the whole-system pitch, and a length box that tilts far enough (``ValueError`` otherwise,
naming the parameter and the value needed), and actuators no faster than ``max_tilt_rate``.
"""

from __future__ import annotations

import math

import numpy as np

from .base import ControlSpec, ModelBasedPolicy
from .gated import check_tilt_rate, rigid_pitch_model, tilt_actuation


def peak_pitch_floor(params, l: float, theta0: float, rate0: float) -> float:
    """The smallest peak pitch any internal-force controller can reach, in the stiff limit.

    Tether lengths and attachment offsets are internal: only the gravity-gradient torque changes the
    whole system's angular momentum H = I_t theta_c', and that torque is at most
    3 (Ir1 |alpha1| + Ir2 |alpha2| / g + I_d |beta|) <= 3 (S + I_d) P while every pitch angle stays
    within P. The whole-system pitch theta_c, a weighted mean of the three angles, must also stay
    within P. Stopping it from rate0 at the largest deceleration 3 (S + I_d) P / I_t takes it
    rate0^2 I_t / (6 (S + I_d) P) further, hence P^2 - |theta0| P >= rate0^2 I_t / (6 (S + I_d)) when the
    rate points away from zero (P >= |theta0| otherwise). For a passively stable system starting at
    zero angle the passive peak is rate0 / sqrt(3 (I_d - S) / I_t), so no controller brings it below
    sqrt((I_d - S) / (2 (I_d + S))) < 1/sqrt(2) of it: halving the passive peak is not possible.

    Parameters
    ----------
    params : SystemParams
        The system (k, g, Ir1, Ir2).
    l : float
        Separation, L_ref (the equilibrium one; in the stiff limit it changes by the strain only).
    theta0 : float
        Initial whole-system pitch theta_c, rad.
    rate0 : float
        Initial whole-system pitch rate theta_c', rad per rad of orbit.

    Returns
    -------
    float
        The floor of max over time of |alpha1|, |alpha2|, |beta|, rad.
    """
    for name, v in (("l", l), ("theta0", theta0), ("rate0", rate0)):
        if not math.isfinite(v):
            raise ValueError(f"{name}={v!r} must be finite")
    if not l > 0.0:
        raise ValueError(f"l={l!r} is outside the allowed range (0, inf)")
    i_t, kappa, _ = rigid_pitch_model(params, l)
    s_plus_d = kappa / 3.0 + 2.0 * l * l / float(params.k)  # S + I_d from kappa = 3 (S - I_d)
    th = abs(theta0)
    if theta0 * rate0 < 0.0:
        return th
    c = rate0 * rate0 * i_t / (6.0 * s_plus_d)
    return 0.5 * (th + math.sqrt(th * th + 4.0 * c))


def held_rigid_poles(params, l: float, line_gain: float, rate_gain: float) -> np.ndarray:
    """Eigenvalues of the held system in the stiff limit, per rad of orbit.

    Each satellite sits at its pair's vertex, alpha_i = beta + phi_i, and the law makes its pitch a
    first-order lag of the line's: rate_gain alpha_i' + alpha_i = (1 - line_gain) beta. The line
    follows from the whole system's angular momentum, H = alpha1' + alpha2'/g + I_d beta' and
    H' = 3 (Ir1 alpha1 + Ir2 alpha2 / g - I_d beta) (the linearized gravity gradient; the tether forces
    are internal). States (beta, beta', alpha1, alpha2). The slow complex pair is the whole-system
    libration the law leaves; ``rate_gain -> 0`` or ``line_gain = 1`` leave it undamped.

    Parameters
    ----------
    params : SystemParams
        The system (k, g, Ir1, Ir2).
    l : float
        Separation, L_ref.
    line_gain, rate_gain : float
        The law's gains (:class:`AttitudeHoldPolicy`); ``rate_gain > 0``.

    Returns
    -------
    numpy.ndarray, shape (4,), complex
        The eigenvalues, sorted by real part.
    """
    if not (math.isfinite(rate_gain) and rate_gain > 0.0):
        raise ValueError(f"rate_gain={rate_gain!r} is outside the allowed range (0, inf) for the rigid model")
    if not (math.isfinite(line_gain) and math.isfinite(l) and l > 0.0):
        raise ValueError(f"line_gain={line_gain!r} and l={l!r} must be finite, l > 0")
    g, i_d = float(params.g), l * l / float(params.k)
    w = np.array([1.0, 1.0 / g])  # the satellites' inertias in H, units of Ix1
    ir = np.array([float(params.Ir1), float(params.Ir2) / g])  # their gravity-gradient weights
    c = (1.0 - line_gain) / rate_gain
    A = np.zeros((4, 4))
    A[0, 1] = 1.0
    A[2:, 0] = c  # alpha_i' = c beta - alpha_i / rate_gain
    A[2, 2] = A[3, 3] = -1.0 / rate_gain
    # alpha_i'' = c beta' - alpha_i' / rate_gain, in the states
    dd = np.zeros((2, 4))
    dd[:, 1] = c
    dd[:, :] -= A[2:, :] / rate_gain
    # I_d beta'' = 3 (ir . alpha - I_d beta) - w . alpha''
    A[1, 0] = -3.0
    A[1, 2:] += 3.0 * ir / i_d
    A[1, :] -= (w @ dd) / i_d
    ev = np.linalg.eigvals(A)
    return ev[np.argsort(ev.real)]


class AttitudeHoldPolicy(ModelBasedPolicy):
    """Attitude hold of each satellite through its tether pair (module description).

    Parameters
    ----------
    env, spec, obs_to_state, obs_dim : optional
        As for :class:`~agents.base.ModelBasedPolicy`.
    line_gain : float
        Tilt per rad of tether-line pitch beta (dimensionless; 1 holds the satellites exactly level).
        It must exceed 1 - I_d / S, below which the held system is still unstable, and be at most 1.5.
    rate_gain : float
        Tilt per unit of the satellite's own pitch rate, rad per (rad per rad of orbit), >= 0.
    hold_deg : float
        The tether-line pitch, deg, that the largest tilt of the length box must be able to follow
        (``line_gain * hold_deg``); a smaller box raises ``ValueError``.
    max_tilt_rate : float
        The fastest tilt rate of the env's slew-limited actuators the law accepts, rad per rad of
        orbit; faster ones move the vertex more abruptly within a step, heat the rattle and raise
        ``ValueError`` (naming ``slew_orbits``).

    Attributes
    ----------
    box_tilt : float
        Largest tilt the length box allows, rad.
    kappa_hold : float
        The held whole-system pitch stiffness 3 ((1 - line_gain) S - I_d), units of Ix1 Omega^2
        (negative = restoring).
    rigid_poles : numpy.ndarray or None
        :func:`held_rigid_poles` at the equilibrium separation (None for ``rate_gain = 0``).
    """

    name = "hold"

    def __init__(self, env=None, spec: ControlSpec | None = None, obs_to_state=None, obs_dim: int | None = None,
                 line_gain: float = 0.7, rate_gain: float = 0.3, hold_deg: float = 3.0, max_tilt_rate: float = 1.0):
        super().__init__(env, spec=spec, obs_to_state=obs_to_state, obs_dim=obs_dim)
        sp = self.spec
        if not (math.isfinite(rate_gain) and rate_gain >= 0.0):
            raise ValueError(f"rate_gain={rate_gain!r} is outside the allowed range [0, inf)")
        if not (math.isfinite(hold_deg) and 0.0 <= hold_deg <= 45.0):
            raise ValueError(f"hold_deg={hold_deg!r} is outside the allowed range [0, 45]")
        l_e = float(self.x_eq[3])
        self._tilt_unit, self.box_tilt = tilt_actuation(sp, l_e, "hold")
        _, kappa, _ = rigid_pitch_model(sp.params, l_e)
        i_d = l_e * l_e / float(sp.params.k)
        s = kappa / 3.0 + i_d
        lo = 1.0 - i_d / s if s > 0.0 else -math.inf
        if not (math.isfinite(line_gain) and max(lo, 0.0) < line_gain <= 1.5):
            raise ValueError(f"line_gain={line_gain!r} is outside the allowed range ({max(lo, 0.0):.4g}, 1.5]: "
                             f"below 1 - I_d/S = {lo:.4g} (I_d = {i_d:.4g}, S = {s:.4g}) the held whole-system "
                             "pitch is still unstable")
        need = line_gain * math.radians(hold_deg)
        if self.box_tilt < need:
            lr = float(np.max(sp.action_scale.reshape(2, 2).mean(axis=1) / np.asarray(sp.params.l0).reshape(2, 2)
                              .mean(axis=1)))
            raise ValueError(f"hold: the length box (length_range={lr:.3g}) tilts a satellite by at most "
                             f"{self.box_tilt:.3g} rad, but following a line pitch of {hold_deg} deg needs {need:.3g} "
                             f"rad: use length_range >= {lr * need / self.box_tilt:.3g}")
        check_tilt_rate(sp, self._tilt_unit, max_tilt_rate, "hold")
        self.line_gain, self.rate_gain = float(line_gain), float(rate_gain)
        self.kappa_hold = 3.0 * ((1.0 - self.line_gain) * s - i_d)
        self.rigid_poles = held_rigid_poles(sp.params, l_e, self.line_gain, self.rate_gain) if rate_gain > 0 else None

    def _act(self, obs: np.ndarray) -> np.ndarray:
        x, _ = self.deviations(obs)
        y = x + self.x_eq
        phi = -self.line_gain * y[:, 2:3] - self.rate_gain * y[:, 4:6]  # (n, 2): the wanted tilts, rad
        phi = np.clip(phi, -self.box_tilt, self.box_tilt)
        t = np.clip(np.sin(phi) * self._tilt_unit[None, :], -1.0, 1.0)
        out = np.empty((obs.shape[0], 4))
        out[:, 0::2] = -t
        out[:, 1::2] = t
        return out
