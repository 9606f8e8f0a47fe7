"""Linear model-predictive control with the tethers' slack constraint (OSQP).

Model. The LQR's sampled-data model of the env's loop (:mod:`.lqr`): z_{k+1} = Phi z_k + Gamma c_k
on the augmented state z = [x, u] (state deviation, actuator position in normalized action units),
from the model's own linearization -- so the unconstrained MPC with the LQR's terminal cost is the
LQR. The cost is the LQR's (Bryson weights, the rate penalty on c - u) over ``horizon`` steps plus
the DARE's terminal cost.

Constraints, over the horizon:

* the actuator range, -1 <= c_j <= 1;
* the slew rate, |c_j - c_{j-1}| <= r dt (c_{-1} = the observed actuator position), r the env's
  slew limit in normalized units;
* **a tether cannot push**: the linearized strain of every tether at every predicted step stays
  >= ``strain_margin`` times its equilibrium strain (:func:`twinsat_gym.analysis.strain_linearization`).
  The constraint is soft: a slack variable per tether and step, penalized linearly and
  quadratically (``slack_weight``), so the problem is always feasible and an exact penalty keeps it
  hard whenever it can be met.

Solver. OSQP (the optional extra ``twinsat_gym[control]``), condensed in the dual-mode
parametrization c_j = -K z_j + v_j around the LQR's closed loop (v and the slacks as variables;
the cost is then sum v_j' (R + Gamma' P Gamma) v_j exactly, well conditioned, zero at the LQR), set
up once; each step updates the linear cost and the bounds and warm-starts from
the previous solution shifted by one step. When OSQP does not return a solution (any status other
than solved / solved inaccurate) the controller falls back to the LQR's action, clipped, and says
so in :attr:`MPCPolicy.last_info` (``{"status", "fallback", "solve_ms", "slack"}``). Solve times
of every call are kept in :attr:`MPCPolicy.solve_ms`.

Circular orbits only (e = 0); on an elliptic orbit use the periodic LQR.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy import sparse
from scipy.linalg import solve_discrete_are

from twinsat_gym.analysis import strain_linearization

from .base import ControlSpec, ModelBasedPolicy
from .lqr import design_lqr, sampled_data_matrices

#: OSQP statuses that give a usable solution
SOLVED = ("solved", "solved inaccurate")


def _osqp():
    try:
        import osqp
    except ImportError:
        raise ImportError("agents.make('mpc', ...) needs the OSQP solver: pip install 'twinsat_gym[control]' "
                          "(or pip install osqp)") from None
    return osqp


def prediction_matrices(Phi: np.ndarray, Gamma: np.ndarray, horizon: int):
    """(Sx ((N+1) nz, nz), Su ((N+1) nz, N m)) with [z_0; ...; z_N] = Sx z_0 + Su [c_0; ...; c_{N-1}]."""
    nz, m = Gamma.shape
    N = horizon
    Sx = np.zeros(((N + 1) * nz, nz))
    Su = np.zeros(((N + 1) * nz, N * m))
    P = np.eye(nz)
    for j in range(N + 1):
        Sx[j * nz:(j + 1) * nz] = P
        P = Phi @ P
    for j in range(1, N + 1):
        for i in range(j):
            Su[j * nz:(j + 1) * nz, i * m:(i + 1) * m] = np.linalg.matrix_power(Phi, j - 1 - i) @ Gamma
    return Sx, Su


class MPCPolicy(ModelBasedPolicy):
    """Constrained linear MPC (module doc). Keyword arguments: ``horizon`` (steps, 2..200),
    ``strain_margin`` (fraction of the equilibrium strain kept as a floor, in [0, 1)),
    ``slack_weight`` (> 0, the constraint violation's penalty relative to the mean diagonal of the
    cost's Hessian), and the LQR design's ``q``, ``r``,
    ``rate_weight``, ``typical_command``."""

    name = "mpc"

    def __init__(self, env=None, spec: ControlSpec | None = None, obs_to_state=None, obs_dim: int | None = None,
                 horizon: int = 20, strain_margin: float = 0.0, slack_weight: float = 1e3, eps_abs: float = 1e-6,
                 max_iter: int = 4000, **design_kwargs):
        osqp = _osqp()
        super().__init__(env, spec=spec, obs_to_state=obs_to_state, obs_dim=obs_dim)
        sp = self.spec
        if sp.params.eccentricity > 0.0:
            raise ValueError(f"mpc: eccentricity={sp.params.eccentricity:g} > 0 is not supported (the model is the "
                             "circular orbit's); use agents.make('lqr', env), the periodic LQR")
        if isinstance(horizon, bool) or not isinstance(horizon, (int, np.integer)) or not 2 <= horizon <= 200:
            raise ValueError(f"horizon={horizon!r} is outside the allowed range [2, 200] (integer steps)")
        if not (math.isfinite(strain_margin) and 0.0 <= strain_margin < 1.0):
            raise ValueError(f"strain_margin={strain_margin!r} is outside the allowed range [0, 1)")
        if not (math.isfinite(slack_weight) and slack_weight > 0.0):
            raise ValueError(f"slack_weight={slack_weight!r} is outside the allowed range (0, inf)")
        self.lqr = design_lqr(sp, actuator="augmented", **design_kwargs)
        Phi, Gamma, _, _ = sampled_data_matrices(sp, "augmented", design_kwargs.get("typical_command", 0.25))
        nz, m = Gamma.shape
        N = int(horizon)
        self.horizon, self.m, self.nz = N, m, nz
        Q, R = self.lqr.Q, self.lqr.R  # the LQR's weights, its rate cost included (cross terms N)
        Nc = np.zeros((nz, m)) if self.lqr.N is None else self.lqr.N
        P = solve_discrete_are(Phi, Gamma, Q, R, s=Nc)
        K = self.lqr.K
        # dual-mode parametrization: c_j = -K z_j + v_j along the LQR's closed loop. With the DARE's
        # terminal cost the cost is z0' P z0 + sum_j v_j' (R + Gamma' P Gamma) v_j exactly, so the Hessian
        # is block diagonal and the unconstrained optimum is v = 0, the LQR (the plain condensed Hessian
        # has a condition number ~2e9 here, which OSQP's first-order iteration does not resolve)
        Acl = Phi - Gamma @ K
        Sx, Sv = prediction_matrices(Acl, Gamma, N)
        Kbar = np.kron(np.eye(N), K)
        self._Cx = -Kbar @ Sx[:N * nz]  # c = Cx z0 + Cv v
        self._Cv = np.eye(N * m) - Kbar @ Sv[:N * nz]
        Hv = np.kron(np.eye(N), R + Gamma.T @ P @ Gamma)
        # strain rows: eps_eq + E z_j >= margin eps_eq for j = 1..N (E on the normalized state)
        eps, Gx, Gu = strain_linearization(sp.params, sp.action_mode)
        # in units of the equilibrium strain (the rows are then O(1), like the actuator rows: OSQP's
        # iteration converges on well-scaled rows; in strain units they are ~1e-4)
        E = np.hstack([Gx, Gu * sp.action_scale[None, :]]) / eps[:, None]
        Ebar = np.kron(np.eye(N), E)
        self._Es_v = Ebar @ Sv[nz:]
        self._Es_x = Ebar @ Sx[nz:]
        self._strain_lo = np.full(4 * N, strain_margin - 1.0)
        ns = 4 * N
        Hv = Hv / float(np.mean(np.diag(Hv)))  # cost in units of its mean curvature (the minimizer is the same)
        w = slack_weight
        nv = N * m + ns
        Pq = np.zeros((nv, nv))
        Pq[:N * m, :N * m] = 2.0 * Hv
        Pq[N * m:, N * m:] = 2.0 * w * np.eye(ns)
        self._q = np.concatenate([np.zeros(N * m), np.full(ns, w)])
        # constraints: the actuator range on c; the slew differences of c; strain + slack >= floor; slack >= 0
        self._D = np.eye(N * m) - np.eye(N * m, k=-m)
        rate = sp.slew_rate * sp.dt if math.isfinite(sp.slew_rate) else 2.0
        self._rate = min(rate, 2.0)
        A = np.zeros((N * m + N * m + ns + ns, nv))
        A[:N * m, :N * m] = self._Cv
        A[N * m:2 * N * m, :N * m] = self._D @ self._Cv
        A[2 * N * m:2 * N * m + ns, :N * m] = self._Es_v
        A[2 * N * m:2 * N * m + ns, N * m:] = np.eye(ns)
        A[2 * N * m + ns:, N * m:] = np.eye(ns)
        self._nA = A.shape[0]
        self._solver = osqp.OSQP()
        lo, hi = self._bounds(np.zeros(nz))
        self._solver.setup(sparse.csc_matrix(np.triu(Pq)), self._q, sparse.csc_matrix(A), lo, hi, verbose=False,
                           warm_starting=True, eps_abs=eps_abs, eps_rel=eps_abs, max_iter=int(max_iter),
                           polishing=True)
        self._prev = None
        self.solve_ms: list = []
        self.last_info: dict = {}

    def plan(self, z0: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The commands c_0..c_{N-1} (N m,) of the parametrization ``v`` from the augmented state ``z0``."""
        return self._Cx @ z0 + self._Cv @ v

    def predicted_strain(self, z0: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The linearized strain deviations from equilibrium at steps 1..N (4 N,) of the plan ``v``, in
        units of the equilibrium strain (-1: slack)."""
        return self._Es_x @ z0 + self._Es_v @ v

    def _bounds(self, z0):
        N, m, ns = self.horizon, self.m, 4 * self.horizon
        lo = np.empty(self._nA)
        hi = np.empty(self._nA)
        cx = self._Cx @ z0
        lo[:N * m], hi[:N * m] = -1.0 - cx, 1.0 - cx
        dx = self._D @ cx
        dx[:m] -= z0[8:8 + m]  # c_0 - u_0 within the slew limit
        lo[N * m:2 * N * m], hi[N * m:2 * N * m] = -self._rate - dx, self._rate - dx
        lo[2 * N * m:2 * N * m + ns] = self._strain_lo - self._Es_x @ z0
        hi[2 * N * m:2 * N * m + ns] = np.inf
        lo[2 * N * m + ns:], hi[2 * N * m + ns:] = 0.0, np.inf
        return lo, hi

    def _solve(self, z0):
        N, m = self.horizon, self.m
        lo, hi = self._bounds(z0)
        self._solver.update(l=lo, u=hi)
        if self._prev is not None:  # shift the previous plan by one step (v beyond the horizon: 0)
            x = np.zeros_like(self._prev)
            x[:(N - 1) * m] = self._prev[m:N * m]
            x[N * m:N * m + 4 * (N - 1)] = self._prev[N * m + 4:]
            self._solver.warm_start(x=x)
        t0 = time.perf_counter()
        res = self._solver.solve()
        ms = 1e3 * (time.perf_counter() - t0)
        self.solve_ms.append(ms)
        status = res.info.status
        if status not in SOLVED or res.x is None or not np.all(np.isfinite(res.x)):
            self._prev = None
            c = np.clip(-self.lqr.K @ z0, -1.0, 1.0)
            self.last_info = {"status": status, "fallback": "lqr", "solve_ms": ms, "slack": math.nan}
            return c
        self._prev = res.x
        self.last_info = {"status": status, "fallback": None, "solve_ms": ms,
                          "slack": float(np.max(res.x[N * m:], initial=0.0))}
        return self.plan(z0, res.x[:N * m])[:m]

    def reset(self):
        """Forget the warm start (call at an episode's start)."""
        self._prev = None

    def _act(self, obs: np.ndarray) -> np.ndarray:
        x, u = self.deviations(obs)
        z = np.concatenate([x, u], axis=1)
        return np.stack([self._solve(zi) for zi in z])

