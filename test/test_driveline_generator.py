"""Generator torque controller at the region boundaries and the rated point.

Hand values from case_study.md: K = pi rho R^5 Cp_opt / (2 lambda_opt^3), rated speed
8.3 x 10.7 / 99 rad/s, P_mech = 10 MW / 0.944; lookup points 0 / 4.91 rpm (0 N m), 5 points of
K Omega^2 over 6.38..8 rpm, 5 points of P_mech / Omega over rated..1.1 rated, linear between.
"""
import math
from pathlib import Path

import pytest

from rotor_twin.config import load_model
from rotor_twin.driveline import DrivelineParams
from rotor_twin.driveline.generator import (
    REGION_1,
    REGION_1_5,
    REGION_2,
    REGION_2_5,
    REGION_3,
    REGION_CUT_OUT,
    generator_step,
    generator_torque_target,
)
from rotor_twin.driveline.layout import T_GEN_SPEED, T_GEN_TORQUE

MODEL = Path(__file__).resolve().parent.parent / "config" / "turbine_10mw.yaml"
RPM = math.pi / 30.0
K = math.pi * 1.225 * 99.0 ** 5 * 0.48 / (2.0 * 8.3 ** 3)      # 1.5362e7 N m s^2
W_RATED = 8.3 * 10.7 / 99.0                                      # 0.89707 rad/s = 8.566 rpm
P_MECH = 10.0e6 / 0.944                                          # 10.593 MW
T_RATED = P_MECH / W_RATED                                       # 11.81 MN m


@pytest.fixture(scope="module")
def params():
    return DrivelineParams.from_spec(load_model(MODEL).driveline)


def target(params, speed_rpm, pitch_deg=0.0, wind=12.0):
    return generator_torque_target(speed_rpm * RPM, pitch_deg * math.pi / 180.0, wind, params.p,
                                   params.tables[T_GEN_SPEED], params.tables[T_GEN_TORQUE])


def test_hand_constants():
    assert K == pytest.approx(1.5362e7, rel=1e-4)
    assert W_RATED / RPM == pytest.approx(8.566, abs=1e-3)
    assert T_RATED == pytest.approx(11.81e6, rel=1e-3)


def test_region_1_up_to_cut_in(params):
    for rpm in (0.0, 2.0, 4.91):
        torque, region, cp_mode = target(params, rpm)
        assert torque == 0.0
        assert region == REGION_1
        assert not cp_mode


def test_region_2_start_and_end(params):
    assert target(params, 6.38)[0] == pytest.approx(K * (6.38 * RPM) ** 2, rel=1e-12)    # 6.857 MN m
    assert target(params, 6.38)[1] == REGION_2
    assert target(params, 8.0)[0] == pytest.approx(K * (8.0 * RPM) ** 2, rel=1e-12)      # 10.78 MN m
    assert target(params, 8.0)[1] == REGION_2
    assert target(params, 7.19)[0] == pytest.approx(K * (7.19 * RPM) ** 2, rel=1e-12)    # middle point


def test_region_2_between_points_is_linear(params):
    lo, hi = 6.785, 7.19                               # neighbouring points of linspace(6.38, 8, 5)
    t_lo, t_hi = K * (lo * RPM) ** 2, K * (hi * RPM) ** 2
    assert target(params, 7.0)[0] == pytest.approx(t_lo + (7.0 - lo) / (hi - lo) * (t_hi - t_lo), rel=1e-12)


def test_region_1_5_linear(params):
    mid = 0.5 * (4.91 + 6.38)
    torque, region, _ = target(params, mid)
    assert torque == pytest.approx(0.5 * K * (6.38 * RPM) ** 2, rel=1e-12)
    assert region == REGION_1_5


def test_region_2_5_linear(params):
    mid_rpm = 0.5 * (8.0 + W_RATED / RPM)
    torque, region, _ = target(params, mid_rpm)
    assert torque == pytest.approx(0.5 * (K * (8.0 * RPM) ** 2 + T_RATED), rel=1e-9)
    assert region == REGION_2_5


def test_rated_and_1_1_rated(params):
    torque, region, _ = target(params, W_RATED / RPM)
    assert torque == pytest.approx(T_RATED, rel=1e-9)
    assert region == REGION_3
    assert target(params, 1.1 * W_RATED / RPM)[0] == pytest.approx(P_MECH / (1.1 * W_RATED), rel=1e-9)
    # held beyond the last point (pitch below 1 deg, so the lookup is used)
    assert target(params, 1.3 * W_RATED / RPM)[0] == pytest.approx(P_MECH / (1.1 * W_RATED), rel=1e-9)


def test_constant_power_switch(params):
    # 9.0 rpm lies between lookup points; with pitch > 1 deg the torque is exactly P_mech / Omega
    torque, region, cp_mode = target(params, 9.0, pitch_deg=2.0)
    assert cp_mode and region == REGION_3
    assert torque == pytest.approx(P_MECH / (9.0 * RPM), rel=1e-12)
    # at 7 rpm too (below rated: the NREL switch is pitch or speed, this one pitch and speed > cut-in)
    assert target(params, 7.0, pitch_deg=1.5)[0] == pytest.approx(P_MECH / (7.0 * RPM), rel=1e-12)
    # pitch at or below 1 deg: lookup
    assert not target(params, 9.0, pitch_deg=1.0)[2]
    # below cut-in: no torque even with pitch
    torque, _, cp_mode = target(params, 4.0, pitch_deg=5.0)
    assert torque == 0.0 and not cp_mode


def test_rate_limit(params):
    rate = 6.475e5                                   # the model file's default (published model)
    gs, gt = params.tables[T_GEN_SPEED], params.tables[T_GEN_TORQUE]
    torque, _, _ = generator_step(0.0, W_RATED, 0.0, 12.0, 0.01, params.p, gs, gt)
    assert torque == pytest.approx(rate * 0.01, rel=1e-12)                 # 6475 N m after 10 ms
    torque, _, _ = generator_step(1.0e7, 3.0 * RPM, 0.0, 12.0, 0.5, params.p, gs, gt)
    assert torque == pytest.approx(1.0e7 - rate * 0.5, rel=1e-12)          # ramping down
    near = T_RATED - 100.0
    torque, _, _ = generator_step(near, W_RATED, 0.0, 12.0, 0.01, params.p, gs, gt)
    assert torque == pytest.approx(T_RATED, rel=1e-12)                     # small change passes unlimited


def test_cut_out_drops_torque_at_once(params):
    gs, gt = params.tables[T_GEN_SPEED], params.tables[T_GEN_TORQUE]
    torque, region, _ = generator_step(1.0e7, W_RATED, 0.3, 25.5, 0.001, params.p, gs, gt)
    assert torque == 0.0 and region == REGION_CUT_OUT
    torque, region, _ = generator_step(1.0e7, W_RATED, 0.3, 25.0, 0.001, params.p, gs, gt)
    assert region != REGION_CUT_OUT and torque > 0.0          # exactly at cut-out: still producing
