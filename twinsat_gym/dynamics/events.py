"""Event-driven modal exponential integrator for the passive model with tension-only tethers at any
rigidity C: the tethers go slack and snap taut, and each switch is located in time.

State ``(y, S)``: the kernel's state ``y`` (8,) and the contact set ``S``, a bitmask of the taut
tethers (bit j for tether 11, 12, 21, 22, j = 0 .. 3). Right after a switch a strain is zero to
within the root tolerance, so ``S`` is carried with ``y`` (it cannot be recovered from it).

* Within a contact set the field f_S (the tethers of S pull with lambda = C eps for either sign,
  the others carry nothing) is smooth. It is split about the all-taut equilibrium y_ref:
  x = y - y_ref, x' = A_S x + N_S(x) with A_S = J_S(y_ref), the analytic Jacobian of f_S
  (:func:`contact_jacobian`: the kernel's Jacobian rows, Coriolis terms included, with the contact
  set's tension law). Its eigendecompositions, one per contact set, are computed once per parameter set
  (:func:`modal_tables`).
* Step: ETDRK4 (Cox and Matthews) in real modal coordinates; its operators are scalar functions
  of lambda h per mode, so a step of any length costs the same. The fast modes a step does not
  resolve couple to the others through the change of the linearization along the motion; that
  coupling, linearized at the step's midpoint, is taken out of the ETDRK4 stages and integrated
  exactly with the fast modes as free oscillations (``midpoint`` of :func:`settings`).
* Events: after each step every strain is bounded by a cubic Hermite through the exact end values
  and rates plus the unresolved fast modes as sinusoids about their quasi-static centre; where the
  bound allows a wrong-sign strain, the prediction is sampled, and the step is shortened or the
  crossing solved by a safeguarded Halley iteration on the step length (re-taking the step).
* Peak tension between samples: the maximum of the same prediction over each step.

Only the circular orbit with constant geometry (the passive system). ``docs/real-tethers.md``
describes the method and its accuracy; ``docs/design.md`` says why it is built this way.
"""

from __future__ import annotations

import cmath
import functools
import math
from typing import NamedTuple

import numpy as np
from numba import prange

from ..jit import jit
from ..params import P_A, P_C, P_CD, P_G, P_IR1, P_IR2, P_K, P_L0, SystemParams
from ..tether import tether_length
from .integrators import MAX_STEPS, NONFINITE, OK, check_state_into
from .kernel import CIRCULAR, jacobian_rows_from_partials, rhs_accel, rhs_trig, tether_terms_linear
from .stiff import reference_state, strain_gradient

#: number of contact sets (bitmasks of the four tethers)
N_SETS = 16
#: the contact set with every tether taut
ALL_TAUT = N_SETS - 1

class ModalTables(NamedTuple):
    """The per-parameter-set tables read by the integrator (:func:`modal_tables`), indexed by the
    contact set S first.

    Attributes
    ----------
    yref : (8,) float64
        The all-taut equilibrium state.
    A4 : (16, 4, 8) float64
        Rows 4-7 of A_S (rows 0-3 are [0 I]).
    P, PI : (16, 8, 8) float64
        The real modal basis (x = P zeta) and its inverse.
    lam : (16, 8) complex128
        The eigenvalues, per rad of orbit; a conjugate pair takes two slots (zeta holds Re and Im of
        the first).
    kind : (16, 8) int64
        0 a real mode, 1 the first slot of a pair, 2 its second.
    reps, nrep : (16, 8) and (16,) int64
        ``reps[S][:nrep[S]]``: the slots that carry a mode.
    gv : (16, 4, 8) complex128
        The strain gradients in modal form.
    cond : (16,) float64
        cond(V) per set.
    V, VI : (16, 8, 8) complex128
        The complex eigenvectors (columns) and their inverse (rows).
    """

    yref: np.ndarray
    A4: np.ndarray
    P: np.ndarray
    PI: np.ndarray
    lam: np.ndarray
    kind: np.ndarray
    reps: np.ndarray
    nrep: np.ndarray
    gv: np.ndarray
    cond: np.ndarray
    V: np.ndarray
    VI: np.ndarray


class NodeOscillation(NamedTuple):
    """The fast oscillation of the four strains at one end of a step (:func:`_node_osc`).

    Attributes
    ----------
    osc, dosc : (4,) float64
        The unresolved modes' oscillation about its quasi-static centre, and its theta-derivative
        (per rad).
    amp, ampr : (4,) float64
        Its amplitude bound, and the amplitude of the resolved fast modes (for the margins).
    """

    osc: np.ndarray
    dosc: np.ndarray
    amp: np.ndarray
    ampr: np.ndarray


class ContactSet(NamedTuple):
    """The split x' = A_S x + N_S(x) of one contact set S about y_ref: row S of
    :class:`ModalTables`, what every step of the integrator reads (:func:`_contact_set`).

    Attributes
    ----------
    S : int
        The contact set: bit j set while tether j is taut.
    yref : (8,) float64
        The all-taut equilibrium state.
    A4, P, PI, lam, kind, reps, nrep, gv, V, VI
        Row S of the :class:`ModalTables` fields of the same names.
    """

    S: int
    yref: np.ndarray
    A4: np.ndarray
    P: np.ndarray
    PI: np.ndarray
    lam: np.ndarray
    kind: np.ndarray
    reps: np.ndarray
    nrep: int
    gv: np.ndarray
    V: np.ndarray
    VI: np.ndarray


class StepStart(NamedTuple):
    """The start of a step, as the step and its checks read it (arrays that :func:`run` keeps up to
    date in place).

    Attributes
    ----------
    z, n : (8,) float64
        Modal coordinates and the modal remainder N_S there.
    e0, e1, e2 : (4,) float64
        The strains and their first and second theta-derivatives.
    osc : NodeOscillation
        The unresolved fast modes there.
    """

    z: np.ndarray
    n: np.ndarray
    e0: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    osc: NodeOscillation


class StepEnd(NamedTuple):
    """The end of a computed step (arrays written in place by :func:`_do_step` and :func:`_etd_step`).

    Attributes
    ----------
    z, n : (8,) float64
        Modal coordinates and the modal remainder.
    x, y, f : (8,) float64
        The deviation from y_ref, the state and f_S(y).
    g0, g1, g2 : (4,) float64
        The strains and their first and second theta-derivatives.
    osc : NodeOscillation
        The unresolved fast modes there.
    """

    z: np.ndarray
    n: np.ndarray
    x: np.ndarray
    y: np.ndarray
    f: np.ndarray
    g0: np.ndarray
    g1: np.ndarray
    g2: np.ndarray
    osc: NodeOscillation


class EventOutput(NamedTuple):
    """What :func:`run` writes (arrays filled in place; in :func:`run_batch` each with a leading axis
    over the systems).

    Attributes
    ----------
    Y : (n, 8) float64
        The states at ``t_eval``.
    PT : (n - 1, 4) float64
        The peak tension per tether between consecutive samples.
    ST : (N_STATS,) int64
        The counters (:data:`STAT_NAMES`, accumulated; ``ST[ST_STATUS]`` the status code).
    Sout : (1,) int64
        The final contact set.
    FS : (N_FS,) float64
        The time with some, all and any tethers slack (accumulated, rad).
    """

    Y: np.ndarray
    PT: np.ndarray
    ST: np.ndarray
    Sout: np.ndarray
    FS: np.ndarray


class Scratch(NamedTuple):
    """Work arrays of one integration.

    Attributes
    ----------
    cf : (8, 6) complex128
        ETDRK4 coefficients per mode (:func:`_coeffs`).
    W : (10, 8) float64
        Stage states and remainders (:func:`_etd_step`; rows 8 and 9 also the midpoint's).
    J : (8, 8) float64
        The contact set's Jacobian at the midpoint.
    cp : (10, 8) complex128
        The fast modes' coupling (:func:`_midpoint_coupling`).
    zf : (8,) complex128
        A mode vector in complex form.
    cw : (4, 8) complex128
        The unresolved modes' amplitudes in the strain predictions.
    lw : (8,) complex128
        Their eigenvalues.
    """

    cf: np.ndarray
    W: np.ndarray
    J: np.ndarray
    cp: np.ndarray
    zf: np.ndarray
    cw: np.ndarray
    lw: np.ndarray


# integrator settings vector ``cfg`` (:func:`settings`), by index
CFG_H_MAX, CFG_THR, CFG_TOL, CFG_NEWTON_MAX, CFG_MAX_STEPS, CFG_MARGIN, CFG_PREDICT, CFG_GROW, CFG_NPER, \
    CFG_H_FLOOR, CFG_MIDPOINT = range(11)
N_CFG = 11

# counters ``ST`` (int64) written by :func:`run`, by index
ST_STEPS, ST_ATTEMPTS, ST_RHS, ST_EVENTS, ST_IMPACTS, ST_SEARCHES, ST_ROOT_FAIL, ST_STATUS, ST_PREDICTED, \
    ST_WASTED, ST_UNRESOLVED = range(11)
#: names of the counters, in index order
STAT_NAMES = ("steps", "attempts", "rhs", "events", "impacts", "searches", "root_failures", "status", "predicted",
              "wasted", "unresolved")
N_STATS = len(STAT_NAMES)

# time fractions ``FS`` written by :func:`run`: time with some tether slack, with all slack, total
FS_SOME_SLACK, FS_ALL_SLACK, FS_TOTAL = range(3)
N_FS = 4

