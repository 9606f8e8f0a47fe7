"""Elliptic orbits: the forced periodic orbit and its Floquet stability (numpy only over the
compiled kernel; beyond the paper, ``docs/equations.md``).

On an orbit of eccentricity e > 0 the equations of motion depend on the true anomaly nu with period
2 pi, and the circular equilibrium is no longer a solution. The system's steady state is the
**forced periodic orbit** y*(nu + 2 pi) = y*(nu), which :func:`periodic_orbit` finds by Newton
shooting, with the Jacobian integrated from the analytic variational equations
(:func:`~twinsat_gym.dynamics.kernel.rhs_variational`), not from finite differences.

With symmetric tethers (every preset and scenario) the model is reversible and the orbit
symmetric about perigee, so the compiled shooting of :mod:`twinsat_gym.dynamics.shooting` needs
half an orbit and builds the monodromy as M = R Phi_h^-1 R Phi_h, whose multipliers come in exact
reciprocal pairs whatever the integration error. Otherwise (asymmetric offsets or lengths) Newton
shoots on the full period map P(y0) = y(2 pi; y0) with M = dP/dy0. :func:`floquet` returns the
Floquet multipliers, the eigenvalues of M: the orbit is linearly stable when all lie on the unit
circle (a conservative periodic system has multipliers in reciprocal pairs, so none inside without
one outside). :func:`floquet_batch` does many parameter sets at once on numba's threads (the
Floquet charts).

Units: dimensionless; nu in rad from perigee, rates d/dnu.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..dynamics import equilibrium_state, integrators, kernel, shooting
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
    params : SystemParams
        The system (its ``eccentricity`` sets the orbit).
    state0 : numpy.ndarray, shape (8,), or None
        The state at perigee (nu = 0) of the periodic orbit; None when shooting failed
        (``message`` says why).
    residual : float
        max abs(y(2 pi) - y(0)) of the last iterate (rad, L_ref, per rad).
    taut : bool
        All four tethers stay taut (strain > 0) over the whole orbit.
    converged : bool
        Newton's iteration met ``tol`` (``residual <= tol``).
    iterations : int
        Newton steps taken.
    min_strain : float
        Smallest tether strain over the orbit (sampled at :data:`SAMPLES` points).
    amplitude_deg : tuple of float
        max abs(alpha1), abs(alpha2), abs(beta) over the orbit, deg.
    monodromy : numpy.ndarray, shape (8, 8), or None
        State-transition matrix over one orbit at ``state0`` (None on failure).
    message : str
        ``"converged"`` or the reason for failure.
    trajectory : numpy.ndarray, shape (samples + 1, 8), or None
        The orbit over nu in [0, 2 pi] (None on failure).
    method : str
        ``"symmetric"`` (half-orbit shooting of the reversible model; the residual is still that of
        the whole orbit) or ``"full"`` (asymmetric tether geometry).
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
    method: str = "full"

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
    n_done, status, *_ = integrators.dop853_grid(z0, p, t_eval, (rtol, 1e-3 * rtol, max_steps), stop, Z)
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
    """The linear forced solution of the periodic orbit, y(nu) = y_eq + e Re[X exp(i nu)] + O(e^2).

    X solves (iI - A) X = b_c - i b_s, with A the circular Jacobian and b(nu) = b_c cos nu +
    b_s sin nu = df/de at (y_eq, e = 0) (the orbit factors are linear in e there: psi ~ -2 e sin
    nu, 1/kappa ~ 1 - e cos nu, w ~ 1 - 4 e cos nu; compiled,
    :func:`twinsat_gym.dynamics.shooting.linear_start`). Singular (resonant) where a circular
    frequency is 1 per orbit.

    Parameters
    ----------
    params : SystemParams
        The system.

    Returns
    -------
    y_eq : numpy.ndarray, shape (8,)
        The circular equilibrium (rad, L_ref, per rad).
    X : numpy.ndarray, shape (8,), complex
        The amplitude per unit eccentricity.
    """
    y = equilibrium_state(params.replace(eccentricity=0.0))
    X = np.empty((2, 8))
    if not shooting.linear_start(y, params.as_array(), X, np.empty((8, 8))):
        raise ValueError(f"params: the linear forced response is resonant (a circular frequency at 1 per orbit) "
                         f"for {params}")
    return y, X[0] + 1j * X[1]


def periodic_orbit(params: SystemParams, guess=None, tol: float = 1e-10, rtol: float = 1e-11,
                   max_iter: int = 25, samples: int = SAMPLES, max_steps: int = MAX_STEPS) -> PeriodicOrbit:
    """The forced 2 pi-periodic orbit of the passive system on an elliptic orbit, by Newton
    shooting: solve y(2 pi; y0) - y0 = 0 with the Jacobian M - I, M the monodromy matrix from the
    compiled variational equations (DOP853, relative tolerance ``rtol``).

    Parameters
    ----------
    params : SystemParams
        Any eccentricity; at e = 0 the periodic orbit is the equilibrium.
    guess : array_like of shape (8,), optional
        Initial state at perigee. Default: the forced solution to second order in e
        (:func:`~twinsat_gym.dynamics.shooting.quadratic_start`) for the symmetric geometries, the
        linear one (:func:`forced_response`) for the others; for large e, a converged orbit at a
        smaller e, as :func:`critical_eccentricity` continues.
    tol : float
        Newton's stopping residual, max |y(2 pi) - y(0)| (rad, L_ref, per rad).
    rtol : float
        DOP853's relative tolerance.
    max_iter : int
        Newton steps at most.
    samples : int
        Points per orbit at which the converged orbit is sampled (slack check, amplitudes).
    max_steps : int
        DOP853 step budget of one orbit's flow.

    Returns
    -------
    PeriodicOrbit
        Shooting that does not converge (no periodic orbit nearby, the iterate tumbles, M - I
        singular at a resonance) returns ``state0 = None`` with the reason in ``message``; a
        converged orbit on which a tether goes slack has ``taut = False``.
    """
    if not isinstance(params, SystemParams):
        params = SystemParams.from_dict(params)
    tol = float(tol)
    if not (math.isfinite(tol) and tol > 0.0):
        raise ValueError(f"tol={tol!r} is outside the allowed range (0, inf)")
    if guess is not None:
        y = np.array(guess, dtype=float).reshape(8)
        if not np.all(np.isfinite(y)):
            raise ValueError(f"guess={guess!r} must be 8 finite numbers")
    if shooting.symmetric(params.as_array()):
        start = np.full((2, 8), np.nan)
        start[0] = equilibrium_state(params.replace(eccentricity=0.0))
        if guess is not None:
            start[1] = y
        return _symmetric_orbit(params, start, tol, rtol, max_iter, samples, max_steps)
    if guess is None:
        y_eq, X = forced_response(params)
        y = y_eq + params.eccentricity * X.real
    nan3 = (math.nan, math.nan, math.nan)
    res = math.inf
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


def _shoot_message(status: int, it: int, res: float) -> str:
    if status == shooting.SINGULAR:
        return "no periodic orbit: the shooting Jacobian is singular (a multiplier at 1: resonance)"
    if status == shooting.NOT_CONVERGED:
        return f"no periodic orbit: Newton did not converge (residual {res:.3g} after {it} steps)"
    if status == shooting.SLACK:
        return f"no taut periodic orbit: shooting iterate {it} went slack"
    why = integrators.STATUS_MESSAGES.get(status, f"status {status}")
    return f"no periodic orbit: shooting iterate {it} stopped ({why})"


def _symmetric_orbit(params, start, tol, rtol, max_iter, samples, max_steps) -> PeriodicOrbit:
    """:func:`periodic_orbit` of a reversible model: half-orbit shooting (:func:`shooting.shoot`),
    then the converged orbit integrated over the whole orbit (DOP853 of the state alone) for the
    residual |y(2 pi) - y(0)|, the strains and the amplitudes."""
    p = params.as_array()
    out = (np.empty(8), np.empty((8, 8)), np.empty((8, 8)), np.empty(len(shooting.INFO_FIELDS)))
    opts = (float(rtol), float(tol), int(max_iter), int(max_steps), 4 * max(1, -(-int(samples) // 8)), 0.0,
            max(float(tol), shooting.VARIATIONAL_BELOW))
    status = int(shooting.shoot(start, p, opts, out))
    it = int(out[3][1])
    nan3 = (math.nan, math.nan, math.nan)
    if status != shooting.OK:
        return PeriodicOrbit(params, None, float(out[3][2]), False, False, it, math.nan, nan3, None,
                             _shoot_message(status, it, float(out[3][2])), method="symmetric")
    y0 = out[0].copy()
    t_eval = np.linspace(0.0, 2.0 * math.pi, samples + 1)
    Y = np.empty((samples + 1, 8))
    stop = np.array([math.pi / 2.0, math.inf, 0.0])
    n_done, st, *_ = integrators.dop853_grid(y0, p, t_eval, (rtol, 1e-3 * rtol, 2 * max_steps), stop, Y)
    if st != integrators.OK:
        why = integrators.STATUS_MESSAGES.get(int(st), f"status {st}")
        return PeriodicOrbit(params, None, math.inf, False, False, it, math.nan, nan3, None,
                             f"no periodic orbit: the converged orbit stopped over a whole orbit ({why})",
                             method="symmetric")
    res = float(np.max(np.abs(Y[-1] - y0)))
    ms = _min_strain(params, Y)
    amp = tuple(float(v) for v in np.degrees(np.max(np.abs(Y[:, :3]), axis=0)))
    taut = ms > 0.0
    msg = "converged" if taut else f"converged, but a tether goes slack on the orbit (min strain {ms:.3g})"
    return PeriodicOrbit(params, y0, res, taut, True, it, ms, amp, out[2].copy(), msg, Y, method="symmetric")


@dataclass(frozen=True)
class Floquet:
    """Result of :func:`floquet`.

    Attributes
    ----------
    multipliers : numpy.ndarray, shape (8,), complex
        Eigenvalues of the monodromy matrix, sorted by modulus (largest first); NaN when there is
        no taut periodic orbit.
    max_modulus : float
        max abs(multiplier).
    stable : bool
        All multipliers on the unit circle within ``tol`` and the orbit taut.
    orbit : PeriodicOrbit
        The periodic orbit.
    tol : float
        The unit-circle tolerance used (:data:`FLOQUET_TOL`).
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
        """Human-readable multi-line summary: the orbit, the verdict and the multipliers."""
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
    """Floquet stability of the forced periodic orbit: the multipliers of its monodromy matrix.

    Stable when the orbit is taut and max abs(multiplier) <= 1 + ``tol``.

    Parameters
    ----------
    params : SystemParams
        The system (``eccentricity`` > 0).
    tol : float
        Unit-circle tolerance (> 0).
    orbit : PeriodicOrbit, optional
        An orbit already found; else :func:`periodic_orbit` finds it.
    tol_newton : float
        Newton tolerance of :func:`periodic_orbit`.
    **kw
        Further keyword arguments of :func:`periodic_orbit`.

    Returns
    -------
    Floquet
        The multipliers and the verdict.
    """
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


