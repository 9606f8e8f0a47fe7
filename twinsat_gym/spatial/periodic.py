"""Floquet stability of the spatial model on an elliptic orbit (``docs/three-axis.md``).

On an orbit of eccentricity e > 0 the equations depend on the true anomaly nu with period 2 pi and
the circular equilibrium is not a solution; the steady state is the forced 2 pi-periodic orbit.
:func:`periodic_orbit` finds it by Newton shooting on the period map P(y0) = y(2 pi; y0) of the
compiled spatial DOP853 (:mod:`twinsat_gym.spatial.integrate`), from the linear forced solution
y_eq + e Re[X exp(i nu)] as the first guess (as the planar
:func:`twinsat_gym.analysis.periodic_orbit`). The monodromy matrix M = dP/dy0 is built column by
column from central differences of the flow. For geometries symmetric about the orbit plane (the
paper's, radial offsets) the orbit stays in the planar subspace, where M is block diagonal: the
planar block is that of the planar model, the out-of-plane block holds roll, yaw and the line's
out-of-plane swing.

The system is conservative, so the multipliers (eigenvalues of M) come in reciprocal pairs and a
stable orbit has them all on the unit circle; the central differences leave them within about
1e-7 of it, hence the tolerance :data:`FLOQUET_TOL`.

Units: dimensionless; nu in rad from perigee, rates d/dnu.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..dynamics import shooting
from ..validation import check_real
from . import integrate
from .model import NQ, NSTATE, derivative, equilibrium, jacobian, tether_state
from .params import P_E, P_L0, SpatialParams, as_spatial

#: tolerance on max |multiplier| - 1 below which the orbit counts as stable (on the unit circle)
FLOQUET_TOL = 1e-5
#: relative step of the central differences of the flow (times max(1, |y_k|))
DIFF_STEP = 1e-6
#: equal DOP853 steps per orbit of the flow (step 2 pi / STEPS; the tethers' axial mode, ~126 per
#: orbit for C = 1e4, is resolved with ~24 steps per period)
STEPS = 3000
#: state indices of the planar subspace (alpha1, alpha2, beta, l and their rates) ...
PLANAR_STATE = (0, 1, 2, 3, 9, 10, 11, 12)
#: ... and of the out-of-plane one (roll1, yaw1, roll2, yaw2, gamma and their rates)
OUT_OF_PLANE_STATE = (4, 5, 6, 7, 8, 13, 14, 15, 16, 17)


def _flow(p, y0, steps, samples=1):
    """The state over one orbit from ``y0`` at perigee by ``steps`` equal DOP853 steps (a smooth map
    of y0, so that its central differences are accurate): (Y (samples + 1, 18), status)."""
    t_eval = np.linspace(0.0, 2.0 * math.pi, steps + 1)
    Y = np.empty((steps + 1, NSTATE))
    # a loose tolerance: every step is accepted and clamped onto the grid (a fixed-step method)
    n_done, status, _ = integrate.dop853_grid(np.ascontiguousarray(y0, dtype=float), p, t_eval, (1e-3, 1e-6, 4 * steps),
                                              np.array([0.0, math.pi / 2 - 0.05]), Y)
    if status != integrate.OK:
        return Y[:n_done], int(status)
    return Y[::steps // samples] if steps % samples == 0 else Y[[0, -1]], 0


def monodromy(params, y0, steps: int = STEPS, step: float = DIFF_STEP) -> np.ndarray:
    """The monodromy matrix dy(2 pi)/dy(0) of the spatial model at a state at perigee.

    Parameters
    ----------
    params : SpatialParams or SystemParams
        The system (its eccentricity sets the orbit).
    y0 : (18,) array-like
        The state at nu = 0 (coordinates then rates d/dnu; rad, L_ref).
    steps : int
        Equal DOP853 steps over the orbit.
    step : float
        Relative step of the central differences.

    Returns
    -------
    (18, 18) ndarray
        Column k is (y(2 pi; y0 + d e_k) - y(2 pi; y0 - d e_k)) / (2 d), d = step max(1, |y0_k|);
        accurate to about 1e-6 on a stable orbit, less on a strongly unstable one (where the
        perturbations grow into the nonlinear range).

    Raises
    ------
    ValueError
        When a perturbed run does not complete the orbit.
    """
    p = as_spatial(params).as_array()
    y0 = np.asarray(y0, dtype=float)
    Mo = np.empty((NSTATE, NSTATE))
    for k in range(NSTATE):
        d = step * max(1.0, abs(y0[k]))
        ends = []
        for s in (1.0, -1.0):
            y = y0.copy()
            y[k] += s * d
            Y, st = _flow(p, y, steps)
            if st != integrate.OK:
                raise ValueError(f"y0: the orbit from the perturbed state stopped ({integrate.STATUS_MESSAGES[st]})")
            ends.append(Y[-1])
        Mo[:, k] = (ends[0] - ends[1]) / (2.0 * d)
    return Mo


def forced_response(params) -> tuple:
    """The linear forced solution y(nu) = y_eq + e Re[X exp(i nu)] + O(e^2) of the spatial model.

    Parameters
    ----------
    params : SpatialParams or SystemParams
        The system.

    Returns
    -------
    y_eq : (18,) ndarray
        The circular equilibrium at rest.
    X : (18,) complex ndarray
        The amplitude per unit eccentricity: (iI - A) X = b_c - i b_s with A the circular Jacobian and
        b_c cos nu + b_s sin nu = df/de at (y_eq, e = 0) (central differences in e).

    Raises
    ------
    ValueError
        At a resonance (a circular frequency at 1 per orbit).
    """
    sp = as_spatial(params)
    p = sp.as_array()
    p[P_E] = 0.0
    y = np.zeros(NSTATE)
    y[:NQ] = equilibrium(sp)
    de = 1e-6
    b = []
    for nu in (0.0, 0.5 * math.pi):
        pp, pm = p.copy(), p.copy()
        pp[P_E], pm[P_E] = de, -de
        b.append((derivative(nu, y, pp) - derivative(nu, y, pm)) / (2.0 * de))
    A = jacobian(sp.replace(planar=sp.planar.replace(eccentricity=0.0)), y)
    lhs = 1j * np.eye(NSTATE) - A
    if np.linalg.cond(lhs) > 1e12:
        raise ValueError("params: the linear forced response is resonant (a circular frequency at 1 per orbit)")
    return y, np.linalg.solve(lhs, b[0] - 1j * b[1])


@dataclass(frozen=True)
class SpatialFloquet:
    """Result of :func:`floquet`: the forced periodic orbit and its Floquet multipliers.

    Attributes
    ----------
    params : SpatialParams
        The system.
    state0 : (18,) ndarray or None
        The periodic orbit's state at perigee (None when shooting failed).
    converged : bool
        Newton met its tolerance.
    taut : bool
        All four tethers stay taut over the orbit (sampled).
    residual : float
        max |y(2 pi) - y(0)| of the last iterate (rad, L_ref, per rad).
    monodromy : (18, 18) ndarray or None
        The monodromy matrix at ``state0``.
    multipliers : (18,) complex ndarray
        Its eigenvalues, largest modulus first (NaN on failure).
    max_modulus : float
        max |multiplier|.
    stable : bool
        Converged, taut and ``max_modulus <= 1 + tol``.
    planar_max_modulus, out_of_plane_max_modulus : float
        max |multiplier| of the planar and out-of-plane blocks of M (meaningful when the orbit is
        planar, :attr:`planar_orbit`).
    planar_orbit : bool
        The orbit lies in the planar subspace (its out-of-plane state is zero).
    message : str
        ``"converged"`` or the reason for failure.
    trajectory : (samples + 1, 18) ndarray or None
        The orbit over nu in [0, 2 pi].
    """

    params: SpatialParams
    state0: np.ndarray | None
    converged: bool
    taut: bool
    residual: float
    monodromy: np.ndarray | None = field(repr=False)
    multipliers: np.ndarray
    max_modulus: float
    stable: bool
    planar_max_modulus: float
    out_of_plane_max_modulus: float
    planar_orbit: bool
    message: str
    trajectory: np.ndarray | None = field(default=None, repr=False)

    def block_multipliers(self, block: str) -> np.ndarray:
        """The eigenvalues of one block of the monodromy matrix.

        Parameters
        ----------
        block : str
            ``"planar"`` (alpha1, alpha2, beta, l and rates, in that order: the planar model's state)
            or ``"out_of_plane"``.

        Returns
        -------
        complex ndarray
            Largest modulus first.
        """
        idx = {"planar": PLANAR_STATE, "out_of_plane": OUT_OF_PLANE_STATE}.get(block)
        if idx is None:
            raise ValueError(f"block={block!r} is not one of ('planar', 'out_of_plane')")
        if self.monodromy is None:
            return np.full(len(idx), complex(math.nan, math.nan))
        mu = np.linalg.eigvals(self.monodromy[np.ix_(idx, idx)])
        return mu[np.argsort(-np.abs(mu), kind="stable")]


def floquet(params, guess=None, tol: float = FLOQUET_TOL, newton_tol: float = 1e-10, steps: int = STEPS,
            max_iter: int = 12, samples: int = 100, newton_matrix=None) -> SpatialFloquet:
    """The forced periodic orbit of the spatial model and its Floquet multipliers.

    Parameters
    ----------
    params : SpatialParams or SystemParams
        The system; ``planar.eccentricity`` in [0, 0.9) (at e = 0 the orbit is the equilibrium and
        the multipliers are exp(2 pi lambda_k) of its eigenvalues).
    guess : (18,) array-like or None
        First state at perigee; None: the linear forced solution (:func:`forced_response`).
    tol : float
        Unit-circle tolerance of the verdict (> 0).
    newton_tol : float
        Newton's stopping residual max |y(2 pi) - y(0)| (rad, L_ref, per rad).
    steps : int
        Equal DOP853 steps per orbit (a divisor ``samples`` of it gives the strain check's points).
    max_iter : int
        Newton steps at most.
    samples : int
        Points of the orbit at which the tethers' strains are checked (a divisor of ``steps``).
    newton_matrix : (18, 18) array-like or None
        The monodromy used for Newton's steps (a chord method: e.g. a nearby orbit's); None: the
        monodromy at the first iterate.

    Returns
    -------
    SpatialFloquet
    """
    sp = as_spatial(params)
    tol = check_real("tol", tol, lo=0.0)
    newton_tol = check_real("newton_tol", newton_tol, lo=0.0)
    for name, v in (("steps", steps), ("max_iter", max_iter), ("samples", samples)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"{name}={v!r} must be an integer in [1, inf)")
    if steps % samples:
        raise ValueError(f"samples={samples!r} must divide steps={steps!r}")
    p = sp.as_array()
    nan = np.full(NSTATE, complex(math.nan, math.nan))

    def fail(res, msg):
        return SpatialFloquet(sp, None, False, False, res, None, nan, math.nan, False, math.nan, math.nan, False, msg)

    if guess is None:
        y_eq, X = forced_response(sp)
        y = y_eq + sp.planar.eccentricity * X.real
    else:
        y = np.array(guess, dtype=float)
        if y.shape != (NSTATE,) or not np.all(np.isfinite(y)):
            raise ValueError(f"guess: expected {NSTATE} finite values, got shape {y.shape}")
    chord = None if newton_matrix is None else np.asarray(newton_matrix, dtype=float) - np.eye(NSTATE)
    res = math.inf
    for it in range(max_iter + 1):
        Y, st = _flow(p, y, steps)
        if st != integrate.OK:
            return fail(res, f"no periodic orbit: shooting iterate {it} stopped ({integrate.STATUS_MESSAGES[st]})")
        F = Y[-1] - y
        res = float(np.max(np.abs(F)))
        if res <= newton_tol:
            break
        if it == max_iter:
            return fail(res, f"no periodic orbit: Newton did not converge in {max_iter} steps (residual {res:.3g})")
        try:
            if chord is None:
                chord = monodromy(sp, y, steps) - np.eye(NSTATE)
            dy = np.linalg.solve(chord, -F)
        except (ValueError, np.linalg.LinAlgError) as exc:
            return fail(res, f"no periodic orbit: {exc}")
        big = float(np.max(np.abs(dy)))
        y = y + (dy if big <= 0.2 else dy * (0.2 / big))
    try:
        Mo = monodromy(sp, y, steps)
    except ValueError as exc:
        return fail(res, f"no periodic orbit: {exc}")
    Y, _ = _flow(p, y, steps, samples)
    lij, lam = np.empty(4), np.empty(4)
    l0 = p[P_L0:P_E]
    strain = math.inf
    for row in Y:
        tether_state(row, p, lij, lam)
        strain = min(strain, float(np.min(lij / l0 - 1.0)))
    taut = strain > 0.0
    mu = np.linalg.eigvals(Mo)
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    mx = float(np.max(np.abs(mu)))
    planar = bool(np.max(np.abs(Y[:, list(OUT_OF_PLANE_STATE)])) == 0.0)
    blk = [float(np.max(np.abs(np.linalg.eigvals(Mo[np.ix_(ix, ix)])))) for ix in (PLANAR_STATE, OUT_OF_PLANE_STATE)]
    msg = "converged" if taut else f"converged, but a tether goes slack on the orbit (min strain {strain:.3g})"
    return SpatialFloquet(sp, y, True, taut, res, Mo, mu, mx, bool(taut and mx <= 1.0 + tol), blk[0], blk[1],
                          planar, msg, Y)


def critical_eccentricity(params, bracket=(0.0, 0.1), step: float = 0.005, rtol: float = 1e-2,
                          tol: float = FLOQUET_TOL) -> float:
    """The largest eccentricity up to which the spatial periodic orbit exists, is taut and is
    Floquet-stable, by continuation in e (each orbit the next one's guess) and bisection.

    Parameters
    ----------
    params : SpatialParams or SystemParams
        The system (its eccentricity is replaced).
    bracket : (float, float)
        (lo, hi) with 0 <= lo < hi < 0.9; lo must be stable.
    step : float
        Largest continuation step in e (> 0).
    rtol : float
        Relative width of the final bisection bracket.
    tol : float
        Unit-circle tolerance of :func:`floquet`.

    Returns
    -------
    float
        The midpoint of the final bracket; ``hi`` when the whole bracket is stable.

    Raises
    ------
    ValueError
        When the low end is not stable.
    """
    sp = as_spatial(params)
    lo, hi = float(bracket[0]), float(bracket[1])
    if not (0.0 <= lo < hi < 0.9):
        raise ValueError(f"bracket={bracket!r} must satisfy 0 <= lo < hi < 0.9")
    step = check_real("step", step, lo=0.0)

    chord = [None]

    def at(e, guess):
        f = floquet(sp.replace(planar=sp.planar.replace(eccentricity=e)), guess=guess, tol=tol,
                    newton_matrix=chord[0])
        if f.monodromy is not None:
            chord[0] = f.monodromy
        return f.stable, f.state0

    return shooting.first_loss(at, lo, hi, step, rtol, f"bracket={bracket!r}: eccentricity {lo:g} (the low end) "
                               "has no stable taut periodic orbit")


__all__ = ["DIFF_STEP", "FLOQUET_TOL", "OUT_OF_PLANE_STATE", "PLANAR_STATE", "SpatialFloquet", "critical_eccentricity",
           "floquet", "forced_response", "monodromy"]