#: default step bound below :data:`STIFF_C` (2 pi / 400 rad) and from it on (2 pi / 4000 rad): from
#: C ~ 1e6 on the tethers go slack for most kicks, the switches set the cost, and the shorter bound
#: conserves the Jacobi integral far better at about the same cost (``docs/real-tethers.md``)
DEFAULT_STEPS_PER_ORBIT = 400.0
STIFF_STEPS_PER_ORBIT = 4000.0
STIFF_C = 1e6


def default_steps_per_orbit(C: float) -> float:
    """The default step bound of the events method.

    Parameters
    ----------
    C : float
        Rigidity parameter.

    Returns
    -------
    float
        Steps per orbit: :data:`DEFAULT_STEPS_PER_ORBIT` below :data:`STIFF_C`,
        :data:`STIFF_STEPS_PER_ORBIT` from it on.
    """
    return STIFF_STEPS_PER_ORBIT if C >= STIFF_C else DEFAULT_STEPS_PER_ORBIT


# ------------------------------------------------------------------------------------------- model
@jit(inline=True)
def _contact_pull(a, l0, l, s, sg, C, on):
    """One tether's (sigma a lambda / l_ij, lambda (l + sigma a s) / l_ij) under the linear law
    lambda = C eps of either sign when ``on``, else zeros (the kernel's ``_tether_pull`` without
    its slack switch)."""
    if not on:
        return 0.0, 0.0
    r = tether_length(a, l, s, sg)
    T = C * (r - l0) / (l0 * r)
    return sg * a * T, T * (l + sg * a * s)


@jit(nrt=False)
def contact_rhs(y, p, S, dy):
    """Right-hand side f_S of the circular model with the tethers of the contact set S linear.

    Parameters
    ----------
    y : (8,) float64
        State.
    p : (N_PARAMS,) float64
        Parameter vector.
    S : int
        Contact set: bit j set = tether j (order 11, 12, 21, 22) follows lambda = C eps for either
        sign of eps; the others carry no tension.
    dy : (8,) float64
        Out: dy/dtheta (per rad of orbit), by the kernel's own acceleration terms.
    """
    trig = rhs_trig(y[0], y[1], y[2])
    sa1, ca1, sa2, ca2, sb, cb = trig
    s1 = sa1 * cb - ca1 * sb
    s2 = sa2 * cb - ca2 * sb
    l = y[3]
    C = p[P_C]
    m11, n11 = _contact_pull(p[P_A], p[P_L0], l, s1, -1.0, C, (S & 1) != 0)
    m12, n12 = _contact_pull(p[P_A + 1], p[P_L0 + 1], l, s1, 1.0, C, (S & 2) != 0)
    m21, n21 = _contact_pull(p[P_A + 2], p[P_L0 + 2], l, s2, -1.0, C, (S & 4) != 0)
    m22, n22 = _contact_pull(p[P_A + 3], p[P_L0 + 3], l, s2, 1.0, C, (S & 8) != 0)
    pull = (m11 + m12, m21 + m22, ((n11 + n12) + n21) + n22)
    x = (y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7])
    d = rhs_accel(trig, x, (p[P_K], p[P_G], p[P_IR1], p[P_IR2]), pull, CIRCULAR)
    for i in range(8):
        dy[i] = d[i]


@jit(inline=True)
def _contact_terms(a, l0, l, s, c, sg, C, on):
    """One tether's Jacobian terms (the kernel's) under the linear law when ``on``, else zeros."""
    if not on:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    return tether_terms_linear(a, l0, l, s, c, sg, C, tether_length(a, l, s, sg))


@jit(inline=True)
def _contact_partials(a1, a2, l01, l02, l, C, s, c, on1, on2):
    """One satellite's tether sums and partials (the kernel's ``_satellite_partials``) with its
    tethers on or off."""
    t1 = _contact_terms(a1, l01, l, s, c, -1.0, C, on1)
    t2 = _contact_terms(a2, l02, l, s, c, 1.0, C, on2)
    return ((0.0 + t1[0]) + t2[0], (0.0 + t1[1]) + t2[1], (0.0 + t1[2]) + t2[2], (0.0 + t1[3]) + t2[3],
            (0.0 + t1[4]) + t2[4], (0.0 + t1[5]) + t2[5], t1[6], t2[6], t1[7], t2[7], t1[8], t2[8], 0.0,
            (0.0 + t1[9]) + t2[9], (0.0 + t1[10]) + t2[10], (0.0 + t1[11]) + t2[11], (0.0 + t1[12]) + t2[12])


@jit(nrt=False)
def contact_jacobian(y, p, S, J):
    """Analytic Jacobian of :func:`contact_rhs` (the kernel's rows with the contact set's law).

    Parameters
    ----------
    y : (8,) float64
        State.
    p : (N_PARAMS,) float64
        Parameter vector.
    S : int
        Contact set (bitmask of the tethers under the linear law).
    J : (8, 8) float64
        Out: d(dy/dtheta)/dy of f_S.
    """
    b = y[2]
    tr = (math.sin(y[0] - b), math.cos(y[0] - b), math.sin(y[1] - b), math.cos(y[1] - b), math.cos(2.0 * y[0]),
          math.cos(2.0 * y[1]), math.cos(2.0 * b), math.sin(b), math.cos(b))
    l = y[3]
    C = p[P_C]
    P0 = _contact_partials(p[P_A], p[P_A + 1], p[P_L0], p[P_L0 + 1], l, C, tr[0], tr[1], (S & 1) != 0, (S & 2) != 0)
    P1 = _contact_partials(p[P_A + 2], p[P_A + 3], p[P_L0 + 2], p[P_L0 + 3], l, C, tr[2], tr[3], (S & 4) != 0,
                           (S & 8) != 0)
    rows = jacobian_rows_from_partials(y, p, CIRCULAR, tr, P0, P1)
    for r_ in range(4):
        for c_ in range(8):
            J[r_, c_] = 1.0 if c_ == r_ + 4 else 0.0
    for c_ in range(8):
        J[4, c_] = rows[0][c_]
        J[5, c_] = rows[1][c_]
        J[6, c_] = rows[2][c_]
        J[7, c_] = rows[3][c_]


@jit(splice=True)
def _contact_set(tab, S):
    """Row ``S`` of the modal tables ``tab`` as a :class:`ContactSet`."""
    return ContactSet(S, tab.yref, tab.A4[S], tab.P[S], tab.PI[S], tab.lam[S], tab.kind[S], tab.reps[S],
                      tab.nrep[S], tab.gv[S], tab.V[S], tab.VI[S])


@jit(internal=True)
def _strain_jet(y, f, p, e0, e1, e2):
    """Exact strains eps_j (4,) and their theta-derivatives eps_j', eps_j'' along the flow f = y'."""
    l = y[3]
    dl = y[7]
    ddl = f[7]
    for i in range(2):
        phi = y[i] - y[2]
        dphi = y[4 + i] - y[6]
        ddphi = f[4 + i] - f[6]
        s = math.sin(phi)
        c = math.cos(phi)
        for j in range(2):
            idx = 2 * i + j
            sg = -1.0 if j == 0 else 1.0
            a = p[P_A + idx]
            l0 = p[P_L0 + idx]
            r = tether_length(a, l, s, sg)
            up = 2.0 * sg * a * l * c
            ul = 2.0 * l + 2.0 * sg * a * s
            upp = -2.0 * sg * a * l * s
            upl = 2.0 * sg * a * c
            rp = up / (2.0 * r)
            rl = ul / (2.0 * r)
            r3 = 4.0 * r * r * r
            rpp = upp / (2.0 * r) - up * up / r3
            rpl = upl / (2.0 * r) - up * ul / r3
            rll = 2.0 / (2.0 * r) - ul * ul / r3
            e0[idx] = r / l0 - 1.0
            e1[idx] = (rp * dphi + rl * dl) / l0
            e2[idx] = (rp * ddphi + rl * ddl + rpp * dphi * dphi + 2.0 * rpl * dphi * dl + rll * dl * dl) / l0


