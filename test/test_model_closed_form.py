"""Closed-form checks of the lumped-mass shaft model (issue 2).

Sources: Euler-Bernoulli pinned-pinned beam, w_n = (n pi / L)^2 sqrt(EI / (rho A)) (any vibration
text, e.g. Rao, Mechanical Vibrations, table 8.3); rigid rotor on isotropic springs with
gyroscopics (Friswell et al. 2010, ch. 3): Id w^2 -/+ Ip Omega w - k_t = 0.
"""
import numpy as np
import pytest
from helpers import uniform_shaft_spec

from rotor_twin.analysis import damped_modes
from rotor_twin.modal import undamped_modes
from rotor_twin.model import build_rotor

# slender: rotary inertia (Rayleigh) shifts mode 4 by (4 pi r_g / L)^2 / 2 = 3e-5 only
L, D, RHO, E = 4.0, 0.01, 7800.0, 2.0e11


def pinned_pinned_frequencies(n_elements, mass_matrix="lumped"):
    k_support = 1e9 * E * (np.pi * D**4 / 64) / L**3        # effectively rigid, free to tilt
    spec = uniform_shaft_spec(L, D, n_elements, bearings=[(0.0, k_support, 0.0, 0.0), (L, k_support, 0.0, 0.0)],
                              mass_matrix=mass_matrix)
    r = build_rotor(spec)
    f = undamped_modes(r.stiffness(0.0), r.M, 8).frequencies_hz
    return f[::2]   # x and y bending planes are degenerate: one of each pair


def closed_form(n):
    area = np.pi * D**2 / 4
    inertia = np.pi * D**4 / 64
    return (n * np.pi / L) ** 2 * np.sqrt(E * inertia / (RHO * area)) / (2 * np.pi)


def test_pinned_pinned_beam_within_half_percent_at_50_elements():
    exact = closed_form(np.arange(1, 5))
    err = np.abs(pinned_pinned_frequencies(50) / exact - 1)
    assert np.all(err < 0.005), err


def test_pinned_pinned_lumped_mass_converges_at_second_order():
    exact = closed_form(np.arange(1, 5))
    errs = [np.abs(pinned_pinned_frequencies(n) / exact - 1) for n in (10, 20, 40, 80)]
    for coarse, fine in zip(errs, errs[1:]):
        assert np.all(fine < coarse), (coarse, fine)
        # the lumped-mass error is second order in the element length: halving l divides it by ~4
        assert np.all((coarse / fine > 3.5) & (coarse / fine < 4.5)), coarse / fine


def test_pinned_pinned_consistent_mass_is_fourth_order_accurate():
    exact = closed_form(np.arange(1, 5))
    err = np.abs(pinned_pinned_frequencies(20, "consistent") / exact - 1)
    assert np.all(err < 2e-4), err


def rigid_rotor(omega_rad_s, k=2.0e4):
    """A stiff 1 m steel shaft (0.8 m diameter) with a disk at mid-span on two isotropic springs.

    The shaft is ~4e6 times stiffer than the springs and ~1e3 times stiffer in bending than the
    gyroscopic moment of the fastest whirl here, so the rotor moves as a rigid body (to ~4e-5)
    whose mass and diametral inertia about the centre are the lumped masses plus the disk.
    """
    spec = uniform_shaft_spec(1.0, 0.8, 4, bearings=[(0.0, k, 0.0, 0.0), (1.0, k, 0.0, 0.0)],
                              disks=[{"name": "disk", "z_m": 0.5, "mass_kg": 100.0, "id_kg_m2": 10.0,
                                      "ip_kg_m2": 40.0}])
    r = build_rotor(spec)
    lam, Q = damped_modes(r, omega_rad_s, 4)
    return r, lam, Q


@pytest.mark.parametrize("omega", [0.0, 50.0, 200.0, 600.0])
def test_rigid_disk_forward_and_backward_whirl(omega):
    k, ip = 2.0e4, 40.0
    r, lam, Q = rigid_rotor(omega, k)
    m = np.diag(r.M)
    m_tot = m[0::4].sum()
    id_tot = m[2::4].sum() + np.sum(m[0::4] * (r.z_m - 0.5) ** 2)
    kt = 2 * k * 0.5**2
    fwd = (ip * omega + np.sqrt((ip * omega) ** 2 + 4 * id_tot * kt)) / (2 * id_tot)
    bwd = (-ip * omega + np.sqrt((ip * omega) ** 2 + 4 * id_tot * kt)) / (2 * id_tot)
    trans = np.sqrt(2 * k / m_tot)
    expected = np.sort([trans, trans, fwd, bwd])
    np.testing.assert_allclose(np.sort(lam.imag), expected, rtol=1e-4)
    if omega > 0:
        # whirl direction of the tilt modes: the disk axis tip moves by (phi, -theta); forward
        # whirl turns the same way as the spin (+z), i.e. counter-clockwise seen from +z.
        node = 2
        for j in range(4):
            for target, sense in ((fwd, 1), (bwd, -1)):
                if abs(lam[j].imag - target) < 1e-4 * target:
                    tip_x, tip_y = Q[4 * node + 3, j], -Q[4 * node + 2, j]
                    # motion Re(v e^{i w t}): counter-clockwise (x = cos, y = sin) has Im(conj(x) y) < 0
                    assert -np.sign(np.imag(np.conj(tip_x) * tip_y)) == sense


def test_gyroscopic_matrix_is_skew_and_only_at_disks(rotor):
    G = rotor.G
    np.testing.assert_array_equal(G, -G.T)
    nodes = {int(np.argmin(np.abs(rotor.z_m - d.z_m))) for d in rotor.spec.disks}
    rows = {i // 4 for i in np.nonzero(np.abs(G).sum(axis=1))[0]}
    assert rows == nodes


def test_static_loads_balance_the_weight():
    spec = uniform_shaft_spec(4.0, 0.1, 20, bearings=[(0.0, 1e9, 0, 0), (2.5, 1e9, 0, 0), (4.0, 1e9, 0, 0)],
                              disks=[{"name": "d", "z_m": 1.0, "mass_kg": 500.0, "id_kg_m2": 1.0, "ip_kg_m2": 2.0}])
    from rotor_twin.model import static_bearing_loads
    r = build_rotor(spec)
    loads = static_bearing_loads(spec, r.z_m, r.M, r.K_shaft, r.bearing_nodes, [0, 0, 0])
    weight = 9.81 * (500.0 + 7800 * np.pi * 0.05**2 * 4.0)
    assert sum(loads) == pytest.approx(weight, rel=1e-10)