#: the charts abandon a shooting iterate once a strain falls below -CHART_SLACK_STOP times the guess's
#: smallest strain (:func:`~twinsat_gym.dynamics.shooting.shoot`): a nearly slack iterate's
#: slack-and-snap motion is what costs most. Measured on class 2 over (e, C), 2000 points: 0.25 is a
#: third faster than 1 with no verdict changed; 0.05 changes 10 of them.
CHART_SLACK_STOP = 0.25
#: batches of fewer rows run on the calling thread (:func:`~twinsat_gym.dynamics.shooting.shoot`
#: row by row; the same results as the threaded :func:`~twinsat_gym.dynamics.shooting.shoot_batch`)
PARALLEL_FROM = 64
#: defaults of :func:`floquet_batch` (the charts): DOP853's tolerance, Newton's residual, steps
BATCH_DEFAULTS = {"rtol": 1e-6, "tol": 1e-5, "max_iter": 8, "max_steps": 10_000, "samples": 32}


def floquet_batch(params, rtol: float = BATCH_DEFAULTS["rtol"], tol: float = BATCH_DEFAULTS["tol"],
                  max_iter: int = BATCH_DEFAULTS["max_iter"], max_steps: int = BATCH_DEFAULTS["max_steps"],
                  samples: int = BATCH_DEFAULTS["samples"], unit_tol: float = FLOQUET_TOL) -> dict:
    """Floquet stability of many parameter sets at once: the compiled half-orbit shooting
    (:func:`twinsat_gym.dynamics.shooting.shoot_batch`) on numba's threads, for the charts.

    An iterate whose tethers go slack by a quarter of the guess's strain is abandoned (a chart wants
    taut orbits; :data:`CHART_SLACK_STOP`), so points without a taut orbit cost little. Rows with
    asymmetric tether geometry go through :func:`floquet` one by one.

    Parameters
    ----------
    params : sequence of SystemParams or dict
        The parameter sets, one row each.
    rtol : float
        DOP853's relative tolerance (absolute 1e-3 rtol). The multipliers are exactly in
        reciprocal pairs at any tolerance (module docstring); the tolerance sets their phase
        error, and so how precisely an instability tongue's edges are placed.
    tol : float
        Newton's stopping residual (rad, L_ref, per rad; above the integration's noise, about
        10 rtol). The monodromy is that of an iterate within ``max(tol, 1e-4)`` of the orbit
        (:data:`~twinsat_gym.dynamics.shooting.VARIATIONAL_BELOW_CHARTS`).
    max_iter : int
        Newton steps at most.
    max_steps : int
        DOP853 steps per quarter orbit.
    samples : int
        Points per half orbit at which the strains are checked (a multiple of 4).
    unit_tol : float
        The unit-circle tolerance of the verdict (:data:`FLOQUET_TOL`).

    Returns
    -------
    dict of numpy.ndarray
        One entry per row: ``stable``, ``exists`` (converged), ``taut``, ``max_modulus``,
        ``growth_rate``, ``min_strain``, ``amplitude_deg`` (max pitch amplitude, deg),
        ``iterations``, ``variational`` (iterations that integrated the variational equations),
        ``fevals`` and ``fevals_variational`` (right-hand-side evaluations of the state alone and
        with the variational equations; these three are 0 for rows done by :func:`floquet`),
        ``status`` (:mod:`~twinsat_gym.dynamics.shooting` codes; -1 for rows done by
        :func:`floquet`) and ``message``.
    """
    ps = [q if isinstance(q, SystemParams) else SystemParams.from_dict(q) for q in params]
    for name, v, lo in (("rtol", rtol, 1e-14), ("tol", tol, 1e-14), ("unit_tol", unit_tol, 0.0)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and lo < v < 1.0):
            raise ValueError(f"{name}={v!r} is outside the allowed range ({lo:g}, 1)")
    for name, v in (("max_iter", max_iter), ("max_steps", max_steps), ("samples", samples)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"{name}={v!r} must be an integer in [1, inf)")
    if samples % shooting.SEGMENTS:
        raise ValueError(f"samples={samples!r} must be a multiple of {shooting.SEGMENTS}")
    n = len(ps)
    P = np.array([q.as_array() for q in ps]).reshape(n, -1)
    sym = np.array([bool(shooting.symmetric(row)) for row in P], dtype=bool)
    idx = np.flatnonzero(sym)
    starts = np.full((idx.size, 2, 8), np.nan)
    for k, i in enumerate(idx):
        starts[k, 0] = equilibrium_state(ps[i].replace(eccentricity=0.0))
    S, PH, MM = np.zeros((idx.size, 8)), np.zeros((idx.size, 8, 8)), np.zeros((idx.size, 8, 8))
    INFO = np.full((idx.size, len(shooting.INFO_FIELDS)), np.nan)
    if idx.size:
        # numba's threads take equal blocks of rows, and a chart's rows cost from 1 to 100 ms in
        # runs along an axis: a fixed shuffle balances the blocks (rows are independent, so the
        # results do not depend on the order)
        opts = (float(rtol), float(tol), int(max_iter), int(max_steps), int(samples), CHART_SLACK_STOP,
                max(float(tol), shooting.VARIATIONAL_BELOW_CHARTS))
        Pi = np.ascontiguousarray(P[idx])
        if idx.size < PARALLEL_FROM:  # the same kernel row by row: no threads to start or compile
            for k in range(idx.size):
                shooting.shoot(starts[k], Pi[k], opts, (S[k], PH[k], MM[k], INFO[k]))
        else:
            order = np.random.default_rng(0).permutation(idx.size)
            out = (S[order], PH[order], MM[order], INFO[order])
            shooting.shoot_batch(starts[order], Pi[order], opts, out)
            for a, b in zip((S, PH, MM, INFO), out, strict=True):
                a[order] = b
    res = {k: np.full(n, np.nan) for k in ("max_modulus", "growth_rate", "min_strain", "amplitude_deg")}
    res.update(stable=np.zeros(n, bool), exists=np.zeros(n, bool), taut=np.zeros(n, bool),
               iterations=np.zeros(n, int), variational=np.zeros(n, int), fevals=np.zeros(n, int),
               fevals_variational=np.zeros(n, int), status=np.full(n, -1), message=np.empty(n, dtype=object))
    ok = INFO[:, 0] == shooting.OK
    if ok.any():
        mods = np.abs(np.linalg.eigvals(MM[ok])).max(axis=1)
    k_ok = 0
    for k, i in enumerate(idx):
        st, it = int(INFO[k, 0]), int(INFO[k, 1])
        res["status"][i], res["iterations"][i], res["variational"][i] = st, it, int(INFO[k, 7])
        res["fevals"][i], res["fevals_variational"][i] = int(INFO[k, 8]), int(INFO[k, 9])
        if st != shooting.OK:
            res["message"][i] = _shoot_message(st, it, float(INFO[k, 2]))
            continue
        mx = float(mods[k_ok])
        k_ok += 1
        ms = float(INFO[k, 3])
        res["exists"][i], res["taut"][i] = True, ms > 0.0
        res["max_modulus"][i], res["growth_rate"][i] = mx, math.log(mx) / (2.0 * math.pi)
        res["min_strain"][i], res["amplitude_deg"][i] = ms, float(np.max(INFO[k, 4:7]))
        res["stable"][i] = bool(ms > 0.0 and mx <= 1.0 + unit_tol)
        res["message"][i] = "converged" if ms > 0.0 else "converged, but a tether goes slack on the orbit"
    for i in np.flatnonzero(~sym):
        f = floquet(ps[i], tol=unit_tol, rtol=rtol, tol_newton=tol, max_iter=max_iter, max_steps=2 * max_steps,
                    samples=2 * samples)
        o = f.orbit
        res["stable"][i], res["exists"][i], res["taut"][i] = f.stable, o.converged, o.taut
        res["max_modulus"][i], res["growth_rate"][i], res["min_strain"][i] = f.max_modulus, f.growth_rate, o.min_strain
        res["amplitude_deg"][i], res["iterations"][i], res["message"][i] = max(o.amplitude_deg), o.iterations, o.message
    return res