# ------------------------------------------------------------------------------------------- setup
def _modal_tables(p: np.ndarray) -> ModalTables:
    """The :class:`ModalTables` of the parameter vector ``p`` (numpy eigendecompositions)."""
    p = np.ascontiguousarray(p, dtype=float)
    if p[P_CD] != 0.0:
        raise ValueError(f"tether_damping={p[P_CD]!r}: the events method integrates the undamped tethers "
                         "(allowed value 0)")
    yref, ok = reference_state(p)
    if not ok:
        raise ValueError("params: no equilibrium with all four tethers taut (the events method splits about it)")
    G = np.empty((4, 8))
    eps = np.empty(4)
    strain_gradient(yref, p, G, eps)
    A4 = np.empty((N_SETS, 4, 8))
    LAM = np.zeros((N_SETS, 8), complex)
    KIND = np.zeros((N_SETS, 8), np.int64)
    P = np.empty((N_SETS, 8, 8))
    PI = np.empty((N_SETS, 8, 8))
    GV = np.zeros((N_SETS, 4, 8), complex)
    REPS = np.zeros((N_SETS, 8), np.int64)
    NREP = np.zeros(N_SETS, np.int64)
    COND = np.zeros(N_SETS)
    VV = np.zeros((N_SETS, 8, 8), complex)
    VVI = np.zeros((N_SETS, 8, 8), complex)
    J = np.empty((8, 8))
    for S in range(N_SETS):
        contact_jacobian(yref, p, S, J)
        lam, vec = np.linalg.eig(J)
        used = np.zeros(8, bool)
        order = []
        kinds = []
        for m in range(8):
            if used[m]:
                continue
            used[m] = True
            if abs(lam[m].imag) > 1e-12 * max(1.0, abs(lam[m])):
                cand = [q for q in range(8) if not used[q]]
                q = min(cand, key=lambda q, m=m: abs(lam[q] - np.conj(lam[m])))
                used[q] = True
                if lam[m].imag < 0:
                    m, q = q, m
                vec[:, q] = np.conj(vec[:, m])
                lam[q] = np.conj(lam[m])
                order += [m, q]
                kinds += [1, 2]
            else:
                lam[m] = lam[m].real
                vec[:, m] = vec[:, m].real
                order.append(m)
                kinds.append(0)
        lam = lam[order]
        vec = vec[:, order]
        vi = np.linalg.inv(vec)
        COND[S] = np.linalg.cond(vec)
        VV[S] = vec
        VVI[S] = vi
        nrep = 0
        for m in range(8):
            if kinds[m] == 0:
                P[S, :, m] = vec[:, m].real
                PI[S, m] = vi[m].real
            elif kinds[m] == 1:
                P[S, :, m] = 2.0 * vec[:, m].real
                P[S, :, m + 1] = -2.0 * vec[:, m].imag
                PI[S, m] = vi[m].real
                PI[S, m + 1] = vi[m].imag
            if kinds[m] != 2:
                REPS[S, nrep] = m
                nrep += 1
        NREP[S] = nrep
        A4[S] = J[4:8]
        LAM[S] = lam
        KIND[S] = kinds
        GV[S] = G @ vec
    return ModalTables(yref=yref, A4=A4, P=P, PI=PI, lam=LAM, kind=KIND, reps=REPS, nrep=NREP, gv=GV, cond=COND,
                       V=VV, VI=VVI)


@functools.lru_cache(maxsize=64)
def modal_tables(params: SystemParams) -> ModalTables:
    """Eigendecompositions of the 16 contact sets' linearizations at the equilibrium.

    Parameters
    ----------
    params : SystemParams
        The system (circular orbit).

    Returns
    -------
    ModalTables
        The tables :func:`run` reads (memoized per parameter set;
        do not modify them). Raises
        ``ValueError`` when there is no all-taut equilibrium.
    """
    return _modal_tables(params.as_array())


# ------------------------------------------------------------------------------------------- scheme

INVF = np.array([1.0 / math.factorial(k) for k in range(24)])


@jit(splice=True)
def _zget(v, m, kind):
    if kind == 1:
        return complex(v[m], v[m + 1])
    return complex(v[m], 0.0)


@jit(splice=True)
def _zput(v, m, kind, c):
    v[m] = c.real
    if kind == 1:
        v[m + 1] = c.imag


@jit(internal=True)
def _coeffs(lam, reps, nrep, h, cf):
    """ETDRK4 scalar operators per representative mode into cf (8, 6): e^{z/2}, (h/2) phi1(z/2),
    e^z, h f1, 2 h f2, h f3 at z = lam h."""
    for r in range(nrep):
        m = reps[r]
        z = lam[m] * h
        az = abs(z)
        if az < 1.0:
            K = 7 if az < 0.02 else (10 if az < 0.1 else (13 if az < 0.35 else 17))
            zh = 0.5 * z
            q1 = INVF[K + 1] + 0.0j
            p1 = INVF[K + 1] + 0.0j
            p2 = INVF[K + 2] + 0.0j
            p3 = INVF[K + 3] + 0.0j
            for j in range(K - 1, -1, -1):
                q1 = q1 * zh + INVF[j + 1]
                p1 = p1 * z + INVF[j + 1]
                p2 = p2 * z + INVF[j + 2]
                p3 = p3 * z + INVF[j + 3]
            e2 = 1.0 + zh * q1
            ez = 1.0 + z * p1
        else:
            e2 = cmath.exp(0.5 * z)
            ez = e2 * e2
            iz = 1.0 / z
            q1 = (e2 - 1.0) * (2.0 * iz)
            p1 = (ez - 1.0) * iz
            p2 = (p1 - 1.0) * iz
            p3 = (p2 - 0.5) * iz
        cf[r, 0] = e2
        cf[r, 1] = 0.5 * h * q1
        cf[r, 2] = ez
        cf[r, 3] = h * (p1 - 3.0 * p2 + 4.0 * p3)
        cf[r, 4] = 2.0 * h * (p2 - 2.0 * p3)
        cf[r, 5] = h * (-p2 + 4.0 * p3)


@jit(internal=True)
def _mrem(zt, S, p, yref, A4, P, PI, x, y, f, nu):
    """From modal zeta: x = P zeta, y = yref + x, f = f_S(y), nu = PI (f - A x) (rows 0-3 of the
    remainder vanish identically: the rate rows of A are [0 I] and yref's rates are zero)."""
    for i in range(8):
        acc = 0.0
        for k in range(8):
            acc += P[i, k] * zt[k]
        x[i] = acc
        y[i] = yref[i] + acc
    contact_rhs(y, p, S, f)
    for m in range(8):
        nu[m] = 0.0
    for r in range(4):
        acc = f[4 + r]
        for k in range(8):
            acc -= A4[r, k] * x[k]
        for m in range(8):
            nu[m] += PI[m, 4 + r] * acc


@jit(internal=True)
def _etd_step(z0, n0, use, h, cs, cf, p, scr, end):
    """One ETDRK4 step of length h in modal coordinates from (z0, n0 = modal remainder at z0) with
    the coefficients ``cf``; end state into ``end`` (:class:`StepEnd`: z, x, y, f = f_S(y), n). With
    ``use``, the coupling ``scr.cp`` (:func:`_midpoint_coupling`) of the unresolved fast modes is taken
    out of the stage remainders and integrated exactly instead."""
    cp, W, zf = scr.cp, scr.W, scr.zf
    z1, x1, y1, f1, n1 = end.z, end.x, end.y, end.f, end.n
    za = W[0]
    zb = W[1]
    zc = W[2]
    na = W[3]
    nb = W[4]
    nc = W[5]
    xs = W[6]
    ys = W[7]
    fs = W[8]
    ns = W[9]
    for i in range(8):
        ns[i] = n0[i]
    if use:
        _couple(ns, z0, cp, cs.kind, cs.reps, cs.nrep, zf)
    for r in range(cs.nrep):
        m = cs.reps[r]
        kd = cs.kind[m]
        _zput(za, m, kd, cf[r, 0] * _zget(z0, m, kd) + cf[r, 1] * _zget(ns, m, kd))
    _mrem(za, cs.S, p, cs.yref, cs.A4, cs.P, cs.PI, xs, ys, fs, na)
    if use:
        _couple(na, za, cp, cs.kind, cs.reps, cs.nrep, zf)
    for r in range(cs.nrep):
        m = cs.reps[r]
        kd = cs.kind[m]
        _zput(zb, m, kd, cf[r, 0] * _zget(z0, m, kd) + cf[r, 1] * _zget(na, m, kd))
    _mrem(zb, cs.S, p, cs.yref, cs.A4, cs.P, cs.PI, xs, ys, fs, nb)
    if use:
        _couple(nb, zb, cp, cs.kind, cs.reps, cs.nrep, zf)
    for r in range(cs.nrep):
        m = cs.reps[r]
        kd = cs.kind[m]
        _zput(zc, m, kd, cf[r, 0] * _zget(za, m, kd) + cf[r, 1] * (2.0 * _zget(nb, m, kd) - _zget(ns, m, kd)))
    _mrem(zc, cs.S, p, cs.yref, cs.A4, cs.P, cs.PI, xs, ys, fs, nc)
    if use:
        _couple(nc, zc, cp, cs.kind, cs.reps, cs.nrep, zf)
    for r in range(cs.nrep):
        m = cs.reps[r]
        kd = cs.kind[m]
        _zput(z1, m, kd, cf[r, 2] * _zget(z0, m, kd) + cf[r, 3] * _zget(ns, m, kd)
             + cf[r, 4] * (_zget(na, m, kd) + _zget(nb, m, kd)) + cf[r, 5] * _zget(nc, m, kd))
    if use:
        _couple_exact(z1, z0, cp, cs.lam, h, cs.kind, cs.reps, cs.nrep, zf)
    _mrem(z1, cs.S, p, cs.yref, cs.A4, cs.P, cs.PI, x1, y1, f1, n1)


@jit(splice=True)
def _zfull(z, kind, out):
    """The complex modal vector (8,) of the real form ``z`` (a pair's second slot: the conjugate)."""
    for m in range(8):
        kd = kind[m]
        if kd == 0:
            out[m] = complex(z[m], 0.0)
        elif kd == 1:
            out[m] = complex(z[m], z[m + 1])
        else:
            out[m] = complex(out[m - 1].real, -out[m - 1].imag)


@jit(splice=True)
def _couple(n, z, cp, kind, reps, nrep, zf):
    """n -= D zeta over the fast columns of D (``cp`` rows 0-7; row 9 flags the fast modes)."""
    _zfull(z, kind, zf)
    for r in range(nrep):
        i = reps[r]
        kd = kind[i]
        acc = 0.0j
        for j in range(8):
            if cp[9, j].real > 0.0:
                acc += cp[i, j] * zf[j]
        _zput(n, i, kd, _zget(n, i, kd) - (acc if kd == 1 else complex(acc.real, 0.0)))


@jit(splice=True)
def _phi_pair(li, lj, h):
    """(e^(lj h) - e^(li h)) / (lj - li), and h e^(li h) in the limit lj -> li."""
    d = lj - li
    if abs(d) * h > 1e-8:
        return (cmath.exp(lj * h) - cmath.exp(li * h)) / d
    return h * cmath.exp(li * h) * (1.0 + 0.5 * d * h)


