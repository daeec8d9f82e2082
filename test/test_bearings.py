"""Bearing coefficients: speed tables and the short-bearing closed form (issue 2)."""
import numpy as np
import pytest

from rotor_twin.config import ShortBearingSpec, load_model
from rotor_twin.model import build_rotor, short_bearing_point, solve_eccentricity

RPM = np.pi / 30


def test_short_bearing_matches_friswell_worked_example():
    """Friswell et al., Dynamics of Rotating Machines (2010), p. 177: D = 0.1 m, L = 0.03 m,
    c = 0.1 mm, eta = 0.1 Pa s, W = 525 N at 1500 rpm -> eps = 0.2663,
    K = [[12.81, 16.39], [-25.06, 8.82]] MN/m, C = [[232.9, -81.9], [-81.9, 294.9]] kN s/m."""
    sb = ShortBearingSpec(radius_m=0.05, length_m=0.03, radial_clearance_m=1e-4, dynamic_viscosity_pa_s=0.1,
                          speeds_rpm=(1500.0,))
    p = short_bearing_point(sb, 525.0, 1500 * RPM)
    sig3 = np.vectorize(lambda x: float(f"{x:.3g}"))       # the book's values to three significant figures
    assert sig3(p.eccentricity_ratio) == sig3(0.2663)
    np.testing.assert_array_equal(sig3(p.stiffness_n_m / 1e6), sig3([[12.81, 16.39], [-25.06, 8.82]]))
    np.testing.assert_array_equal(sig3(p.damping_n_s_m / 1e3), sig3([[232.9, -81.9], [-81.9, 294.9]]))
    assert p.min_film_thickness_m == pytest.approx(1e-4 * (1 - 0.2663), rel=1e-3)


def test_eccentricity_limits():
    assert solve_eccentricity(1e3) < 1e-3          # lightly loaded / fast: centred journal
    assert solve_eccentricity(1e-4) > 0.99         # heavily loaded / slow: near contact


def test_table_is_linear_between_rows_and_constant_outside(rotor):
    b = rotor.bearings[1]
    k1, _ = b.at(1 * RPM)
    k25, _ = b.at(2.5 * RPM)
    kmid, dmid = b.at(1.75 * RPM)
    np.testing.assert_allclose(kmid, 0.5 * (k1 + k25))
    assert kmid[0, 0] == pytest.approx(0.5 * (1.019e10 + 3.556e10))
    assert dmid[1, 1] == pytest.approx(0.5 * (2.0708e8 + 4.9159e8))
    np.testing.assert_array_equal(b.at(0.0)[0], k1)
    np.testing.assert_array_equal(b.at(30 * RPM)[0], b.at(10 * RPM)[0])


def test_table1_short_bearings_have_the_papers_sommerfeld_range():
    """Paper section 3.2: the bearings work at Sommerfeld numbers of about 2e-3 to 2e-2 over
    1-10 rpm.  Our static solve + Ocvirk closed form for Table 1's geometry gives that range at the
    most loaded bearing (z = 0 m, carrying blades and hub)."""
    from rotor_twin.analysis import bearing_report
    spec = load_model("config/paper_table1.yaml")
    rep = bearing_report(build_rotor(spec), np.array([1.0, 10.0]) * RPM)
    s = rep["bearings"][0]["sommerfeld_number"]
    assert 1.5e-3 < s[0] < 3e-3 and 1.5e-2 < s[1] < 3e-2
    # and, as case_study.md notes, short-bearing stiffness falls with speed with large cross-coupling
    kyy = rep["bearings"][0]["kyy_n_m"]
    kyx = rep["bearings"][0]["kyx_n_m"]
    assert kyy[1] < kyy[0]
    assert abs(kyx[0]) > 0.1 * kyy[0]
