"""Three-axis stability with margins: the spectral margin of the spatial equilibrium, stability maps
over inertias and attachment geometries, and critical attachment offsets (``docs/three-axis.md``).

**The margin.** On the circular orbit the passive system is conservative: its linearization
M q'' + G q' + K q = 0 (M the mass matrix, G gyroscopic, K the Hessian of the effective potential)
conserves the quadratic Jacobi integral E = 1/2 q'^T M q' + 1/2 q^T K q. It is *unstable* when an
eigenvalue has a positive real part; the margin is then minus the largest real part (the growth
rate, per rad of orbit angle). It is *stable* when all eigenvalues are on the imaginary axis; a
small change of the parameters moves them along the axis, and stability is lost only when a
frequency reaches zero (divergence) or two modes of opposite Krein signature (the sign of a mode's
energy E) collide (flutter, Krein's theorem). The margin of a stable equilibrium is the spectral
distance to the nearest such event, in units of the orbit rate:

    margin = min( min_k omega_k , min over pairs of opposite signature |omega_a - omega_b| ).

When K is positive definite every mode has positive energy, no collision can destabilize, and the
equilibrium is an energy minimum (Lagrange-Dirichlet): stable also with dissipation. When K is
indefinite a stable equilibrium is *gyroscopically* stabilized, which dissipation destroys
(Kelvin-Tait-Chetaev); :attr:`StabilityPoint.definite` tells the two apart.

Units: dimensionless; frequencies and growth rates per rad of orbit angle (units of the orbit rate),
attachment offsets in L_ref.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..validation import check_real
from .linear import STABILITY_TOL, radial_attachments
from .model import COORDINATES, NQ, NSTATE, energy, equilibrium, jacobian, tether_state
from .params import SpatialParams, as_spatial, planar_attachments

#: names accepted as map axes by :func:`with_value` besides the scalar fields of SystemParams
GEOMETRY_AXES = ("h", "w")
INERTIA_AXES = ("k1", "k3", "jz", "Ir", "jz1", "jz2", "Ir1", "Ir2")
PLANAR_AXES = ("C", "f", "g", "a_hat", "lt0")
AXES = GEOMETRY_AXES + INERTIA_AXES + PLANAR_AXES


@dataclass(frozen=True)
class StabilityPoint:
    """Linear stability of one spatial equilibrium, with its margin (module docstring).

    Attributes
    ----------
    stable : bool
        All eigenvalues within :data:`~twinsat_gym.spatial.linear.STABILITY_TOL` of the imaginary axis.
    growth : float
        Largest real part of the eigenvalues, per rad of orbit angle.
    margin : float
        Signed spectral margin, units of the orbit rate: the distance to the nearest divergence or
        opposite-signature collision when stable (>= 0), minus ``growth`` when unstable (< 0).
    definite : bool
        The stiffness K is positive definite (an energy minimum: stable with dissipation too).
    mode : str
        Stable: the coordinate dominating the mode that sets the margin; unstable: that of the fastest
        growing mode.
    frequencies : numpy.ndarray
        Stable: omega_k = Im lambda_k > 0 of every mode, units of the orbit rate, increasing; unstable:
        the same for the modes on the imaginary axis.
    signature : numpy.ndarray
        Krein signature (+1 or -1: the sign of the mode's energy) of each of ``frequencies``.
    taut : bool
        All four tethers are stretched at the equilibrium (a slack one gives no stiffness: with
        unequal attachment distances and equal unstretched lengths the shorter pair can go slack).
    """

    stable: bool
    growth: float
    margin: float
    definite: bool
    mode: str
    frequencies: np.ndarray
    signature: np.ndarray
    taut: bool = True


def mass_matrix(params) -> np.ndarray:
    """The mass matrix M(q_e) of the spatial model at its equilibrium.

    Parameters
    ----------
    params : SpatialParams or SystemParams
        The system.

    Returns
    -------
    (9, 9) ndarray
        M in units of Ix1 (angles) and Ix1/L_ref^2 (l), from the exactly quadratic kinetic part of the
        compiled energy function (polarization over unit rates).
    """
    sp = as_spatial(params)
    p = sp.as_array()
    p[-1] = 0.0
    y = np.zeros(NSTATE)
    y[:NQ] = equilibrium(sp)
    e0 = energy(0.0, y, p)
    single = np.empty(NQ)
    for i in range(NQ):
        yi = y.copy()
        yi[NQ + i] = 1.0
        single[i] = energy(0.0, yi, p) - e0
    M = np.diag(2.0 * single)
    for i in range(NQ):
        for j in range(i + 1, NQ):
            yij = y.copy()
            yij[NQ + i] = 1.0
            yij[NQ + j] = 1.0
            M[i, j] = M[j, i] = energy(0.0, yij, p) - e0 - single[i] - single[j]
    return M


def stiffness(params, J=None) -> np.ndarray:
    """The stiffness matrix K of the linearization M q'' + G q' + K q = 0 at the equilibrium: the
    Hessian of the effective potential (tethers, gravity gradient, centrifugal).

    Parameters
    ----------
    params : SpatialParams or SystemParams
        The system.
    J : (18, 18) array-like or None
        The Jacobian at the equilibrium (None: :func:`~twinsat_gym.spatial.model.jacobian`).

    Returns
    -------
    (9, 9) ndarray
        K = -M A_qq (A_qq the Jacobian's acceleration-by-coordinate block), symmetrized; units of
        Ix1 Omega^2 per rad^2 (L_ref^2 for l).
    """
    sp = as_spatial(params)
    if J is None:
        J = jacobian(sp)
    K = -mass_matrix(sp) @ np.asarray(J)[NQ:, :NQ]
    return 0.5 * (K + K.T)


def stability_margin(params, tol: float = STABILITY_TOL) -> StabilityPoint:
    """Linear stability of the spatial equilibrium on the circular orbit and its spectral margin.

    Parameters
    ----------
    params : SpatialParams or SystemParams
        The system (its eccentricity is not read).
    tol : float
        Largest real part counted as zero, per rad (> 0).

    Returns
    -------
    StabilityPoint
        The verdict, the growth rate, the signed margin and the named mode (module docstring).
    """
    tol = check_real("tol", tol, lo=0.0)
    sp = as_spatial(params)
    y = np.zeros(NSTATE)
    y[:NQ] = equilibrium(sp)
    lij, lam = np.empty(4), np.empty(4)
    tether_state(y, sp.as_array(), lij, lam)
    taut = bool(np.all(lam > 0.0))
    J = jacobian(sp, y)
    M = mass_matrix(sp)
    K = -M @ J[NQ:, :NQ]
    K = 0.5 * (K + K.T)
    w, V = np.linalg.eig(J)
    dom = [COORDINATES[int(np.argmax(np.abs(V[:NQ, i])))] for i in range(w.size)]
    growth = float(np.max(w.real))
    definite = bool(np.min(np.linalg.eigvalsh(K)) > 0.0)
    on_axis = [i for i in range(w.size) if abs(w[i].real) <= tol and w[i].imag >= 0.0]
    # a conjugate pair counts once; a pair on the real axis at 0 (a neutral direction) has omega = 0
    freqs, sig, names = [], [], []
    seen_zero = False
    for i in on_axis:
        if w[i].imag <= tol:
            if seen_zero:
                continue
            seen_zero = True
        v = V[:, i]
        en = float(np.real(np.conj(v[:NQ]) @ K @ v[:NQ] + np.conj(v[NQ:]) @ M @ v[NQ:]))
        freqs.append(float(w[i].imag))
        sig.append(1.0 if en >= 0.0 else -1.0)
        names.append(dom[i])
    order = np.argsort(freqs, kind="stable")
    freqs = np.array(freqs)[order]
    sig = np.array(sig)[order]
    names = [names[i] for i in order]
    if growth > tol:
        i = int(np.argmax(w.real))
        return StabilityPoint(False, growth, -growth, definite, dom[i], freqs, sig, taut)
    k_best = 0
    margin = float(freqs[0]) if freqs.size else 0.0
    for a in range(freqs.size):
        for b in range(a + 1, freqs.size):
            if sig[a] != sig[b] and freqs[b] - freqs[a] < margin:
                margin = float(freqs[b] - freqs[a])
                k_best = a if sig[a] < 0 else b
    return StabilityPoint(True, growth, margin, definite, names[k_best] if names else "", freqs, sig, taut)


def cross_track_attachments(params, w: float, h: float = 0.0, along: bool = True) -> SpatialParams:
    """Attachment points moved along the cross-track (pitch, orbit-normal) axis: each satellite's pair
    turned out of the orbit plane, kept symmetric about its centre of mass.

    Parameters
    ----------
    params : SystemParams or SpatialParams
        The system (its offsets a_ij and inertia ratios are kept; attachment vectors are replaced).
    w : float
        Cross-track offset of the points, L_ref.
    h : float
        Radial offset towards the other satellite, as for
        :func:`~twinsat_gym.spatial.linear.radial_attachments`, L_ref.
    along : bool
        Keep the along-track components sigma_j a_ij (True) or drop them (False: each pair lies across
        track).

    Returns
    -------
    SpatialParams
        With d_1j = (sigma_j w, h, sigma_j a_1j) and d_2j = (-sigma_j w, -h, -sigma_j a_2j)
        (sigma_1 = -1, sigma_2 = +1): the second pair is the first mirrored through the midpoint of
        S1-S2, so the upright equilibrium is kept. At w = 0 the radial geometry.
    """
    w = check_real("w", w)
    h = check_real("h", h)
    sp = as_spatial(params)
    d = planar_attachments(sp.planar)
    if not along:
        d[:, 2] = 0.0
    for j, s in enumerate((-1.0, 1.0)):
        d[j, 0] = s * w
        d[2 + j, 0] = -s * w
    d[:2, 1] = h
    d[2:, 1] = -h
    return SpatialParams(sp.planar, jz1=sp.jz1, jz2=sp.jz2, attachments=d)


def classical_inertia(k1: float, k3: float) -> tuple:
    """The inertia ratios of a satellite with the classical gravity-gradient parameters k1, k3.

    Parameters
    ----------
    k1, k3 : float
        k1 = (Ix - Iy)/Iz and k3 = (Ix - Iz)/Iy (x pitch, y local vertical, z along track), in (-1, 1).

    Returns
    -------
    (float, float)
        (Ir, jz) for :class:`SpatialParams`: jy = (1 - k1)/(1 - k1 k3), jz = (1 - k3)/(1 - k1 k3),
        Ir = jy - jz.
    """
    k1 = check_real("k1", k1, lo=-1.0, hi=1.0)
    k3 = check_real("k3", k3, lo=-1.0, hi=1.0)
    den = 1.0 - k1 * k3
    jy, jz = (1.0 - k1) / den, (1.0 - k3) / den
    return jy - jz, jz


def with_value(params, name: str, value: float, along: bool | None = None) -> SpatialParams:
    """A copy of the system with one map parameter set.

    Parameters
    ----------
    params : SpatialParams or SystemParams
        The system. Geometry axes replace the attachment vectors by
        :func:`cross_track_attachments` with the current h and w (read back from them).
    name : str
        One of :data:`AXES`: ``h`` (radial offset, L_ref), ``w`` (cross-track offset, L_ref),
        ``k1``/``k3`` (both satellites' classical inertia parameter, the other kept),
        ``jz``/``Ir`` (both satellites' roll ratio / mass distribution), ``jz1``, ``jz2``, ``Ir1``,
        ``Ir2``, or a planar field ``C``, ``f``, ``g``, ``a_hat``, ``lt0``.
    value : float
        The value, in the parameter's units.
    along : bool or None
        For the geometry axes: keep the along-track components of the pairs (True) or not (False),
        as :func:`cross_track_attachments`; None: True unless the attachment vectors have no
        along-track component while some other one is nonzero.

    Returns
    -------
    SpatialParams

    Raises
    ------
    ValueError
        For an unknown name, or a value outside the parameter's range (e.g. inertias that are not a
        rigid body's).
    """
    if name not in AXES:
        raise ValueError(f"name={name!r} is not one of {AXES}")
    value = check_real(name, value)
    sp = as_spatial(params)
    d = sp.d
    h, w = float(d[1, 1]), float(d[1, 0])
    if along is None:
        along = bool(np.any(d[:, 2] != 0.0)) or not np.any(d[:, :2] != 0.0)
    pl, jz1, jz2 = sp.planar, sp.jz1, sp.jz2
    if name in ("h", "w"):
        h, w = (value, w) if name == "h" else (h, value)
        return cross_track_attachments(sp, w, h, along=along)
    if name in PLANAR_AXES:
        pl = pl.replace(**{name: value})
    elif name in ("k1", "k3"):
        k = [(1.0 - sp.jy1) / jz1, (1.0 - jz1) / sp.jy1]
        k[0 if name == "k1" else 1] = value
        Ir, jz = classical_inertia(*k)
        pl, jz1, jz2 = pl.replace(Ir1=Ir, Ir2=Ir), jz, jz
    elif name == "jz":
        jz1 = jz2 = value
    elif name == "Ir":
        pl = pl.replace(Ir1=value, Ir2=value)
    elif name in ("jz1", "jz2"):
        jz1, jz2 = (value, jz2) if name == "jz1" else (jz1, value)
    else:
        pl = pl.replace(**{name: value})
    out = SpatialParams(pl, jz1=jz1, jz2=jz2)
    if sp.attachments is None:
        return out
    if name == "a_hat":  # the offsets changed: rebuild the geometry from h and w
        return cross_track_attachments(out, w, h, along=along)
    return SpatialParams(pl, jz1=jz1, jz2=jz2, attachments=sp.attachments)


@dataclass(frozen=True)
class StabilityMap:
    """Result of :func:`stability_map`: the verdict and margin on a grid of two parameters.

    Attributes
    ----------
    x_name, y_name : str
        The axes' parameters (:data:`AXES`).
    x : (nx,) ndarray
        Values along x.
    y : (ny,) ndarray
        Values along y.
    valid : (ny, nx) bool ndarray
        False where the parameters are not a valid system (no rigid body, no taut equilibrium).
    stable : (ny, nx) bool ndarray
        Linearly stable in all three axes.
    definite : (ny, nx) bool ndarray
        Energy minimum (K positive definite).
    growth : (ny, nx) ndarray
        Largest real part of the eigenvalues, per rad (NaN where not valid).
    margin : (ny, nx) ndarray
        Signed spectral margin of :class:`StabilityPoint`, units of the orbit rate (NaN where not valid).
    mode : (ny, nx) object ndarray
        The named coordinate of :attr:`StabilityPoint.mode` ("" where not valid).
    params : SpatialParams
        The system the other parameters come from.
    taut : (ny, nx) bool ndarray
        All tethers stretched at the equilibrium (:attr:`StabilityPoint.taut`).
    """

    x_name: str
    y_name: str
    x: np.ndarray
    y: np.ndarray
    valid: np.ndarray
    stable: np.ndarray
    definite: np.ndarray
    growth: np.ndarray
    margin: np.ndarray
    mode: np.ndarray
    params: SpatialParams
    taut: np.ndarray | None = None

    def boundary_distance(self, axis: str) -> np.ndarray:
        """Distance along one axis to the nearest grid point of the opposite verdict.

        Parameters
        ----------
        axis : str
            ``"x"`` or ``"y"``.

        Returns
        -------
        (ny, nx) ndarray
            In the axis parameter's units; inf where the whole row (column) has one verdict, NaN
            where not valid.
        """
        if axis not in ("x", "y"):
            raise ValueError(f"axis={axis!r} is not one of ('x', 'y')")
        st = self.stable if axis == "x" else self.stable.T
        ok = self.valid if axis == "x" else self.valid.T
        v = self.x if axis == "x" else self.y
        out = np.full(st.shape, np.inf)
        for r in range(st.shape[0]):
            for c in range(st.shape[1]):
                if not ok[r, c]:
                    out[r, c] = np.nan
                    continue
                other = np.flatnonzero(ok[r] & (st[r] != st[r, c]))
                if other.size:
                    out[r, c] = float(np.min(np.abs(v[other] - v[c])))
        return out if axis == "x" else out.T

    def rows(self) -> list:
        """The map as records, for a CSV.

        Returns
        -------
        list of dict
            One per grid point: the two parameters, ``valid``, ``stable``, ``definite``, ``growth``,
            ``margin``, ``mode`` and ``taut``.
        """
        out = []
        for iy in range(self.y.size):
            for ix in range(self.x.size):
                out.append({self.x_name: float(self.x[ix]), self.y_name: float(self.y[iy]),
                            "valid": bool(self.valid[iy, ix]), "stable": bool(self.stable[iy, ix]),
                            "definite": bool(self.definite[iy, ix]), "growth": float(self.growth[iy, ix]),
                            "margin": float(self.margin[iy, ix]), "mode": str(self.mode[iy, ix]),
                            "taut": bool(self.taut[iy, ix]) if self.taut is not None else True})
        return out


def stability_map(params, x: tuple, y: tuple, tol: float = STABILITY_TOL, along: bool | None = None,
                  progress: bool = False) -> StabilityMap:
    """Three-axis linear stability and its margin over a grid of two parameters.

    Parameters
    ----------
    params : SpatialParams or SystemParams
        The system the other parameters come from.
    x, y : (str, array-like)
        Each axis as (name, values): a name of :data:`AXES` (see :func:`with_value`) and its values
        in the parameter's units. The y parameter is set after the x one.
    tol : float
        Largest real part counted as zero, per rad.
    along : bool or None
        For the geometry axes: as :func:`with_value`.
    progress : bool
        Show a progress bar (one tick per row).

    Returns
    -------
    StabilityMap
    """
    for label, ax in (("x", x), ("y", y)):
        if not (isinstance(ax, (tuple, list)) and len(ax) == 2 and isinstance(ax[0], str)):
            raise ValueError(f"{label}={ax!r} must be a pair (name, values)")
    (x_name, xv), (y_name, yv) = x, y
    for nm in (x_name, y_name):
        if nm not in AXES:
            raise ValueError(f"axis name={nm!r} is not one of {AXES}")
    xs = np.asarray(xv, dtype=float).ravel()
    ys = np.asarray(yv, dtype=float).ravel()
    for label, v in (("x", xs), ("y", ys)):
        if v.size == 0 or not np.all(np.isfinite(v)):
            raise ValueError(f"{label}: the values must be finite and at least one, got {v!r}")
    sp = as_spatial(params)
    shape = (ys.size, xs.size)
    valid, stable, definite, taut = (np.zeros(shape, bool) for _ in range(4))
    growth, margin = np.full(shape, np.nan), np.full(shape, np.nan)
    mode = np.full(shape, "", dtype=object)
    rows = range(ys.size)
    if progress:
        from tqdm import tqdm

        rows = tqdm(rows, desc=f"stability map {x_name} x {y_name}", unit="row")
    for iy in rows:
        for ix in range(xs.size):
            try:
                q = with_value(with_value(sp, x_name, xs[ix], along), y_name, ys[iy], along)
                pt = stability_margin(q, tol)
            except ValueError:
                continue
            valid[iy, ix], stable[iy, ix], definite[iy, ix] = True, pt.stable, pt.definite
            growth[iy, ix], margin[iy, ix], mode[iy, ix], taut[iy, ix] = pt.growth, pt.margin, pt.mode, pt.taut
    return StabilityMap(x_name, y_name, xs, ys, valid, stable, definite, growth, margin, mode, sp, taut)


def _lowest_stable(make, lo: float, hi: float, tol: float, name: str) -> float:
    """Bisection for the smallest value in [lo, hi] above which ``make(value)`` is stable."""
    if not stability_margin(make(hi)).stable:
        raise ValueError(f"{name}_max={hi:g}: the equilibrium is not stable there; no stabilizing {name} "
                         f"in [{lo:g}, {hi:g}]")
    if stability_margin(make(lo)).stable:
        return lo
    return _bisect(make, lo, hi, tol)


def _bisect(make, lo: float, hi: float, tol: float) -> float:
    """Bisection of a change of verdict between ``lo`` and ``hi``; returns the end of the final
    bracket on the stable side."""
    s_lo = stability_margin(make(lo)).stable
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if stability_margin(make(mid)).stable == s_lo:
            lo = mid
        else:
            hi = mid
    return lo if s_lo else hi


def critical_cross_track_offset(params, h: float = 0.0, w_max: float | None = None, tol: float = 1e-6,
                                along: bool = True) -> float:
    """The cross-track offset w (:func:`cross_track_attachments`, at a radial offset h) where the
    three-axis verdict changes, by bisection on [0, w_max].

    Parameters
    ----------
    params : SystemParams or SpatialParams
        The system.
    h : float
        Radial offset of the points, L_ref.
    w_max : float or None
        Upper end of the search, L_ref; None: half the shortest unstretched tether length.
    tol : float
        Width of the final bracket, L_ref.
    along : bool
        Keep the pairs' along-track components, as :func:`cross_track_attachments`.

    Returns
    -------
    float
        w_cr in L_ref: when w = 0 is stable and ``w_max`` is not, the largest stable offset (the
        tolerance of the geometry to cross-track offsets); when w = 0 is unstable and ``w_max``
        stable, the smallest stabilizing one.

    Raises
    ------
    ValueError
        When w = 0 and ``w_max`` have the same verdict.
    """
    sp = as_spatial(params)
    if w_max is None:
        w_max = 0.5 * float(np.min(sp.planar.l0))
    w_max = check_real("w_max", w_max, lo=0.0)
    tol = check_real("tol", tol, lo=0.0)

    def make(w):
        return cross_track_attachments(sp, w, h, along=along)

    s0, s1 = stability_margin(make(0.0)).stable, stability_margin(make(w_max)).stable
    if s0 == s1:
        raise ValueError(f"w_max={w_max:g}: the equilibrium is {'stable' if s0 else 'unstable'} at both w = 0 and "
                         f"w = w_max; no change of stability in [0, {w_max:g}]")
    return _bisect(make, 0.0, w_max, tol)


def critical_radial_offset_curve(params, name: str, values, h_max: float | None = None,
                                 tol: float = 1e-5) -> np.ndarray:
    """The critical radial offset h_cr (:func:`~twinsat_gym.spatial.linear.critical_radial_offset`)
    along one parameter.

    Parameters
    ----------
    params : SystemParams or SpatialParams
        The system.
    name : str
        The parameter varied (:data:`AXES`, not a geometry axis).
    values : array-like
        Its values.
    h_max : float or None
        Upper end of each search, L_ref; None: half the shortest unstretched tether length.
    tol : float
        Width of each final bracket, L_ref.

    Returns
    -------
    ndarray
        h_cr at each value, L_ref; NaN where no radial offset up to ``h_max`` stabilizes (or the
        parameters are not valid).
    """
    if name in GEOMETRY_AXES or name not in AXES:
        raise ValueError(f"name={name!r} is not one of {INERTIA_AXES + PLANAR_AXES}")
    out = []
    for v in np.asarray(values, dtype=float).ravel():
        try:
            sp = with_value(params, name, float(v))
            hm = 0.5 * float(np.min(sp.planar.l0)) if h_max is None else float(h_max)
            out.append(_lowest_stable(lambda hh, sp=sp: radial_attachments(sp, hh), 0.0, hm, tol, "h"))
        except ValueError:
            out.append(math.nan)
    return np.array(out)


__all__ = ["AXES", "GEOMETRY_AXES", "INERTIA_AXES", "PLANAR_AXES", "StabilityMap", "StabilityPoint",
           "classical_inertia", "critical_cross_track_offset", "critical_radial_offset_curve",
           "cross_track_attachments", "mass_matrix", "stability_map", "stability_margin", "stiffness",
           "with_value"]