@jit(splice=True)
def _couple_exact(z1, z0, cp, lam, h, kind, reps, nrep, zf):
    """z1 += the exact integral over [0, h] of e^(lam_i (h - t)) sum_j D_ij zeta_j(t) over the fast
    modes j, each a free oscillation about its quasi-static centre (``cp`` row 8):
    zeta_j(t) = c_j + (zeta_j(0) - c_j) e^(lam_j t)."""
    _zfull(z0, kind, zf)
    for r in range(nrep):
        i = reps[r]
        kd = kind[i]
        li = lam[i]
        g = _phi_pair(0.0j, li, h)  # (e^(li h) - 1) / li
        acc = 0.0j
        for j in range(8):
            if cp[9, j].real > 0.0:
                cj = cp[8, j]
                acc += cp[i, j] * ((zf[j] - cj) * _phi_pair(li, lam[j], h) + cj * g)
        _zput(z1, i, kd, _zget(z1, i, kd) + (acc if kd == 1 else complex(acc.real, 0.0)))


@jit(internal=True)
def _midpoint_coupling(h, z0, n0, cs, thr, p, scr):
    """The coupling of the modes unresolved by a step h from (z0, n0), at an estimate of the step's
    slow midpoint (unresolved modes at their quasi-static centre -n/lam, the others by a Taylor step),
    into ``scr.cp`` (10, 8) complex: rows 0-7 D = V^-1 (J_S(y_mid) - A_S) V over the fast columns,
    row 8 the fast modes' centres at the start, row 9 their flags (1: fast)."""
    S, lam, kind, P, yref, A4, V, VI = cs.S, cs.lam, cs.kind, cs.P, cs.yref, cs.A4, cs.V, cs.VI
    J, xm, ym, zf, cp = scr.J, scr.W[9], scr.W[8], scr.zf, scr.cp
    hh = 0.5 * h
    _zfull(n0, kind, zf)
    for j in range(8):
        fast = abs(lam[j]) * h > thr and abs(lam[j]) > LAM_SLOW
        cp[9, j] = 1.0 if fast else 0.0
        cp[8, j] = -zf[j] / lam[j] if fast else 0.0j
    for m in range(8):
        kd = kind[m]
        if kd == 2:
            continue
        lm = lam[m]
        zz = _zget(z0, m, kd)
        nn = _zget(n0, m, kd)
        if cp[9, m].real > 0.0:
            zm = -nn / lm
        else:
            d1 = lm * zz + nn
            zm = zz + hh * d1 + 0.5 * hh * hh * lm * d1
        _zput(xm, m, kd, zm)  # xm holds the modal midpoint here
    for i in range(8):
        acc = 0.0
        for k in range(8):
            acc += P[i, k] * xm[k]
        ym[i] = yref[i] + acc
    contact_jacobian(ym, p, S, J)
    for i in range(8):
        for j in range(8):
            cp[i, j] = 0.0j
    for j in range(8):
        if cp[9, j].real == 0.0:
            continue
        for r in range(4):
            row = 0.0j
            for k in range(8):
                row += (J[4 + r, k] - A4[r, k]) * V[k, j]
            for i in range(8):
                cp[i, j] += VI[i, 4 + r] * row


# ------------------------------------------------------------------------------------------- events

LAM_SLOW = 10.0  # modes slower than this (rad/rad) never enter the oscillation bookkeeping


@jit(internal=True)
def _node_osc(z, n, cs, hthr, o):
    """Per tether j at one node (z, n) of contact set ``cs``, into ``o`` (:class:`NodeOscillation`):
    the unresolved fast oscillation (modes |lam| > hthr) about its quasi-static centre,
    osc_j = Re sum g w (w = z + n/lam), its theta-derivative, its amplitude bound sum |g w|, and the
    amplitude of the resolved fast-ish modes (|lam| > LAM_SLOW) for the margin."""
    lam, kind, reps, nrep, gv = cs.lam, cs.kind, cs.reps, cs.nrep, cs.gv
    osc, dosc, amp, ampr = o.osc, o.dosc, o.amp, o.ampr
    for j in range(4):
        osc[j] = 0.0
        dosc[j] = 0.0
        amp[j] = 0.0
        ampr[j] = 0.0
    for r in range(nrep):
        m = reps[r]
        al = abs(lam[m])
        if al <= LAM_SLOW:
            continue
        kd = kind[m]
        wgt = 2.0 if kd == 1 else 1.0
        w = _zget(z, m, kd) + _zget(n, m, kd) / lam[m]
        for j in range(4):
            u = gv[j, m] * w
            au = math.sqrt(u.real * u.real + u.imag * u.imag)
            if al > hthr:
                osc[j] += wgt * u.real
                dosc[j] += wgt * (u * lam[m]).real
                amp[j] += wgt * au
            else:
                ampr[j] += wgt * au


@jit(splice=True)
def _herm(s0, d0, s1, d1, h, tau):
    """Cubic Hermite value at tau in [0, 1]."""
    t2 = tau * tau
    t3 = t2 * tau
    return ((2 * t3 - 3 * t2 + 1) * s0 + (t3 - 2 * t2 + tau) * h * d0 + (-2 * t3 + 3 * t2) * s1
            + (t3 - t2) * h * d1)


@jit(internal=True)
def _herm_extrema(s0, d0, s1, d1, h):
    """(min, max) of the cubic Hermite on [0, 1]."""
    lo = min(s0, s1)
    hi = max(s0, s1)
    a = 3.0 * (2 * s0 + h * d0 - 2 * s1 + h * d1)
    b = 2.0 * (-3 * s0 - 2 * h * d0 + 3 * s1 - h * d1)
    c = h * d0
    r0 = -1.0
    r1 = -1.0
    if abs(a) > 1e-300:
        disc = b * b - 4 * a * c
        if disc >= 0:
            sq = math.sqrt(disc)
            qq = -0.5 * (b + (sq if b >= 0 else -sq))
            if qq != 0.0:
                r0 = qq / a
                r1 = c / qq
    elif abs(b) > 1e-300:
        r0 = -c / b
    if 0.0 < r0 < 1.0:
        v = _herm(s0, d0, s1, d1, h, r0)
        lo = min(lo, v)
        hi = max(hi, v)
    if 0.0 < r1 < 1.0:
        v = _herm(s0, d0, s1, d1, h, r1)
        lo = min(lo, v)
        hi = max(hi, v)
    return lo, hi


@jit(internal=True)
def _unresolved_modes(j, h, cs, hthr, start, end, c0, c1, lw):
    """The unresolved fast modes' contributions to the strain of tether j over a step of h rad:
    their complex amplitudes at the start (``c0``) and the end (``c1``, rotated back to the start)
    and their eigenvalues (``lw``), written into the first ``nu`` entries. Returns (nu, the largest
    modulus among them, rad/rad)."""
    lam, kind, reps, nrep, gv = cs.lam, cs.kind, cs.reps, cs.nrep, cs.gv
    z0, n0, z1, n1 = start.z, start.n, end.z, end.n
    wmax = 0.0
    nu = 0
    for r in range(nrep):
        m = reps[r]
        al = abs(lam[m])
        if al <= hthr or al <= LAM_SLOW:
            continue
        kd = kind[m]
        wgt = 2.0 if kd == 1 else 1.0
        w0 = _zget(z0, m, kd) + _zget(n0, m, kd) / lam[m]
        w1 = _zget(z1, m, kd) + _zget(n1, m, kd) / lam[m]
        c0[nu] = wgt * gv[j, m] * w0
        c1[nu] = wgt * gv[j, m] * w1 * cmath.exp(-lam[m] * h)
        lw[nu] = lam[m]
        nu += 1
        if al > wmax:
            wmax = al
    return nu, wmax


