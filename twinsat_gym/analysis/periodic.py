"""Elliptic orbits: the forced periodic orbit and its Floquet stability (numpy only over the
compiled kernel; beyond the paper, ``docs/equations.md``).

On an orbit of eccentricity e > 0 the equations of motion depend on the true anomaly nu with period
2 pi, and the circular equilibrium is no longer a solution. The system's steady state is the
**forced periodic orbit** y*(nu + 2 pi) = y*(nu), which :func:`periodic_orbit` finds by Newton
shooting on the period map P(y0) = y(2 pi; y0), with the monodromy matrix M = dP/dy0 integrated
from the analytic variational equations (:func:`~twinsat_gym.dynamics.kernel.rhs_variational`),
not from finite differences. :func:`floquet` returns the Floquet multipliers, the eigenvalues of
M: the orbit is linearly stable when all lie on the unit circle (a conservative periodic system
has multipliers in reciprocal pairs, so none inside without one outside).

Units: dimensionless; nu in rad from perigee, rates d/dnu.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..dynamics import equilibrium_state, integrators, kernel
from ..params import SystemParams

#: tolerance on max |multiplier| - 1 below which the orbit counts as on the unit circle (stable):
#: the multipliers of the conservative system lie on the circle exactly, and the integration at
#: the default tolerances places them within ~1e-9 of it (measured, ``tests/test_periodic.py``)
FLOQUET_TOL = 1e-6
#: samples per orbit at which the converged orbit's strains are checked for slack tethers
SAMPLES = 720
#: DOP853 step budget of one orbit's flow (the nominal system takes ~2e3 steps; an iterate whose
#: tethers go slack and snap can take far more, and is not a taut periodic orbit)
MAX_STEPS = 200_000


@dataclass(frozen=True)
class PeriodicOrbit:
    """Result of :func:`periodic_orbit`.

    Attributes
    ----------
    state0 : (8,) the state at perigee (nu = 0) of the periodic orbit, or None when shooting
        failed (``message`` says why).
    residual : max |y(2 pi) - y(0)| of the last iterate (rad, L_ref, per rad).
    taut : all four tethers stay taut (strain > 0) over the whole orbit.
    converged : Newton's iteration met ``tol`` (``residual <= tol``).
    iterations : Newton steps taken.
    min_strain : smallest tether strain over the orbit (sampled at :data:`SAMPLES` points).
    amplitude_deg : max |alpha1|, |alpha2|, |beta| over the orbit, degrees.
    monodromy : (8, 8) state-transition matrix over one orbit at ``state0`` (None on failure).
    message : ``"converged"`` or the reason for failure.
    """

    params: SystemParams
    state0: np.ndarray | None
    residual: float
    taut: bool
    converged: bool
    iterations: int
    min_strain: float
    amplitude_deg: tuple
    monodromy: np.ndarray | None = field(repr=False)
    message: str
    trajectory: np.ndarray | None = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        """Converged with all tethers taut: the periodic orbit this package's analyses use."""
        return self.converged and self.taut


def _flow(params: SystemParams, y0: np.ndarray, rtol: float, samples: int, max_steps: int = 200_000):
    """y and the state-transition matrix over one orbit from ``y0`` at perigee; returns
    (Y (samples + 1, 8) the orbit, M (8, 8), status)."""
    p = params.as_array()
    z0 = np.zeros(72)
    z0[:8] = y0
    z0[8::9] = 1.0  # Phi = I (row-major diagonal)
    t_eval = np.linspace(0.0, 2.0 * math.pi, samples + 1)
    Z = np.empty((samples + 1, 72))
    stop = np.array([math.pi / 2.0, math.inf, 0.0])
    n_done, status, *_ = integrators.dop853_variational(z0, p, t_eval, (rtol, 1e-3 * rtol, max_steps), stop, Z)
    if status != integrators.OK:
        return Z[:n_done, :8], None, int(status)
    return Z[:, :8], Z[-1, 8:].reshape(8, 8).copy(), 0


def _min_strain(params: SystemParams, Y: np.ndarray) -> float:
    P1 = params.as_array()[None, :]
    L = np.empty((Y.shape[0], 4))
    E = np.empty((Y.shape[0], 4))
    LAM = np.empty((Y.shape[0], 4))
    kernel.geometry_batch(Y, P1, L, E, LAM)
    return float(E.min())


