"""Three-axis stability maps, margins, critical offsets and Floquet multipliers of the spatial model
(``twinsat_gym.spatial.stability``, ``twinsat_gym.spatial.floquet``; ``docs/three-axis.md``), against
independent truths:

* the map's verdict equals that of the eigenvalues computed directly at sampled points;
* in the decoupled limit (the paper's geometry, whose tethers give no first-order roll or yaw
  stiffness) the map recovers the classical gravity-gradient regions of a rigid satellite
  (Lagrange and DeBra-Delp) in the (k1, k3) plane, with the pitch held by the tethers;
* the stiffness matrix from the Jacobian is symmetric and equals the Hessian of the compiled
  energy function; no attachment vectors give the tethers a first-order yaw stiffness;
* the critical offsets bracket the change of verdict;
* at e = 0 the spatial Floquet multipliers are exp(2 pi lambda) of the circular eigenvalues, and on
  the planar subspace at e > 0 they equal the planar model's Floquet multipliers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import twinsat_gym as tg
from twinsat_gym import spatial
from twinsat_gym.analysis import floquet as planar_floquet
from twinsat_gym.spatial import SpatialParams, model
from twinsat_gym.spatial import periodic as sfl
from twinsat_gym.spatial import stability as st


def _textbook_roll_yaw_stable(k1, k3):
    """A free rigid satellite's roll-yaw on a circular orbit (e.g. P. C. Hughes, Spacecraft Attitude
    Dynamics, 1986, ch. 9): s^4 + (1 + 3 k1 + k1 k3) s^2 + 4 k1 k3 = 0 has imaginary roots only."""
    b = 1 + 3 * k1 + k1 * k3
    return k1 * k3 > 0 and b > 0 and b * b > 16 * k1 * k3


def _direct_stable(sp_):
    return np.max(np.linalg.eigvals(model.jacobian(sp_)).real) <= 1e-6


def test_map_verdict_equals_direct_eigenvalues():
    pl = tg.SystemParams()
    m = st.stability_map(pl, x=("h", [0.0, 0.3, 0.45, 0.5, 0.8]), y=("jz", [0.3, 0.5, 0.9, 1.2]))
    assert m.stable.shape == (4, 5) and m.valid.all()
    assert m.stable.any() and not m.stable.all()
    for iy, jz in enumerate(m.y):
        for ix, h in enumerate(m.x):
            sp_ = spatial.radial_attachments(SpatialParams(pl, jz1=jz, jz2=jz), h)
            assert m.stable[iy, ix] == _direct_stable(sp_), (h, jz)
            w = np.linalg.eigvals(model.jacobian(sp_))
            assert m.growth[iy, ix] == pytest.approx(np.max(w.real), abs=1e-9)
            if not m.stable[iy, ix]:
                assert m.margin[iy, ix] == pytest.approx(-np.max(w.real), abs=1e-9)
            else:
                # the margin of a stable point never exceeds its lowest frequency
                assert 0.0 <= m.margin[iy, ix] <= np.min(np.abs(w.imag[np.abs(w.imag) > 1e-9])) + 1e-9
    rows = m.rows()
    assert len(rows) == 20 and set(rows[0]) >= {"h", "jz", "stable", "margin", "mode", "taut"}
    # the distance to the nearest grid point of the other verdict, along each axis
    dx, dy = m.boundary_distance("x"), m.boundary_distance("y")
    for iy in range(m.y.size):
        for ix in range(m.x.size):
            other = [abs(m.x[j] - m.x[ix]) for j in range(m.x.size) if m.stable[iy, j] != m.stable[iy, ix]]
            assert dx[iy, ix] == (min(other) if other else np.inf)
            other = [abs(m.y[j] - m.y[iy]) for j in range(m.y.size) if m.stable[j, ix] != m.stable[iy, ix]]
            assert dy[iy, ix] == (min(other) if other else np.inf)
    assert np.isfinite(dx).any() and np.isfinite(dy).any()


def test_map_recovers_the_classical_regions_in_the_decoupled_limit():
    # the paper's geometry: the tethers hold pitch, roll and yaw are each satellite's own
    # gravity-gradient motion; so three-axis stability is the classical roll-yaw region in (k1, k3)
    k1s = [-0.95, -0.6, -0.3, -0.1, -0.04, -0.02, 0.1, 0.3, 0.6, 0.95]
    k3s = [-0.95, -0.9, -0.6, -0.3, 0.1, 0.3, 0.6, 0.95]
    m = st.stability_map(tg.SystemParams(), x=("k1", k1s), y=("k3", k3s))
    assert m.valid.all()
    counts = {"lagrange": 0, "pitch-by-tethers": 0, "debra-delp": 0, "unstable": 0}
    for iy, k3 in enumerate(m.y):
        for ix, k1 in enumerate(m.x):
            b = 1 + 3 * k1 + k1 * k3
            if min(abs(k1 * k3), abs(b * b - 16 * k1 * k3), abs(b)) < 1e-2:
                continue  # on a boundary
            expected = _textbook_roll_yaw_stable(k1, k3)
            assert m.stable[iy, ix] == expected, (k1, k3)
            if expected and k1 > 0:  # both gravity-gradient stiffnesses positive: an energy minimum
                assert m.definite[iy, ix] and m.margin[iy, ix] > 0
                counts["lagrange" if k1 > k3 else "pitch-by-tethers"] += 1
            elif expected:
                assert not m.definite[iy, ix]  # gyroscopic stabilization (DeBra-Delp)
                counts["debra-delp"] += 1
            else:
                assert m.margin[iy, ix] < 0 and m.mode[iy, ix] in ("roll1", "yaw1", "roll2", "yaw2")
                counts["unstable"] += 1
    # every region sampled; the tethers also hold the pitch of free-body-unstable k1 < k3
    assert min(counts.values()) >= 1, counts


def test_stiffness_is_the_energy_hessian():
    sp_ = st.cross_track_attachments(tg.SystemParams(), 0.2, 0.7)
    K = st.stiffness(sp_)
    J = model.jacobian(sp_)
    K_raw = -st.mass_matrix(sp_) @ J[9:, :9]
    assert np.max(np.abs(K_raw - K_raw.T)) < 1e-6 * np.max(np.abs(K))
    # Hessian of the compiled energy function (the Jacobi integral) at rest, central differences
    p = sp_.as_array()
    y0 = spatial.equilibrium_state(sp_)
    H = np.empty((9, 9))
    d = 1e-4
    for i in range(9):
        for j in range(9):
            acc = 0.0
            for si, sj, c in ((1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1)):
                y = y0.copy()
                y[i] += si * d
                y[j] += sj * d
                acc += c * model.energy(0.0, y, p)
            H[i, j] = acc / (4 * d * d)
    np.testing.assert_allclose(K, H, rtol=0, atol=2e-4 * np.max(np.abs(K)))
    # the mass matrix: symmetric positive definite
    M = st.mass_matrix(sp_)
    assert np.allclose(M, M.T) and np.min(np.linalg.eigvalsh(M)) > 0


@pytest.mark.parametrize("w, h, along", [(0.0, 0.0, True), (0.0, 0.9, True), (0.3, 0.5, True), (0.4, 0.8, False)])
def test_tethers_give_no_yaw_stiffness(w, h, along):
    # every tether runs to the other satellite's centre, which lies on this satellite's yaw axis:
    # whatever the attachment points, the yaw stiffness is the gravity gradient's (Ix - Iz) Omega^2
    # (the textbook yaw'' + k3 yaw = 0, k3 = (Ix - Iz)/Iy)
    jz = 0.6
    planar = tg.SystemParams(Ir1=0.5, Ir2=0.5, g=2.0)
    sp_ = st.cross_track_attachments(SpatialParams(planar, jz1=jz, jz2=jz), w, h, along)
    K = st.stiffness(sp_)
    yaw1, yaw2 = model.COORDINATES.index("yaw1"), model.COORDINATES.index("yaw2")
    assert K[yaw1, yaw1] == pytest.approx(1 - jz, rel=1e-6)
    assert K[yaw2, yaw2] == pytest.approx((1 - jz) / sp_.planar.g, rel=1e-6)


def test_margin_of_a_definite_point_is_its_lowest_frequency():
    pt = st.stability_margin(spatial.radial_attachments(tg.SystemParams(), 1.0))
    assert pt.stable and pt.definite and np.all(pt.signature > 0)
    assert pt.margin == pytest.approx(pt.frequencies[0], abs=1e-12)
    assert pt.mode in ("yaw1", "yaw2")


def test_krein_signature_of_a_gyroscopically_stable_point():
    # DeBra-Delp: both roll and yaw stiffnesses negative, stable by the gyroscopic coupling;
    # its roll-yaw modes have opposite energies and the margin is their frequency gap or less
    Ir, jz = st.classical_inertia(-0.05, -0.9)
    pt = st.stability_margin(SpatialParams(tg.SystemParams(Ir1=Ir, Ir2=Ir), jz1=jz, jz2=jz))
    assert pt.stable and not pt.definite
    assert np.any(pt.signature < 0) and np.any(pt.signature > 0)
    neg = pt.frequencies[pt.signature < 0]
    pos = pt.frequencies[pt.signature > 0]
    gap = min(abs(a - b) for a in neg for b in pos)
    assert pt.margin == pytest.approx(min(gap, pt.frequencies[0]), abs=1e-12)


def test_critical_radial_offset_brackets_the_change():
    pl = tg.SystemParams(Ir1=0.8, Ir2=0.8)
    h_cr = st.critical_radial_offset_curve(SpatialParams(pl, jz1=0.6, jz2=0.6), "jz", [0.6], tol=1e-6)[0]
    assert h_cr == pytest.approx(spatial.critical_radial_offset(SpatialParams(pl, jz1=0.6, jz2=0.6)), abs=2e-6)
    sp_ = SpatialParams(pl, jz1=0.6, jz2=0.6)
    assert not st.stability_margin(spatial.radial_attachments(sp_, h_cr - 1e-4)).stable
    assert st.stability_margin(spatial.radial_attachments(sp_, h_cr + 1e-4)).stable
    # no stabilizing radial offset when the roll inertia exceeds the pitch one (yaw divergence)
    assert math.isnan(st.critical_radial_offset_curve(pl, "jz", [1.3])[0])


def test_critical_cross_track_offset_brackets_the_change():
    pl = tg.SystemParams()
    h = 0.6  # above h_cr = 0.476 at w = 0: a cross-track offset erodes the roll stiffness
    w_cr = st.critical_cross_track_offset(pl, h=h, w_max=1.0, tol=1e-6)
    assert 0.01 < w_cr < 0.5
    assert st.stability_margin(st.cross_track_attachments(pl, w_cr - 1e-4, h)).stable
    assert not st.stability_margin(st.cross_track_attachments(pl, w_cr + 1e-4, h)).stable
    # at h = 0 no cross-track offset stabilizes the paper's satellites
    with pytest.raises(ValueError, match="w_max"):
        st.critical_cross_track_offset(pl, h=0.0, w_max=2.0)


def test_cross_track_geometry():
    sp_ = st.cross_track_attachments(tg.SystemParams(a_hat=0.1), 0.2, 0.3)
    np.testing.assert_allclose(sp_.d, [[-0.2, 0.3, -0.1], [0.2, 0.3, 0.1], [0.2, -0.3, 0.1], [-0.2, -0.3, -0.1]])
    np.testing.assert_allclose(spatial.equilibrium(sp_)[[0, 1, 2, 4, 5, 6, 7, 8]], 0.0, atol=1e-10)
    across = st.cross_track_attachments(tg.SystemParams(), 0.2, 0.3, along=False)
    assert np.all(across.d[:, 2] == 0.0)
    np.testing.assert_allclose(st.cross_track_attachments(tg.SystemParams(), 0.0, 0.4).d,
                               spatial.radial_attachments(tg.SystemParams(), 0.4).d)
    # a pair farther from its centre than the other satellite's, at equal unstretched lengths, leaves
    # the nearer pair slack at the equilibrium: flagged
    d = spatial.planar_attachments(tg.SystemParams())
    d[2:, 2] = 0.0
    d[2, 0], d[3, 0] = 0.3, -0.3
    assert not st.stability_margin(SpatialParams(tg.SystemParams(), attachments=d)).taut
    assert st.stability_margin(spatial.radial_attachments(tg.SystemParams(), 0.3)).taut
    Ir, jz = st.classical_inertia(0.3, -0.2)
    jy = Ir + jz
    assert (1 - jy) / jz == pytest.approx(0.3) and (1 - jz) / jy == pytest.approx(-0.2)


def test_bad_input():
    with pytest.raises(ValueError, match="name"):
        st.with_value(tg.SystemParams(), "Iz", 1.0)
    with pytest.raises(ValueError, match="k1"):
        st.classical_inertia(1.5, 0.0)
    with pytest.raises(ValueError, match="axis"):
        st.stability_map(tg.SystemParams(), x=("h", [0.0]), y=("banana", [1.0]))
    with pytest.raises(ValueError, match="x="):
        st.stability_map(tg.SystemParams(), x="h", y=("jz", [1.0]))
    with pytest.raises(ValueError, match="y:"):
        st.stability_map(tg.SystemParams(), x=("h", [0.0]), y=("jz", [np.nan]))
    with pytest.raises(ValueError, match="axis"):
        st.stability_map(tg.SystemParams(), x=("h", [0.0]), y=("jz", [1.0])).boundary_distance("z")
    with pytest.raises(ValueError, match="jz1"):
        st.with_value(tg.SystemParams(Ir1=0.5, Ir2=0.5), "jz", 0.1)
    with pytest.raises(ValueError, match="block"):
        sfl.SpatialFloquet.block_multipliers(None, "pitch")
    with pytest.raises(ValueError, match="samples"):
        sfl.floquet(tg.SystemParams(), samples=7)


# --------------------------------------------------------------------------- Floquet
def test_floquet_at_zero_eccentricity_is_the_exponential_of_the_eigenvalues():
    sp_ = spatial.radial_attachments(tg.SystemParams(), 1.0)
    f = sfl.floquet(sp_)
    assert f.converged and f.taut and f.stable and f.planar_orbit
    lam = np.linalg.eigvals(model.jacobian(sp_))
    expected = np.exp(2 * math.pi * lam)
    for mu in f.multipliers:
        assert np.min(np.abs(mu - expected)) < 1e-5
    assert f.max_modulus == pytest.approx(1.0, abs=1e-6)
    # and an unstable equilibrium: the growth rate of the roll divergence (a perturbation grows by
    # 4e4 over the orbit, so the central differences are less accurate there)
    g = sfl.floquet(tg.SystemParams())
    assert not g.stable
    assert math.log(g.out_of_plane_max_modulus) / (2 * math.pi) == pytest.approx(
        spatial.linear_modes(tg.SystemParams()).growth, rel=1e-4)


def test_planar_subspace_floquet_equals_the_planar_model():
    pl = tg.SystemParams(eccentricity=0.01)
    f = sfl.floquet(SpatialParams(pl))
    ref = planar_floquet(pl)
    assert f.converged and f.planar_orbit and ref.stable
    np.testing.assert_allclose(f.state0[list(sfl.PLANAR_STATE)], ref.orbit.state0, rtol=0, atol=1e-9)
    mine = f.block_multipliers("planar")
    for mu in ref.multipliers:
        assert np.min(np.abs(mine - mu)) < 1e-5
    assert f.planar_max_modulus == pytest.approx(1.0, abs=1e-6)
    # the paper's geometry: roll diverges on the elliptic orbit too
    assert not f.stable and f.out_of_plane_max_modulus > 1e4


def test_spatial_critical_eccentricity_brackets_the_out_of_plane_tongue():
    # the radial design h = 1: the two yaw frequencies (0.513, 0.526 per orbit) make 2 omega and
    # omega_1 + omega_2 close to 1, a parametric resonance with the orbit that the eccentricity opens
    sp_ = spatial.radial_attachments(tg.SystemParams(), 1.0)
    e_cr = sfl.critical_eccentricity(sp_, bracket=(0.01, 0.025), step=0.015, rtol=0.02)
    assert 0.01 < e_cr < 0.025
    lo = sfl.floquet(sp_.replace(planar=sp_.planar.replace(eccentricity=0.95 * e_cr)))
    hi = sfl.floquet(sp_.replace(planar=sp_.planar.replace(eccentricity=1.1 * e_cr)))
    assert lo.stable and not hi.stable
    assert hi.taut and hi.planar_max_modulus < 1 + sfl.FLOQUET_TOL < hi.out_of_plane_max_modulus