@jit(internal=True)
def _pred_search(j, taut, herm, h, cs, hthr, start, end, tol, scr, band, nper):
    """First t in (0, h] where the predicted strain of tether j has the wrong sign (taut: < -tol,
    slack: > tol): cubic-Hermite smooth part (``herm`` = (s0, d0, s1, d1), the smooth strain and its
    rate at both ends) + the unresolved modes as sinusoids, their complex amplitudes blended linearly
    from the start to the end values. Returns (t or -1, kind)."""
    s0, d0, s1, d1 = herm
    lw = scr.lw
    c0 = scr.cw[0]
    c1 = scr.cw[1]
    E = scr.cw[2]
    lwe = scr.cw[3]
    nu, wmax = _unresolved_modes(j, h, cs, hthr, start, end, c0, c1, lw)
    # first time the bound (smooth part -/+ amplitude) can fail: scan the cubic only
    ampt = 0.0
    for q in range(nu):
        ampt += abs(c0[q]) + abs(c1[q])
    ampt = 0.5 * ampt * 1.1 + tol
    t_a = h
    nscan = 32
    for k in range(nscan + 1):
        tau = k / nscan
        v = _herm(s0, d0, s1, d1, h, tau)
        if (v - ampt < 0.0) if taut else (v + ampt > 0.0):
            t_a = max(0.0, (k - 1) / nscan) * h
            break
    if t_a >= h:
        return -1.0, 0
    if nu > 0 and nper > 0.0 and (h - t_a) * wmax > 2.0 * math.pi * nper and t_a + 2.0 * math.pi * nper / wmax < h:
        return t_a + 2.0 * math.pi * nper / wmax, 3
    if nu == 0:
        dt = h / 32.0
    else:
        dt = min(h / 8.0, 0.3 / wmax)
    nsamp = int(math.ceil((h - t_a) / dt))
    if nsamp < 1:
        nsamp = 1
    dt = (h - t_a) / nsamp
    for q in range(nu):
        E[q] = cmath.exp(lw[q] * t_a)
        lw2 = cmath.exp(lw[q] * dt)
        lwe[q] = lw2
    tprev = t_a
    tau = t_a / h
    vprev = _herm(s0, d0, s1, d1, h, tau)
    for q in range(nu):
        vprev += (E[q] * (c0[q] * (1.0 - tau) + c1[q] * tau)).real
    vext = vprev
    text = t_a
    for k in range(1, nsamp + 1):
        t = t_a + k * dt
        tau = t / h
        v = _herm(s0, d0, s1, d1, h, tau)
        for q in range(nu):
            E[q] *= lwe[q]
            v += (E[q] * (c0[q] * (1.0 - tau) + c1[q] * tau)).real
        bad = (v < -tol) if taut else (v > tol)
        if bad:
            a_ = tprev
            b_ = t
            fa = vprev
            fb = v
            for _ in range(5):
                if fb == fa:
                    break
                tm = b_ - fb * (b_ - a_) / (fb - fa)
                if not (a_ < tm < b_):
                    tm = 0.5 * (a_ + b_)
                taum = tm / h
                vm = _herm(s0, d0, s1, d1, h, taum)
                for q in range(nu):
                    vm += (cmath.exp(lw[q] * tm) * (c0[q] * (1.0 - taum) + c1[q] * taum)).real
                if (vm < 0.0) if taut else (vm > 0.0):
                    b_ = tm
                    fb = vm
                else:
                    a_ = tm
                    fa = vm
            return b_, 1
        if (v < vext) if taut else (v > vext):
            vext = v
            text = t
        tprev = t
        vprev = v
    if ((vext < band) if taut else (vext > -band)) and 0.0 < text < h * (1.0 - 1e-9):
        return text, 2
    return -1.0, 0


@jit(internal=True)
def _pred_max(j, herm, h, cs, hthr, start, end, scr):
    """Maximum over [0, h] of the predicted strain of tether j (as in _pred_search), sampled at
    0.3 rad of the fastest unresolved mode with a parabolic refinement at the largest sample."""
    s0, d0, s1, d1 = herm
    lw = scr.lw
    c0 = scr.cw[0]
    c1 = scr.cw[1]
    E = scr.cw[2]
    lwe = scr.cw[3]
    nu, wmax = _unresolved_modes(j, h, cs, hthr, start, end, c0, c1, lw)
    dt = h / 16.0 if nu == 0 else min(h / 16.0, 0.3 / wmax)
    ns = int(math.ceil(h / dt))
    dt = h / ns
    for q in range(nu):
        E[q] = 1.0 + 0.0j
        lwe[q] = cmath.exp(lw[q] * dt)
    best = -1e300
    kb = 0
    vb_prev = 0.0
    vb_next = 0.0
    prev = -1e300
    for k in range(ns + 1):
        tau = k / ns
        v = _herm(s0, d0, s1, d1, h, tau)
        for q in range(nu):
            v += (E[q] * (c0[q] * (1.0 - tau) + c1[q] * tau)).real
            E[q] *= lwe[q]
        if k == kb + 1:
            vb_next = v
        if v > best:
            best = v
            kb = k
            vb_prev = prev
            vb_next = -1e300
        prev = v
    if 0 < kb < ns and vb_next > -1e300:
        den = vb_prev - 2.0 * best + vb_next
        if den < 0.0:
            best = best - 0.125 * (vb_next - vb_prev) ** 2 / den
    return best


# ------------------------------------------------------------------------------------------- driver

# cfg: [h_max, thr, tol_eps, newton_max, max_steps, margin_rel, predict]
# ST (int64): 0 steps accepted, 1 step attempts (incl. re-steps), 2 rhs evals, 3 events,
#             4 impacts, 5 searches, 6 root failures, 7 status (0 ok, 1 max steps, 2 nonfinite),
#             8 predicted-first steps, 9 wasted candidate steps
NSTAT = 10


@jit(internal=True)
def _node_dd(z, n, cs, hthr, ddosc):
    """Second theta-derivative of the unresolved oscillation at a node (see _node_osc)."""
    lam, kind, reps, nrep, gv = cs.lam, cs.kind, cs.reps, cs.nrep, cs.gv
    for j in range(4):
        ddosc[j] = 0.0
    for r in range(nrep):
        m = reps[r]
        al = abs(lam[m])
        if al <= LAM_SLOW or al <= hthr:
            continue
        kd = kind[m]
        wgt = 2.0 if kd == 1 else 1.0
        w = _zget(z, m, kd) + _zget(n, m, kd) / lam[m]
        for j in range(4):
            ddosc[j] += wgt * (gv[j, m] * w * lam[m] * lam[m]).real


@jit(internal=True)
def _check_step(cs, h, start, end, hthr, tol, mrel, pin, scr, ST, nper):
    """Safety check of a computed step [0, h] for every tether: returns (j, t) of the earliest
    predicted wrong-sign crossing, or (-1, 2h). Tether pin (-1: none) is taken as exactly at zero at
    the end (a located root): only an earlier crossing of it counts."""
    e0, e1, o0 = start.e0, start.e1, start.osc
    g0, g1, o1 = end.g0, end.g1, end.osc
    tcross = 2.0 * h
    jcross = -1
    kcross = 0
    for j in range(4):
        taut = (cs.S >> j) & 1 == 1
        gend = 0.0 if j == pin else g0[j]
        s0 = e0[j] - o0.osc[j]
        d0 = e1[j] - o0.dosc[j]
        s1 = gend - o1.osc[j]
        d1 = g1[j] - o1.dosc[j]
        lo, hi = _herm_extrema(s0, d0, s1, d1, h)
        amp = max(o0.amp[j], o1.amp[j])
        marg = mrel * (amp + max(o0.ampr[j], o1.ampr[j]))
        end_bad = (gend < -tol) if taut else (gend > tol)
        if taut:
            safe = (lo - amp - marg >= -tol) and not end_bad
        else:
            safe = (hi + amp + marg <= tol) and not end_bad
        if safe:
            continue
        ST[ST_SEARCHES] += 1
        tc, kd = _pred_search(j, taut, (s0, d0, s1, d1), h, cs, hthr, start, end, tol, scr, marg + tol, nper)
        if end_bad and kd != 1:
            tc = h if kd == 0 else tc
            kd = 1
        if j == pin and tc >= 0.98 * h:
            continue
        if tc >= 0.0 and tc < tcross:
            tcross = tc
            jcross = j
            kcross = kd
    return jcross, tcross, kcross


@jit(internal=True)
def _predict_start(cs, h, start, ddosc0, hthr, tol, mrel, scr):
    """Before stepping: earliest crossing predicted from the start state alone (quadratic Taylor
    smooth part + unresolved modes as sinusoids with the start amplitudes). Returns (j, t) or (-1, 2h)."""
    e0, e1, e2, o0, z0, n0 = start.e0, start.e1, start.e2, start.osc, start.z, start.n
    lw = scr.lw
    c0 = scr.cw[0]
    E = scr.cw[2]
    lwe = scr.cw[3]
    tbest = 2.0 * h
    jbest = -1
    for j in range(4):
        taut = (cs.S >> j) & 1 == 1
        s0 = e0[j] - o0.osc[j]
        d0 = e1[j] - o0.dosc[j]
        dd0 = e2[j] - ddosc0[j]
        amp = o0.amp[j]
        marg = mrel * amp + 0.2 * o0.ampr[j]
        # quadratic extreme over [0, h]
        lo = min(s0, s0 + d0 * h + 0.5 * dd0 * h * h)
        hi = max(s0, s0 + d0 * h + 0.5 * dd0 * h * h)
        if dd0 != 0.0:
            tv = -d0 / dd0
            if 0.0 < tv < h:
                v = s0 + d0 * tv + 0.5 * dd0 * tv * tv
                lo = min(lo, v)
                hi = max(hi, v)
        if taut:
            if lo - amp - marg >= -tol:
                continue
        else:
            if hi + amp + marg <= tol:
                continue
        # scan the prediction
        nu = 0
        wmax = 0.0
        for r in range(cs.nrep):
            m = cs.reps[r]
            al = abs(cs.lam[m])
            if al <= hthr or al <= LAM_SLOW:
                continue
            kd = cs.kind[m]
            wgt = 2.0 if kd == 1 else 1.0
            w0 = _zget(z0, m, kd) + _zget(n0, m, kd) / cs.lam[m]
            c0[nu] = wgt * cs.gv[j, m] * w0
            lw[nu] = cs.lam[m]
            nu += 1
            wmax = max(wmax, al)
        dt = h / 32.0 if nu == 0 else min(h / 8.0, 0.3 / wmax)
        ns = int(math.ceil(h / dt))
        dt = h / ns
        for q in range(nu):
            E[q] = 1.0 + 0.0j
            lwe[q] = cmath.exp(lw[q] * dt)
        v0 = s0 + o0.osc[j]
        armed = (v0 > tol) if taut else (v0 < -tol)
        vprev = v0
        for k in range(1, ns + 1):
            t = k * dt
            if t >= tbest:
                break
            v = s0 + d0 * t + 0.5 * dd0 * t * t
            for q in range(nu):
                E[q] *= lwe[q]
                v += (E[q] * c0[q]).real
            if not armed:
                armed = (v > tol) if taut else (v < -tol)
                vprev = v
                continue
            bad = (v < -tol) if taut else (v > tol)
            if bad:
                tc = t - dt * v / (v - vprev) if v != vprev else t
                if tc < t - dt:
                    tc = t - dt
                if tc < tbest:
                    tbest = tc
                    jbest = j
                break
            vprev = v
    return jbest, tbest



