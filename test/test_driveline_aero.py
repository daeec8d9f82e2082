"""Cp(lambda, beta) lookup and aerodynamic torque.

Expected values are read off the published Cp table (cp_table.csv of the case study) and
interpolated by hand; the torque is checked against P / Omega with P = 0.5 rho pi R^2 V^3 Cp.
"""
import math
from pathlib import Path

import numpy as np
import pytest

from rotor_twin.config import load_model
from rotor_twin.driveline import DrivelineParams
from rotor_twin.driveline.aero import aero_torque, cp_lookup
from rotor_twin.driveline.layout import T_CP, T_CP_PITCH, T_CP_TSR

MODEL = Path(__file__).resolve().parent.parent / "config" / "turbine_10mw.yaml"
D2R = math.pi / 180.0
RHO, R = 1.225, 99.0


@pytest.fixture(scope="module")
def tables():
    params = DrivelineParams.from_spec(load_model(MODEL).driveline)
    return params.tables[T_CP_PITCH], params.tables[T_CP_TSR], params.tables[T_CP]


def cp(tables, tsr, pitch_deg):
    return cp_lookup(float(tsr), pitch_deg * D2R, *tables)


@pytest.mark.parametrize("tsr, pitch_deg, expected", [
    (8.0, 0.0, 0.4826),     # the table's maximum, near lambda_opt = 8.3
    (7.0, 0.0, 0.4738),
    (4.0, 13.0, 0.1810),
    (6.0, 5.0, 0.3681),
    (3.0, 25.0, 0.0444),
    (1.0, 21.0, 0.0294),
    (10.0, 9.0, 0.0),
    (-1.0, 0.0, 0.0),
    (20.0, 0.0, 0.0),
])
def test_cp_at_table_points(tables, tsr, pitch_deg, expected):
    assert cp(tables, tsr, pitch_deg) == pytest.approx(expected, abs=1e-12)


def test_cp_between_points_by_hand(tables):
    # along tsr at 0 deg: halfway between 0.4826 (8) and 0.4792 (9)
    assert cp(tables, 8.5, 0.0) == pytest.approx(0.4809, abs=1e-12)
    # along pitch at tsr 6: halfway between 0.3681 (5 deg) and 0.2438 (9 deg)
    assert cp(tables, 6.0, 7.0) == pytest.approx(0.30595, abs=1e-12)
    # full bilinear at (6.25, 6 deg): rows 5 and 9 deg, columns 6 and 7, both weights 1/4
    row5 = 0.3681 + 0.25 * (0.3790 - 0.3681)    # 0.370825
    row9 = 0.2438 + 0.25 * (0.2028 - 0.2438)    # 0.23355
    assert cp(tables, 6.25, 6.0) == pytest.approx(row5 + 0.25 * (row9 - row5), abs=1e-12)   # 0.33650625
    # a pitch row spacing of 4 deg: (2.5, 11 deg) between 9 and 13 deg, columns 2 and 3
    r9 = 0.5 * (0.0695 + 0.1603)
    r13 = 0.5 * (0.0790 + 0.1615)
    assert cp(tables, 2.5, 11.0) == pytest.approx(0.5 * (r9 + r13), abs=1e-12)


def test_cp_clamped_at_edges(tables):
    assert cp(tables, 2.0, 40.0) == pytest.approx(0.0823, abs=1e-12)     # above 25 deg: the 25 deg row
    assert cp(tables, 2.0, 90.0) == pytest.approx(0.0823, abs=1e-12)
    assert cp(tables, 8.0, -3.0) == pytest.approx(0.4826, abs=1e-12)     # below 0 deg: the 0 deg row
    assert cp(tables, 25.0, 0.0) == 0.0                                  # beyond tsr 20
    assert cp(tables, -4.0, 0.0) == 0.0                                  # below tsr -1
    assert cp(tables, 19.5, 0.0) == pytest.approx(0.5 * 0.0375, abs=1e-12)


def test_aero_torque_is_power_over_speed(tables):
    wind = 10.0
    omega = 8.0 * wind / R                          # lambda = 8 exactly, Cp = 0.4826
    power = 0.5 * RHO * math.pi * R ** 2 * wind ** 3 * 0.4826      # 9.1015 MW
    torque, tsr, c = aero_torque(omega, wind, 0.0, RHO, R, 0.01, *tables)
    assert tsr == pytest.approx(8.0, rel=1e-12)
    assert c == pytest.approx(0.4826, abs=1e-12)
    assert power == pytest.approx(9.1015e6, rel=1e-4)
    assert torque == pytest.approx(power / omega, rel=1e-12)


def test_aero_torque_with_pitch(tables):
    wind, omega = 18.0, 1.0                         # lambda = 5.5, pitch 9 deg: Cp = (0.2584 + 0.2438) / 2
    c_hand = 0.5 * (0.2584 + 0.2438)
    torque, _, c = aero_torque(omega, wind, 9.0 * D2R, RHO, R, 0.01, *tables)
    assert c == pytest.approx(c_hand, abs=1e-12)
    assert torque == pytest.approx(0.5 * RHO * math.pi * R ** 2 * wind ** 3 * c_hand / omega, rel=1e-12)


def test_no_wind_gives_zero_torque_without_nan(tables):
    for omega in (0.0, 0.5, -0.1):
        torque, tsr, c = aero_torque(omega, 0.0, 0.0, RHO, R, 0.01, *tables)
        assert (torque, tsr, c) == (0.0, 0.0, 0.0)
    torque, _, _ = aero_torque(0.9, 1e-9, 0.0, RHO, R, 0.01, *tables)
    assert torque == 0.0


def test_standstill_torque_finite_and_continuous(tables):
    wind = 5.0
    # lambda floored at 0.01: Cp(0.01, 0 deg) = 0.0001 + 0.01 (0.0157 - 0.0001) = 0.000256
    expected = 0.5 * RHO * math.pi * R ** 3 * wind ** 2 * 0.000256 / 0.01
    t0, tsr, _ = aero_torque(0.0, wind, 0.0, RHO, R, 0.01, *tables)
    assert tsr == 0.0
    assert t0 == pytest.approx(expected, rel=1e-12)
    t_small, _, _ = aero_torque(1e-12, wind, 0.0, RHO, R, 0.01, *tables)
    assert t_small == pytest.approx(t0, rel=1e-9)
    t_rev, _, _ = aero_torque(-0.05, wind, 0.0, RHO, R, 0.01, *tables)
    assert np.isfinite(t_rev)