def forced_response(params: SystemParams) -> tuple[np.ndarray, np.ndarray]:
    """The linear forced solution y(nu) = y_eq + e Re[X exp(i nu)] + O(e^2) of the periodic orbit:
    the equilibrium y_eq (8,) and the complex amplitude X (8,) solving (iI - A) X = b_c - i b_s,
    with A the circular Jacobian and b(nu) = b_c cos nu + b_s sin nu = df/de at (y_eq, e = 0) (the
    orbit factors are linear in e there: psi ~ -2 e sin nu, 1/kappa ~ 1 - e cos nu,
    w ~ 1 - 4 e cos nu). Resonant (singular) where a circular frequency is 1 per orbit."""
    base = params.replace(eccentricity=0.0)
    y = equilibrium_state(base)
    p0 = base.as_array()
    A = np.empty((8, 8))
    kernel.jacobian(y, p0, A)
    de = 1e-6
    b = []
    for nu in (0.0, 0.5 * math.pi):
        fp, fm = np.empty(8), np.empty(8)
        pp, pm = p0.copy(), p0.copy()
        pp[13], pm[13] = de, -de
        kernel.rhs(nu, y, pp, fp)
        kernel.rhs(nu, y, pm, fm)  # the formulas accept e < 0: a central difference
        b.append((fp - fm) / (2.0 * de))
    X = np.linalg.solve(1j * np.eye(8) - A, b[0] - 1j * b[1])
    return y, X


def periodic_orbit(params: SystemParams, guess=None, tol: float = 1e-10, rtol: float = 1e-11,
                   max_iter: int = 25, samples: int = SAMPLES, max_steps: int = MAX_STEPS) -> PeriodicOrbit:
    """The forced 2 pi-periodic orbit of the passive system on an elliptic orbit, by Newton
    shooting: solve y(2 pi; y0) - y0 = 0 with the Jacobian M - I, M the monodromy matrix from the
    compiled variational equations (DOP853, relative tolerance ``rtol``).

    Parameters
    ----------
    params : SystemParams (any eccentricity; at e = 0 the periodic orbit is the equilibrium).
    guess : (8,) initial state at perigee (default: the linear forced solution,
        :func:`forced_response`; for large e a converged orbit at a smaller e, as
        :func:`critical_eccentricity` continues).
    tol : Newton's stopping residual, max |y(2 pi) - y(0)| (rad, L_ref, per rad).
    samples : points per orbit at which the converged orbit is sampled (slack check, amplitudes).
    max_iter : Newton steps at most. max_steps : DOP853 step budget of one orbit's flow.

    Returns a :class:`PeriodicOrbit`. Shooting that does not converge (no periodic orbit nearby,
    the iterate tumbles, M - I singular at a resonance) returns ``state0 = None`` with the reason
    in ``message``; a converged orbit on which a tether goes slack has ``taut = False``.
    """
    if not isinstance(params, SystemParams):
        params = SystemParams.from_dict(params)
    tol = float(tol)
    if not (math.isfinite(tol) and tol > 0.0):
        raise ValueError(f"tol={tol!r} is outside the allowed range (0, inf)")
    if guess is None:
        y_eq, X = forced_response(params)
        y = y_eq + params.eccentricity * X.real
    else:
        y = np.array(guess, dtype=float).reshape(8)
    if not np.all(np.isfinite(y)):
        raise ValueError(f"guess={guess!r} must be 8 finite numbers")
    res = math.inf
    nan3 = (math.nan, math.nan, math.nan)
    for it in range(max_iter + 1):
        Y, M, status = _flow(params, y, rtol, samples, max_steps)
        if M is None:
            why = integrators.STATUS_MESSAGES.get(status, f"status {status}")
            if Y.shape[0] > 1 and _min_strain(params, Y[np.all(np.isfinite(Y), axis=1)]) <= 0.0:
                why = f"tethers went slack, then {why}"
            return PeriodicOrbit(params, None, res, False, False, it, math.nan, nan3, None,
                                 f"no periodic orbit: shooting iterate {it} stopped ({why})")
        F = Y[-1] - y
        res = float(np.max(np.abs(F)))
        if res <= tol:
            ms = _min_strain(params, Y)
            amp = tuple(float(v) for v in np.degrees(np.max(np.abs(Y[:, :3]), axis=0)))
            taut = ms > 0.0
            msg = "converged" if taut else f"converged, but a tether goes slack on the orbit (min strain {ms:.3g})"
            return PeriodicOrbit(params, y.copy(), res, taut, True, it, ms, amp, M, msg, Y)
        if it == max_iter:
            break
        A = M - np.eye(8)
        try:
            dy = np.linalg.solve(A, -F)
        except np.linalg.LinAlgError:
            return PeriodicOrbit(params, None, res, False, False, it, math.nan, nan3, None,
                                 "no periodic orbit: M - I is singular (a multiplier at 1: resonance)")
        if not np.all(np.isfinite(dy)):
            break
        # damp steps that would leave the neighbourhood of the taut orbit (the strain is ~1e-4)
        lim = 0.2
        big = float(np.max(np.abs(dy[:3])))
        y = y + (dy if big <= lim else dy * (lim / big))
    return PeriodicOrbit(params, None, res, False, False, max_iter, math.nan, nan3, None,
                         f"no periodic orbit: Newton did not converge in {max_iter} steps (residual {res:.3g})")