@jit(internal=True)
def _do_step(tau, start, cs, p, thr, mid, end, scr, ST):
    """Take the step [0, tau] from ``start`` (:class:`StepStart`); end state, strain jets and
    oscillation data into ``end`` (:class:`StepEnd`), the start's oscillation data refreshed for this
    step length (``mid``: with the midpoint coupling of the fast modes, :func:`_midpoint_coupling`)."""
    use = False
    if mid:
        _midpoint_coupling(tau, start.z, start.n, cs, thr, p, scr)
        use = True
    _coeffs(cs.lam, cs.reps, cs.nrep, tau, scr.cf)
    _etd_step(start.z, start.n, use, tau, cs, scr.cf, p, scr, end)
    ST[ST_ATTEMPTS] += 1
    ST[ST_RHS] += 4
    _strain_jet(end.y, end.f, p, end.g0, end.g1, end.g2)
    hthr = thr / tau
    _node_osc(start.z, start.n, cs, hthr, start.osc)
    _node_osc(end.z, end.n, cs, hthr, end.osc)


@jit(splice=True)
def _wrong_sign(v, taut, tol):
    return (v < -tol) if taut else (v > tol)


@jit(internal=True)
def _overshoot(tc, lam, reps, nrep):
    wf = 0.0
    for r in range(nrep):
        al = abs(lam[reps[r]])
        if al > LAM_SLOW and al > wf:
            wf = al
    d = 0.05 * tc
    if wf > 0.0:
        d = min(d, 0.05 / wf)
    return d + 1e-15


@jit
def run(y0, S0, p, tab, t_eval, cfg, stop, out):
    """The compiled integrator (:func:`integrate` is its Python entry).

    Parameters
    ----------
    y0 : (8,) float64
        Initial state.
    S0 : int
        Initial contact set, or -1: from the strain signs of ``y0``.
    p : (N_PARAMS,) float64
        Parameter vector (circular orbit).
    tab : ModalTables
        :func:`modal_tables` of ``p``.
    t_eval : (n,) float64
        Increasing output times, rad
        ``t_eval[0]`` is the start.
    cfg : (N_CFG,) float64
        :func:`settings`.
    stop : (3,) float64
        Stop criteria checked at the samples (angle limit rad, breaking strain, minimum separation).
    out : EventOutput
        Out: the samples, peak tensions, counters, final contact set and slack times.

    Returns
    -------
    int
        Number of samples written.
    """
    Y, PT, ST, Sout, FS = out.Y, out.PT, out.ST, out.Sout, out.FS
    h_max = cfg[CFG_H_MAX]
    thr = cfg[CFG_THR]
    tol = cfg[CFG_TOL]
    nmax = int(cfg[CFG_NEWTON_MAX])
    max_steps = int(cfg[CFG_MAX_STEPS])
    mrel = cfg[CFG_MARGIN]
    use_pred = cfg[CFG_PREDICT] > 0.0
    C = p[P_C]
    ntv = t_eval.shape[0]
    e0 = np.empty(4)
    e1 = np.empty(4)
    e2 = np.empty(4)
    f0 = np.empty(8)
    S = S0
    if S < 0:
        contact_rhs(y0, p, 15, f0)
        _strain_jet(y0, f0, p, e0, e1, e2)
        S = 0
        for j in range(4):
            if e0[j] > 0.0 or (e0[j] == 0.0 and e1[j] > 0.0):
                S |= 1 << j
    cs = _contact_set(tab, S)
    x0 = np.empty(8)
    yy0 = np.empty(8)
    z0 = np.empty(8)
    n0 = np.empty(8)
    for i in range(8):
        x0[i] = y0[i] - cs.yref[i]
    for m in range(8):
        acc = 0.0
        for k in range(8):
            acc += cs.PI[m, k] * x0[k]
        z0[m] = acc
    _mrem(z0, cs.S, p, cs.yref, cs.A4, cs.P, cs.PI, x0, yy0, f0, n0)
    ST[ST_RHS] += 1
    _strain_jet(yy0, f0, p, e0, e1, e2)
    for i in range(8):
        Y[0, i] = yy0[i]
    code = check_state_into(yy0, p, stop, np.empty(4), np.empty(4), np.empty(4))
    if code != OK:
        ST[ST_STATUS] = code
        Sout[0] = cs.S
        return 1
    cf = np.empty((8, 6), np.complex128)
    W = np.empty((10, 8))
    J = np.empty((8, 8))
    cp = np.zeros((10, 8), np.complex128)
    zf = np.zeros(8, np.complex128)
    mid = cfg[CFG_MIDPOINT] > 0.0
    cw = np.empty((4, 8), np.complex128)
    lw = np.empty(8, np.complex128)
    z1 = np.empty(8)
    n1 = np.empty(8)
    x1 = np.empty(8)
    y1 = np.empty(8)
    f1 = np.empty(8)
    g0 = np.empty(4)
    g1 = np.empty(4)
    g2 = np.empty(4)
    osc0 = np.empty(4)
    dosc0 = np.empty(4)
    amp0 = np.empty(4)
    ampr0 = np.empty(4)
    ddosc0 = np.empty(4)
    osc1 = np.empty(4)
    dosc1 = np.empty(4)
    amp1 = np.empty(4)
    ampr1 = np.empty(4)
    o0 = NodeOscillation(osc0, dosc0, amp0, ampr0)
    o1 = NodeOscillation(osc1, dosc1, amp1, ampr1)
    start = StepStart(z0, n0, e0, e1, e2, o0)
    end = StepEnd(z1, n1, x1, y1, f1, g0, g1, g2, o1)
    scr = Scratch(cf, W, J, cp, zf, cw, lw)
    t = t_eval[0]
    kout = 1
    pk = np.zeros(4)
    for j in range(4):
        pk[j] = C * e0[j] if ((cs.S >> j) & 1 and e0[j] > 0) else 0.0
    nsteps = 0
    cfh = np.empty((16, 8, 6), np.complex128)
    cfok = np.zeros(16, np.bool_)
    lij = np.empty(4)
    eps_s = np.empty(4)
    ten_s = np.empty(4)
    h_cur = h_max
    t_last_ev = t
    grow = cfg[CFG_GROW]
    nper = cfg[CFG_NPER]
    while kout < ntv:
        t_target = t_eval[kout]
        h = t_target - t
        hit_out = True
        if h > h_cur:
            h = h_cur
            hit_out = False
        hthr = thr / h
        _node_osc(z0, n0, cs, hthr, o0)
        jcross = -1
        tcross = 2.0 * h
        have_step = False
        if use_pred:
            _node_dd(z0, n0, cs, hthr, ddosc0)
            jcross, tcross = _predict_start(cs, h, start, ddosc0, hthr, tol, mrel, scr)
            if jcross >= 0:
                ST[ST_PREDICTED] += 1
        if jcross < 0:
            # ---- full candidate step
            if hit_out:
                _coeffs(cs.lam, cs.reps, cs.nrep, h, cf)
                cfc = cf
            elif h != h_max:
                _coeffs(cs.lam, cs.reps, cs.nrep, h, cf)
                cfc = cf
            else:
                if not cfok[cs.S]:
                    _coeffs(cs.lam, cs.reps, cs.nrep, h, cfh[cs.S])
                    cfok[cs.S] = True
                cfc = cfh[cs.S]
            if mid:
                _midpoint_coupling(h, z0, n0, cs, thr, p, scr)
            _etd_step(z0, n0, mid, h, cs, cfc, p, scr, end)
            ST[ST_ATTEMPTS] += 1
            ST[ST_RHS] += 4
            _strain_jet(y1, f1, p, g0, g1, g2)
            _node_osc(z1, n1, cs, hthr, o1)
            jcross, tcross, _ = _check_step(cs, h, start, end, hthr, tol, mrel, -1, scr, ST, nper)
            have_step = True
            if jcross >= 0:
                ST[ST_WASTED] += 1
        if jcross < 0:
            for j in range(4):
                if (cs.S >> j) & 1:
                    s0 = e0[j] - osc0[j]
                    d0 = e1[j] - dosc0[j]
                    s1 = g0[j] - osc1[j]
                    d1 = g1[j] - dosc1[j]
                    _, hi = _herm_extrema(s0, d0, s1, d1, h)
                    v = C * (hi + max(amp0[j], amp1[j]))
                    if v > pk[j]:
                        v = C * _pred_max(j, (s0, d0, s1, d1), h, cs, hthr, start, end, scr)
                        if v > pk[j]:
                            pk[j] = v
            t = t + h
            if cs.S != 15:
                FS[0] += h
            if cs.S == 0:
                FS[1] += h
            FS[2] += h
            for i in range(8):
                z0[i] = z1[i]
                n0[i] = n1[i]
                yy0[i] = y1[i]
                f0[i] = f1[i]
            for j in range(4):
                e0[j] = g0[j]
                e1[j] = g1[j]
                e2[j] = g2[j]
            ST[ST_STEPS] += 1
            nsteps += 1
            if grow > 0.0:
                h_cur = min(h_max, h_cur * grow)
        else:
            # ---- locate the crossing: bracketed Halley on the step length (re-taking the step from its start)
            hit0 = hit_out
            hit_out = False
            if have_step:
                tau = h
            else:
                tau = min(h, max(tcross + _overshoot(tcross, cs.lam, cs.reps, cs.nrep), 1e-12))
                _do_step(tau, start, cs, p, thr, mid, end, scr, ST)
            crossed = False
            j = -1
            pin = -1
            for _outer in range(64):
                kk, tk, kd = _check_step(cs, tau, start, end, thr / tau, tol, mrel, pin, scr, ST, nper)
                if kk < 0:
                    break  # nothing (else) crosses on [0, tau]
                tk_ = (cs.S >> kk) & 1 == 1
                tn = -1.0
                if kk == pin or kd != 1 or not _wrong_sign(g0[kk], tk_, tol):
                    # predicted inside (or a near miss to verify, or a long window), end still fine: shorten
                    tn = max(tk + (_overshoot(tk, cs.lam, cs.reps, cs.nrep) if kd == 1 else 0.0), 1e-12)
                    if tn >= tau * (1.0 - 1e-9):
                        kb = -1
                        for q in range(4):
                            if q != pin and _wrong_sign(g0[q], (cs.S >> q) & 1 == 1, tol):
                                kb = q
                        if kb < 0:
                            break  # cannot resolve it further: accept (prediction too pessimistic)
                        ST[ST_WASTED] += 1
                        kk = kb
                        tk = 0.5 * tau
                        tk_ = (cs.S >> kk) & 1 == 1
                        tn = -1.0
                if tn > 0.0 and (kk == pin or kd != 1 or not _wrong_sign(g0[kk], tk_, tol)):
                    tau = tn
                    pin = -1
                    _do_step(tau, start, cs, p, thr, mid, end, scr, ST)
                    continue
                # bracket [0, tau] for kk
                j = kk
                taut = tk_
                lo_b = 0.0
                hi_b = tau
                tg = tk if 0.0 < tk < tau else 0.5 * tau
                # Halley from the bracket's end (the computed step ends there): better when the root is near
                ev = g0[j]
                dv = g1[j]
                if dv != 0.0 and ((dv < 0.0) if taut else (dv > 0.0)):
                    den = 1.0 - ev * g2[j] / (2.0 * dv * dv)
                    tH = tau - (ev / dv) / den if den > 0.5 else tau - ev / dv
                    if tau - 3.0 * _overshoot(tau, cs.lam, cs.reps,
                                              cs.nrep) < tH < tau and abs(tH - tk) < 3.0 * _overshoot(
                            tau, cs.lam, cs.reps, cs.nrep):
                        tg = tH
                last = tau
                ok = False
                wprev = hi_b - lo_b
                nslow = 0
                for _it in range(nmax):
                    tau = tg
                    _do_step(tau, start, cs, p, thr, mid, end, scr, ST)
                    last = tau
                    ev = g0[j]
                    dv = g1[j]
                    if abs(ev) <= tol and ((dv < 0.0) if taut else (dv > 0.0)):
                        ok = True
                        break
                    if (ev < 0.0) if taut else (ev > 0.0):
                        hi_b = tau
                    else:
                        lo_b = tau
                    wnow = hi_b - lo_b
                    if wnow <= 4e-16 * hi_b:
                        break
                    if wnow > 0.5 * wprev:
                        nslow += 1
                    else:
                        nslow = 0
                    wprev = wnow
                    tn = -1.0
                    if nslow < 2 and dv != 0.0:
                        den = 1.0 - ev * g2[j] / (2.0 * dv * dv)
                        tn = tau - (ev / dv) / den if den > 0.5 else tau - ev / dv
                    if not (lo_b < tn < hi_b):
                        tn = 0.5 * (lo_b + hi_b)
                        nslow = 0
                    tg = tn
                if not ok:
                    ST[ST_ROOT_FAIL] += 1
                    if last != hi_b:
                        tau = hi_b
                        _do_step(tau, start, cs, p, thr, mid, end, scr, ST)
                pin = j
            else:
                ST[ST_UNRESOLVED] += 1
            if pin >= 0:
                j = pin
                crossed = True
            if not crossed:
                # accept [0, tau]; a tether left on the wrong side (should not happen) is switched late
                for q in range(4):
                    if _wrong_sign(g0[q], (cs.S >> q) & 1 == 1, tol):
                        j = q
                        crossed = True
                        ST[ST_ROOT_FAIL] += 1
                        break
            if crossed:
                taut = (cs.S >> j) & 1 == 1
            if hit0 and tau == h:
                hit_out = True
            for jj in range(4):
                if (cs.S >> jj) & 1:
                    s0 = e0[jj] - osc0[jj]
                    d0 = e1[jj] - dosc0[jj]
                    s1 = g0[jj] - osc1[jj]
                    d1 = g1[jj] - dosc1[jj]
                    _, hi = _herm_extrema(s0, d0, s1, d1, tau)
                    v = C * (hi + max(amp0[jj], amp1[jj]))
                    if v > pk[jj]:
                        v = C * _pred_max(jj, (s0, d0, s1, d1), tau, cs, thr / tau, start, end, scr)
                        if v > pk[jj]:
                            pk[jj] = v
            t = t + tau
            if cs.S != 15:
                FS[0] += tau
            if cs.S == 0:
                FS[1] += tau
            FS[2] += tau
            ST[ST_STEPS] += 1
            nsteps += 1
            if crossed and grow > 0.0:
                h_cur = min(h_max, max(grow * (t - t_last_ev), h_max * cfg[CFG_H_FLOOR]))
                t_last_ev = t
            if crossed:
                cs = _contact_set(tab, cs.S ^ (1 << j))
                ST[ST_EVENTS] += 1
                if not taut:
                    ST[ST_IMPACTS] += 1
                for m in range(8):
                    acc = 0.0
                    for k in range(8):
                        acc += cs.PI[m, k] * x1[k]
                    z0[m] = acc
                _mrem(z0, cs.S, p, cs.yref, cs.A4, cs.P, cs.PI, x1, yy0, f0, n0)
                ST[ST_RHS] += 1
                _strain_jet(yy0, f0, p, e0, e1, e2)
            else:
                for i in range(8):
                    z0[i] = z1[i]
                    n0[i] = n1[i]
                    yy0[i] = y1[i]
                    f0[i] = f1[i]
                for jj in range(4):
                    e0[jj] = g0[jj]
                    e1[jj] = g1[jj]
                    e2[jj] = g2[jj]
        finite = True
        for i in range(8):
            finite = finite and math.isfinite(yy0[i])
        if not finite:  # no sample is written from a non-finite state
            ST[ST_STATUS] = NONFINITE
            break
        if hit_out:
            t = t_target
            for i in range(8):
                Y[kout, i] = yy0[i]
            for j in range(4):
                PT[kout - 1, j] = pk[j]
                pk[j] = C * e0[j] if ((cs.S >> j) & 1 and e0[j] > 0) else 0.0
            kout += 1
            code = check_state_into(yy0, p, stop, lij, eps_s, ten_s)
            if code != OK:
                ST[ST_STATUS] = code
                break
        if nsteps > max_steps:
            ST[ST_STATUS] = MAX_STEPS
            break
    Sout[0] = cs.S
    return kout