def critical_eccentricity(params: SystemParams, bracket=(0.0, 0.1), step: float = 0.0025, rtol: float = 1e-3,
                          tol: float = FLOQUET_TOL) -> float:
    """The largest eccentricity up to which the taut periodic orbit exists and is Floquet-stable.

    By continuation from the low end of ``bracket`` (each orbit the next one's Newton guess), then
    bisection of the first failing step. Raises ``ValueError`` when the low end already fails.

    Parameters
    ----------
    params : SystemParams
        The system (its eccentricity is replaced).
    bracket : (float, float)
        ``(lo, hi)`` with 0 <= lo < hi < 0.9.
    step : float
        Largest continuation step in e (> 0).
    rtol : float
        Relative width of the final bisection bracket.
    tol : float
        Unit-circle tolerance of :func:`floquet`.

    Returns
    -------
    float
        The critical eccentricity; ``hi`` when everything in the bracket is stable.
    """
    lo, hi = (float(bracket[0]), float(bracket[1]))
    if not (0.0 <= lo < hi < 0.9):
        raise ValueError(f"bracket={bracket!r} must satisfy 0 <= lo < hi < 0.9")
    step = float(step)
    if not (math.isfinite(step) and step > 0.0):
        raise ValueError(f"step={step!r} is outside the allowed range (0, inf)")

    def check(e, guess):
        f = floquet(params.replace(eccentricity=e), tol=tol, guess=guess)
        return f.stable, f.orbit.state0

    return shooting.first_loss(check, lo, hi, step, rtol,
                               f"eccentricity={lo:g} (the bracket's low end) has no stable taut periodic orbit")


__all__ = ["BATCH_DEFAULTS", "CHART_SLACK_STOP", "FLOQUET_TOL", "Floquet", "PeriodicOrbit", "critical_eccentricity",
           "floquet", "floquet_batch", "forced_response", "periodic_orbit"]
