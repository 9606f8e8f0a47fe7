"""Linear-quadratic regulator for the three-axis environment ``TwinSat3D-v0``
(``agents.make("lqr3d", env)``).

Model. Central differences of the compiled spatial right-hand side
(:func:`twinsat_gym.spatial.model.derivative`) at the equilibrium, with respect to the 18 states and
to the env's m normalized actions (each action moves its parameter-vector entry by
``action_scale``), give ``x' = A x + B c``. The sampled loop is discretized as for the planar
LQR (:mod:`agents.lqr`): the slew-limited actuator as a transport delay d = typical_command / (2 r)
inside the step, on the augmented state z = [x, u] (u the actuator position the observation
reports)::

    x_{k+1} = A_d x_k + Gamma1 u_k + Gamma0 c_k,     u_{k+1} = c_k

and the gain is the DARE's (:func:`agents.lqr.solve_dare`, checked), ``c = -K z``.

Stabilizability. Before the DARE every mode of the discrete loop on or outside the unit circle is
checked by the Popov-Belevitch-Hautus test (smallest singular value of [lambda I - Phi, Gamma],
in Bryson-scaled coordinates). A mode that the actions cannot move is named in the ``ValueError``
(its dominant coordinate, its continuous-time eigenvalue), never left to a failing Riccati solver.
This is the case in the paper's geometry for every action that is symmetric about the orbit plane
(tether lengths; offsets along the roll or yaw axis): the planar subspace is invariant for any
such geometry, so those actions have no first-order effect on roll, yaw or gamma, whose
gravity-gradient modes are unstable or undamped. Offsets along the pitch (cross-track) axis
(``offset_axis="pitch"``) act on them; ``action_mode="length+offset"`` with them reaches every mode.

Weights (Bryson's rule, as the planar LQR): 1 deg on every angle, 10 deg per rad on the angle
rates, 1e-3 l_e on l and 0.1 l_e per rad on l'; ``r`` / (acceptable command)^2 on the actions,
with 0.1 l_ij0 for a length and 0.05 L_ref for an offset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twinsat_gym.spatial import model
from twinsat_gym.spatial.params import P_L0

from .base import Policy, unwrap
from .lqr import COMMAND_REFERENCE, DEG, solve_dare, zoh_delay

#: a mode with |z| >= 1 - UNIT_CIRCLE_TOL counts as not asymptotically stable (it must be controllable)
UNIT_CIRCLE_TOL = 1e-9
#: relative smallest singular value of the PBH matrix below which a mode counts as uncontrollable
PBH_TOL = 1e-8


@dataclass(frozen=True)
class LQR3DDesign:
    """A discrete LQR design for ``TwinSat3D-v0``.

    Attributes
    ----------
    K : numpy.ndarray, shape (m, 18 + m)
        Gain on z = [x, u] (x the state deviation in rad, L_ref, per rad; u the actuator fractions).
    Phi, Gamma : numpy.ndarray
        The discrete loop, shapes (18 + m, 18 + m) and (18 + m, m).
    A, B : numpy.ndarray
        The continuous linearization, shapes (18, 18) and (18, m), per rad of theta.
    y_eq : numpy.ndarray, shape (18,)
        The equilibrium state.
    rho : float
        Spectral radius of the closed loop Phi - Gamma K (< 1).
    delay : float
        The modelled actuator delay, rad of theta.
    """

    K: np.ndarray
    Phi: np.ndarray
    Gamma: np.ndarray
    A: np.ndarray
    B: np.ndarray
    y_eq: np.ndarray
    rho: float
    delay: float


def linearize3d(params, action_index, action_scale, h: float = 1e-6):
    """The linearization of the spatial model at its equilibrium, inputs in normalized actions.

    Parameters
    ----------
    params : SpatialParams
        The system.
    action_index : (m,) int
        The entries of the parameter vector the actions drive.
    action_scale : (m,) float
        Their (signed) deviation per unit action, L_ref.
    h : float
        Difference step: relative to max(1, |y_k|) on the states (rad, L_ref, per rad), and in L_ref
        on the actuated parameters.

    Returns
    -------
    A : numpy.ndarray, shape (18, 18)
        dF/dy, per rad of theta.
    B : numpy.ndarray, shape (18, m)
        dF/dc, state units per rad of theta per unit action.
    y_eq : numpy.ndarray, shape (18,)
        The equilibrium state.
    """
    y = np.zeros(model.NSTATE)
    y[:model.NQ] = model.equilibrium(params)
    A = model.jacobian(params, y, h=h)
    p = params.as_array()
    idx = np.asarray(action_index, dtype=np.int64)
    sc = np.asarray(action_scale, dtype=float)
    B = np.empty((model.NSTATE, len(idx)))
    for k, (j, s) in enumerate(zip(idx, sc, strict=True)):
        pp, pm = p.copy(), p.copy()
        pp[j] += h
        pm[j] -= h
        B[:, k] = (model.derivative(0.0, y, pp) - model.derivative(0.0, y, pm)) / (2.0 * h) * s
    return A, B, y


def state_weights3d(l_e: float) -> np.ndarray:
    """Diagonal of Q by Bryson's rule (module doc).

    Parameters
    ----------
    l_e : float
        Equilibrium separation, L_ref.

    Returns
    -------
    numpy.ndarray, shape (18,)
        1 / (acceptable deviation)^2 per state: 1 deg on angles, 10 deg/rad on their rates, 1e-3 l_e on
        l and 0.1 l_e/rad on l'.
    """
    dev = np.full(model.NSTATE, 1.0 * DEG)
    dev[model.NQ:] = 10.0 * DEG
    dev[3] = 1e-3 * l_e
    dev[model.NQ + 3] = 0.1 * l_e
    return 1.0 / dev**2


def uncontrollable_modes(Phi, Gamma, scale, dt: float) -> list:
    """The modes of ``(Phi, Gamma)`` on or outside the unit circle that the inputs cannot move (PBH test).

    Parameters
    ----------
    Phi : numpy.ndarray, shape (nz, nz)
        Discrete state matrix.
    Gamma : numpy.ndarray, shape (nz, m)
        Discrete input matrix.
    scale : numpy.ndarray, shape (nz,)
        Typical size of each state (the test runs on z / scale).
    dt : float
        Control step, rad of theta (for the continuous-time eigenvalue).

    Returns
    -------
    list of (str, complex, float)
        Per uncontrollable mode: the dominant coordinate (of the nine), its continuous-time eigenvalue
        log(z) / dt (per rad of theta) and |z|; each complex pair once.
    """
    T = np.diag(1.0 / scale)
    P = T @ Phi @ np.linalg.inv(T)
    G = T @ Gamma
    w, V = np.linalg.eig(P)
    n = P.shape[0]
    norm = np.linalg.norm(np.hstack([P, G]), 2)
    out = []
    for i, lam in enumerate(w):
        if abs(lam) < 1.0 - UNIT_CIRCLE_TOL or lam.imag < 0.0:
            continue
        smin = np.linalg.svd(np.hstack([lam * np.eye(n) - P, G]), compute_uv=False)[-1]
        if smin <= PBH_TOL * norm:
            v = np.abs(V[:model.NSTATE, i])
            k = int(np.argmax(v[:model.NQ] + v[model.NQ:]))
            out.append((model.COORDINATES[k], complex(np.log(lam) / dt), float(abs(lam))))
    return out


def design_lqr3d(env, r: float = 1.0, typical_command: float = 0.25) -> LQR3DDesign:
    """The discrete LQR of ``TwinSat3D-v0``'s sampled loop (module doc).

    Parameters
    ----------
    env : TwinSat3DEnv, TwinSat3DVectorEnv or a wrapper of one
        The env (its params, action mode and scale, dt and slew limit).
    r : float
        Overall input weight, > 0.
    typical_command : float
        The command change whose slew ramp sets the modelled delay, normalized units, in (0, 2].

    Returns
    -------
    LQR3DDesign

    Raises
    ------
    ValueError
        When the loop is not stabilizable (naming the uncontrollable modes) or the Riccati equation has
        no checked stabilizing solution.
    """
    u = unwrap(env)
    if not (math.isfinite(r) and r > 0):
        raise ValueError(f"r={r!r} is outside the allowed range (0, inf)")
    if not (0.0 < typical_command <= 2.0):
        raise ValueError(f"typical_command={typical_command!r} is outside the allowed range (0, 2]")
    cfg = u.config
    params = cfg.params
    idx = np.asarray(cfg.action_index)
    scale = np.asarray(u.action_scale, dtype=float)
    A, B, y_eq = linearize3d(params, idx, scale)
    n, m = model.NSTATE, len(idx)
    dt = float(u.dt)
    delay = min(typical_command / (2.0 * cfg.slew_limit(1.0)), 0.5 * dt)
    Ad, G0, G1 = zoh_delay(A, B, dt, delay)
    Phi = np.zeros((n + m, n + m))
    Phi[:n, :n] = Ad
    Phi[:n, n:] = G1
    Gamma = np.zeros((n + m, m))
    Gamma[:n] = G0
    Gamma[n:] = np.eye(m)
    qx = state_weights3d(float(y_eq[3]))
    bad = uncontrollable_modes(Phi, Gamma, np.concatenate([1.0 / np.sqrt(qx), np.ones(m)]), dt)
    if bad:
        modes = ", ".join(f"{name} (lambda = {lam.real:+.4g}{lam.imag:+.4g}j per rad, |z| = {z:.6g})"
                          for name, lam, z in bad)
        hint = ("" if cfg.action_mode != "length" and cfg.offset_axis == "pitch" else
                f" action_mode={cfg.action_mode!r} with offset_axis={cfg.offset_axis!r} acts symmetrically about "
                "the orbit plane, so it has no first-order authority on roll, yaw or gamma (in the paper's geometry "
                "the tethers run from the roll axes); use action_mode='length+offset' with offset_axis='pitch'")
        raise ValueError(f"lqr3d: the linearized loop is not stabilizable: the modes {modes} are on or outside the "
                         f"unit circle and uncontrollable from the actions.{hint}")
    ref = np.array([COMMAND_REFERENCE["length"] * params.as_array()[j] if P_L0 <= j < P_L0 + 4
                    else COMMAND_REFERENCE["offset"] for j in idx])
    R = np.diag(r * (scale / ref) ** 2)
    Q = np.diag(np.concatenate([qx, np.zeros(m)]))
    P = solve_dare(Phi, Gamma, Q, R)
    K = np.linalg.solve(R + Gamma.T @ P @ Gamma, Gamma.T @ P @ Phi)
    rho = float(np.max(np.abs(np.linalg.eigvals(Phi - Gamma @ K))))
    return LQR3DDesign(K=K, Phi=Phi, Gamma=Gamma, A=A, B=B, y_eq=y_eq, rho=rho, delay=delay)


class LQR3DPolicy(Policy):
    """The discrete LQR of :func:`design_lqr3d` acting on ``TwinSat3D-v0`` observations.

    Parameters
    ----------
    env : TwinSat3DEnv, TwinSat3DVectorEnv or a wrapper of one
        The env.
    r : float
        Overall input weight, > 0.
    typical_command : float
        The command change whose slew ramp sets the modelled delay, normalized units, in (0, 2].
    """

    name = "lqr3d"

    def __init__(self, env, r: float = 1.0, typical_command: float = 0.25):
        super().__init__(env)
        u = unwrap(env)
        if not hasattr(u, "config") or not hasattr(u.config, "offset_axis"):
            raise ValueError(f"env={env!r}: lqr3d acts on TwinSat3D-v0 (use 'lqr' for TwinSat-v0)")
        self.design = design_lqr3d(env, r=r, typical_command=typical_command)
        self._obs_to_state = u.obs_to_state
        self._obs_scale = np.asarray(u.obs_scale, dtype=float)
        self._q_eq = self.design.y_eq[:model.NQ]

    def _act(self, obs: np.ndarray) -> np.ndarray:
        from twinsat_gym.envs.twinsat3d_env import obs_to_state3d

        state, frac = obs_to_state3d(obs, self._obs_scale, self._q_eq, self.action_dim)
        z = np.hstack([state - self.design.y_eq, frac])
        return -z @ self.design.K.T


__all__ = ["LQR3DDesign", "LQR3DPolicy", "design_lqr3d", "linearize3d", "state_weights3d", "uncontrollable_modes"]