@jit(parallel=True)
def run_batch(Y0, S0, p, tab, t_eval, cfg, stop, out, n_done):
    """:func:`run` for many initial states of one system on numba's threads (``prange``).

    Parameters
    ----------
    Y0 : (m, 8) float64
        Initial states.
    S0 : (m,) int64
        Initial contact sets (-1: from the strain signs).
    p, tab, t_eval, cfg, stop :
        As for :func:`run` (shared).
    out : EventOutput
        Out, one row per system: Y (m, n, 8), PT (m, n - 1, 4), ST (m, N_STATS), Sout (m,), FS (m, N_FS).
    n_done : (m,) int64
        Out: the samples written per system.
    """
    for b in prange(Y0.shape[0]):
        n_done[b] = run(Y0[b], S0[b], p, tab, t_eval, cfg, stop,
                        EventOutput(out.Y[b], out.PT[b], out.ST[b], out.Sout[b:b + 1], out.FS[b]))


# ------------------------------------------------------------------------------------------- Python side
def root_tolerance(C: float) -> float:
    """Strain tolerance of a located switch.

    Parameters
    ----------
    C : float
        Rigidity parameter.

    Returns
    -------
    float
        3e-13 sqrt(1e8 / C), at least 1e-15: a tension error of order 3e-5 sqrt(C / 1e8), units
        of m2 L_ref Omega^2.
    """
    return max(1e-15, 3e-13 * math.sqrt(1e8 / C))