@dataclass(frozen=True)
class Floquet:
    """Result of :func:`floquet`.

    Attributes
    ----------
    multipliers : (8,) complex eigenvalues of the monodromy matrix (sorted by modulus, largest
        first); NaN when there is no taut periodic orbit.
    max_modulus : max |multiplier|.
    stable : all multipliers on the unit circle within ``tol`` and the orbit taut.
    orbit : the :class:`PeriodicOrbit`.
    tol : the unit-circle tolerance used (:data:`FLOQUET_TOL`).
    """

    multipliers: np.ndarray
    max_modulus: float
    stable: bool
    orbit: PeriodicOrbit
    tol: float

    @property
    def growth_rate(self) -> float:
        """ln(max |multiplier|) / (2 pi): the largest Floquet exponent's real part, per rad."""
        return math.log(self.max_modulus) / (2.0 * math.pi) if self.max_modulus > 0 else math.nan

    def summary(self) -> str:
        o = self.orbit
        lines = [f"eccentricity {o.params.eccentricity:g}: periodic orbit {o.message}"]
        if o.state0 is not None:
            lines.append(f"  residual {o.residual:.2e} after {o.iterations} Newton steps; "
                         f"min strain {o.min_strain:.4g}; "
                         "amplitudes (deg) " + ", ".join(f"{v:.4g}" for v in o.amplitude_deg))
            lines.append(f"  max |multiplier| {self.max_modulus:.12f} -> {'stable' if self.stable else 'unstable'} "
                         f"(unit-circle tolerance {self.tol:g})")
            for m in self.multipliers:
                lines.append(f"    {m.real:+.9f} {m.imag:+.9f}i   |m| = {abs(m):.12f}")
        return "\n".join(lines)


def floquet(params: SystemParams, tol: float = FLOQUET_TOL, orbit: PeriodicOrbit | None = None,
            tol_newton: float = 1e-10, **kw) -> Floquet:
    """Floquet stability of the forced periodic orbit: the multipliers of its monodromy matrix
    (:func:`periodic_orbit` with Newton tolerance ``tol_newton`` and the other keyword arguments
    passed on; or an ``orbit`` already found). Stable when the orbit is taut and
    max |multiplier| <= 1 + ``tol``."""
    tol = float(tol)
    if not (math.isfinite(tol) and tol > 0.0):
        raise ValueError(f"tol={tol!r} is outside the allowed range (0, inf)")
    o = periodic_orbit(params, tol=tol_newton, **kw) if orbit is None else orbit
    if o.monodromy is None:
        return Floquet(np.full(8, complex(math.nan, math.nan)), math.nan, False, o, tol)
    mu = np.linalg.eigvals(o.monodromy)
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    mx = float(np.max(np.abs(mu)))
    return Floquet(mu, mx, bool(o.taut and mx <= 1.0 + tol), o, tol)


def critical_eccentricity(params: SystemParams, bracket=(0.0, 0.1), step: float = 0.0025, rtol: float = 1e-3,
                          tol: float = FLOQUET_TOL) -> float:
    """The largest eccentricity in ``bracket`` up to which the taut periodic orbit exists and is
    Floquet-stable, by continuation from the low end in steps of at most ``step`` (each orbit the
    next one's Newton guess) and bisection of the first failing step to relative width ``rtol``.
    Returns the high end of the bracket when everything in it is stable; raises ``ValueError``
    when the low end already fails."""
    lo, hi = (float(bracket[0]), float(bracket[1]))
    if not (0.0 <= lo < hi < 0.9):
        raise ValueError(f"bracket={bracket!r} must satisfy 0 <= lo < hi < 0.9")
    step = float(step)
    if not (math.isfinite(step) and step > 0.0):
        raise ValueError(f"step={step!r} is outside the allowed range (0, inf)")

    def check(e, guess):
        f = floquet(params.replace(eccentricity=e), tol=tol, guess=guess)
        return f.stable, f.orbit.state0

    ok, guess = check(lo, None)
    if not ok:
        raise ValueError(f"eccentricity={lo:g} (the bracket's low end) has no stable taut periodic orbit")
    e = lo
    while e < hi:
        e_next = min(hi, e + step)
        ok, g_next = check(e_next, guess)
        if not ok:
            a, b = e, e_next
            while b - a > rtol * b:
                mid = 0.5 * (a + b)
                ok_m, g_m = check(mid, guess)
                if ok_m:
                    a, guess = mid, g_m
                else:
                    b = mid
            return 0.5 * (a + b)
        e, guess = e_next, g_next
    return hi


__all__ = ["FLOQUET_TOL", "Floquet", "PeriodicOrbit", "critical_eccentricity", "floquet", "forced_response",
           "periodic_orbit"]