def settings(C: float, steps_per_orbit: float | None = None, max_steps: int = 50_000_000,
             midpoint: bool = True) -> np.ndarray:
    """The integrator's settings vector ``cfg`` (:data:`N_CFG`,) read by :func:`run`.

    Parameters
    ----------
    C : float
        Rigidity parameter (sets the root tolerance, :func:`root_tolerance`).
    steps_per_orbit : float, optional
        The step bound is 2 pi / steps_per_orbit (rad of orbit), in [4, 1e7]; default
        :func:`default_steps_per_orbit`.
    max_steps : int
        Step budget of one call (accepted steps).
    midpoint : bool
        Integrate the coupling of the modes a step does not resolve exactly, from the linearization
        at the step's midpoint; False: the plain frozen split.

    Returns
    -------
    (N_CFG,) float64
    """
    if steps_per_orbit is None:
        steps_per_orbit = default_steps_per_orbit(C)
    if not (math.isfinite(steps_per_orbit) and 4.0 <= steps_per_orbit <= 1e7):
        raise ValueError(f"steps_per_orbit={steps_per_orbit!r} is outside the allowed range [4, 1e7]")
    cfg = np.empty(N_CFG)
    cfg[CFG_H_MAX] = 2.0 * math.pi / steps_per_orbit
    cfg[CFG_THR] = 1.0  # a mode is unresolved by a step h when |lambda| h > 1
    cfg[CFG_TOL] = root_tolerance(C)
    cfg[CFG_NEWTON_MAX] = 80
    cfg[CFG_MAX_STEPS] = max_steps
    cfg[CFG_MARGIN] = 0.02  # relative margin of the strain bound
    cfg[CFG_PREDICT] = 0.0  # no start-only prediction before each step
    cfg[CFG_GROW] = 2.0  # step growth after an event
    cfg[CFG_NPER] = 3.0  # sampled search windows span at most this many fast periods
    cfg[CFG_H_FLOOR] = 1.0 / 32.0  # first step after an event: at least h_max / 32
    cfg[CFG_MIDPOINT] = 1.0 if midpoint else 0.0
    return cfg


def contact_set(y: np.ndarray, params: SystemParams) -> int:
    """The contact set of a state from its strain signs (a zero strain counts as taut when it is
    growing).

    Parameters
    ----------
    y : (8,) float64
        State.
    params : SystemParams
        The system.

    Returns
    -------
    int
        Bitmask of the taut tethers (bit j: tether 11, 12, 21, 22).
    """
    p = params.as_array()
    f = np.empty(8)
    e0, e1, e2 = np.empty(4), np.empty(4), np.empty(4)
    contact_rhs(np.ascontiguousarray(y, dtype=float), p, ALL_TAUT, f)
    _strain_jet_py(np.ascontiguousarray(y, dtype=float), f, p, e0, e1, e2)
    return int(sum(1 << j for j in range(4) if e0[j] > 0.0 or (e0[j] == 0.0 and e1[j] > 0.0)))


@jit
def _strain_jet_py(y, f, p, e0, e1, e2):
    _strain_jet(y, f, p, e0, e1, e2)


class EventRun(NamedTuple):
    """Result of :func:`integrate`.

    Attributes
    ----------
    n_done : int
        Samples written.
    status : int
        Status code (:data:`~twinsat_gym.dynamics.integrators.STATUS_MESSAGES`; 0 completed).
    final_set : int
        The contact set at the end.
    peak : (n_done - 1, 4) float64
        Peak tension per tether between consecutive samples, units of m2 L_ref Omega^2.
    stats : dict
        The counters, by :data:`STAT_NAMES`.
    slack_fraction, all_slack_fraction : float
        Fractions of the time with some / all tethers slack.
    """

    n_done: int
    status: int
    final_set: int
    peak: np.ndarray
    stats: dict
    slack_fraction: float
    all_slack_fraction: float


def integrate(params: SystemParams, y0, t_eval, Y, S0: int = -1, stop=None,
              steps_per_orbit: float | None = None, max_steps: int = 50_000_000,
              midpoint: bool = True) -> EventRun:
    """Integrate the passive circular model with tension-only tethers over ``t_eval``.

    Parameters
    ----------
    params : SystemParams
        The system
        circular orbit (``eccentricity == 0``).
    y0 : (8,) float64
        Initial state.
    t_eval : (n,) float64
        Increasing output times, rad of orbit
        ``t_eval[0]`` is the start.
    Y : (n, 8) float64
        Out: the states at ``t_eval`` (rows ``[:n_done]`` valid).
    S0 : int
        Initial contact set (bitmask, 0..15), or -1: from the strain signs of ``y0``.
    stop : (3,) float64, optional
        (angle limit (rad), breaking strain, minimum separation (L_ref)), checked at the samples;
        default none.
    steps_per_orbit, max_steps, midpoint : see :func:`settings`.

    Returns
    -------
    EventRun
    """
    if params.eccentricity != 0.0:
        raise ValueError(f"eccentricity={params.eccentricity:g}: the events method needs the circular orbit "
                         "(allowed value 0)")
    if isinstance(S0, bool) or not isinstance(S0, (int, np.integer)) or not -1 <= S0 < N_SETS:
        raise ValueError(f"S0={S0!r} must be an integer contact set in [0, {N_SETS - 1}] or -1")
    p = params.as_array()
    tab = modal_tables(params)
    t_eval = np.ascontiguousarray(t_eval, dtype=float)
    if t_eval.ndim != 1 or t_eval.shape[0] < 2 or not np.all(np.diff(t_eval) > 0.0):
        raise ValueError("t_eval must be an increasing 1-D array of at least 2 times")
    if Y.shape != (t_eval.shape[0], 8):
        raise ValueError(f"Y must have shape ({t_eval.shape[0]}, 8), got {Y.shape}")
    stop = np.array([math.inf, math.inf, 0.0]) if stop is None else np.ascontiguousarray(stop, dtype=float)
    cfg = settings(params.C, steps_per_orbit, max_steps, midpoint)
    PT = np.zeros((t_eval.shape[0] - 1, 4))
    ST = np.zeros(N_STATS, np.int64)
    Sout = np.zeros(1, np.int64)
    FS = np.zeros(N_FS)
    n = run(np.ascontiguousarray(y0, dtype=float), int(S0), p, tab, t_eval, cfg, stop, EventOutput(Y, PT, ST, Sout, FS))
    stats = {k: int(v) for k, v in zip(STAT_NAMES, ST, strict=True)}
    total = FS[FS_TOTAL]
    return EventRun(n_done=int(n), status=int(ST[ST_STATUS]), final_set=int(Sout[0]), peak=PT[:max(n - 1, 0)],
                    stats=stats, slack_fraction=float(FS[FS_SOME_SLACK] / total) if total > 0 else 0.0,
                    all_slack_fraction=float(FS[FS_ALL_SLACK] / total) if total > 0 else 0.0)


class EventBatch(NamedTuple):
    """Result of :func:`integrate_batch`, one row per system.

    Attributes
    ----------
    state : (m, n, 8) float64
        States at the output times (rows ``[:n_done[b]]`` valid).
    n_done, status, final_set : (m,) int64
        Samples written, status codes, final contact sets.
    peak : (m, n - 1, 4) float64
        Peak tension per tether between samples, units of m2 L_ref Omega^2.
    stats : (m, N_STATS) int64
        The counters (columns :data:`STAT_NAMES`).
    slack_fraction : (m,) float64
        Fraction of the time with some tether slack.
    """

    state: np.ndarray
    n_done: np.ndarray
    status: np.ndarray
    final_set: np.ndarray
    peak: np.ndarray
    stats: np.ndarray
    slack_fraction: np.ndarray


def integrate_batch(params: SystemParams, Y0, t_eval, S0=None, stop=None,
                    steps_per_orbit: float | None = None, max_steps: int = 50_000_000) -> EventBatch:
    """:func:`integrate` for many initial states of one system, on numba's threads.

    Parameters
    ----------
    params : SystemParams
        The system (circular orbit).
    Y0 : (m, 8) float64
        Initial states.
    t_eval : (n,) float64
        Increasing output times, rad of orbit, shared.
    S0 : (m,) int, optional
        Initial contact sets (default: from the strain signs).
    stop, steps_per_orbit, max_steps :
        As for :func:`integrate`.

    Returns
    -------
    EventBatch
        Each system's rows equal its own :func:`integrate` run bit for bit.
    """
    if params.eccentricity != 0.0:
        raise ValueError(f"eccentricity={params.eccentricity:g}: the events method needs the circular orbit "
                         "(allowed value 0)")
    Y0 = np.ascontiguousarray(Y0, dtype=float)
    if Y0.ndim != 2 or Y0.shape[1] != 8 or Y0.shape[0] < 1:
        raise ValueError(f"Y0 must have shape (m, 8) with m >= 1, got {Y0.shape}")
    m = Y0.shape[0]
    S0 = np.full(m, -1, np.int64) if S0 is None else np.ascontiguousarray(S0, dtype=np.int64)
    if S0.shape != (m,) or np.any(S0 < -1) or np.any(S0 >= N_SETS):
        raise ValueError(f"S0 must be {m} contact sets in [0, {N_SETS - 1}] or -1")
    t_eval = np.ascontiguousarray(t_eval, dtype=float)
    if t_eval.ndim != 1 or t_eval.shape[0] < 2 or not np.all(np.diff(t_eval) > 0.0):
        raise ValueError("t_eval must be an increasing 1-D array of at least 2 times")
    stop = np.array([math.inf, math.inf, 0.0]) if stop is None else np.ascontiguousarray(stop, dtype=float)
    n = t_eval.shape[0]
    Y = np.empty((m, n, 8))
    PT = np.zeros((m, n - 1, 4))
    ST = np.zeros((m, N_STATS), np.int64)
    Sout = np.zeros(m, np.int64)
    FS = np.zeros((m, N_FS))
    n_done = np.zeros(m, np.int64)
    run_batch(Y0, S0, params.as_array(), modal_tables(params), t_eval, settings(params.C, steps_per_orbit, max_steps),
              stop, EventOutput(Y, PT, ST, Sout, FS), n_done)
    total = FS[:, FS_TOTAL]
    frac = np.divide(FS[:, FS_SOME_SLACK], total, out=np.zeros(m), where=total > 0)
    return EventBatch(state=Y, n_done=n_done, status=ST[:, ST_STATUS].copy(), final_set=Sout, peak=PT, stats=ST,
                      slack_fraction=frac)
