"""Gain-scheduled PI pitch controller: gains, scheduling, step response, reset, limits, feather.

Hand values: Kp0 = 40 I Omega_r zeta wn / |dP/dtheta|, Ki0 = 5 I Omega_r wn^2 / |dP/dtheta| with
I = 7.8027e7 kg m^2, Omega_r = 8.3 x 10.7 / 99 rad/s, zeta = 0.7, wn = 0.4 rad/s,
dP/dtheta = -56.48e6 W/deg (case_study.md: about 13.9 and 0.99); the gain-correction values are
read off pitch_gain_correction.csv.
"""
import math
from pathlib import Path

import pytest

from rotor_twin.config import load_model
from rotor_twin.driveline import DrivelineParams
from rotor_twin.driveline.layout import T_GK_FACTOR, T_GK_PITCH
from rotor_twin.driveline.pitch import DEG_PER_RPM_TO_SI, gain_correction, pitch_gains, pitch_step

MODEL = Path(__file__).resolve().parent.parent / "config" / "turbine_10mw.yaml"
D2R = math.pi / 180.0
RPM = math.pi / 30.0
W_RATED = 8.3 * 10.7 / 99.0
KP0 = 40.0 * 7.8027e7 * W_RATED * 0.7 * 0.4 / 56.48e6          # deg/rpm
KI0 = 5.0 * 7.8027e7 * W_RATED * 0.4 ** 2 / 56.48e6            # deg/(rpm s)


@pytest.fixture(scope="module")
def spec():
    return load_model(MODEL).driveline


@pytest.fixture(scope="module")
def params(spec):
    return DrivelineParams.from_spec(spec)


def step(params, pitch_deg, pitch_f_deg, integral_deg, above, speed_rpm, dt, wind=15.0):
    out = pitch_step(pitch_deg * D2R, pitch_f_deg * D2R, integral_deg * D2R, above, speed_rpm * RPM, wind, dt,
                     params.p, params.tables[T_GK_PITCH], params.tables[T_GK_FACTOR])
    pitch, pitch_f, integral, above_new, cmd = out
    return pitch / D2R, pitch_f / D2R, integral / D2R, above_new, cmd / D2R


def test_gains_match_case_study(spec):
    kp0, ki0 = pitch_gains(spec)
    assert kp0 == pytest.approx(13.9, abs=0.05)
    assert ki0 == pytest.approx(0.99, abs=0.005)
    assert kp0 == pytest.approx(KP0, rel=1e-12)
    assert ki0 == pytest.approx(KI0, rel=1e-12)
    assert DEG_PER_RPM_TO_SI == pytest.approx(1.0 / 6.0, rel=1e-15)   # (pi/180) / (pi/30)


def test_gain_scheduling_factor(params):
    gk = lambda deg: gain_correction(deg * D2R, params.tables[T_GK_PITCH], params.tables[T_GK_FACTOR])  # noqa: E731
    assert gk(0.0) == pytest.approx(1.0, abs=1e-12)
    assert gk(1.0049) == pytest.approx(0.8690, abs=1e-12)
    assert gk(10.1822) == pytest.approx(0.3883, abs=1e-12)
    # between 0.2119 (0.9780) and 0.4101 (0.9505)
    assert gk(0.311) == pytest.approx(0.9780 + (0.311 - 0.2119) / (0.4101 - 0.2119) * (0.9505 - 0.9780), abs=1e-12)
    assert gk(50.0) == pytest.approx(0.2212, abs=1e-12)      # flat from 22.9019 to 95 deg
    assert gk(120.0) == pytest.approx(0.2212, abs=1e-12)
    assert gk(-2.0) == pytest.approx(1.0, abs=1e-12)


def test_pi_response_to_a_step_error(params):
    e_rpm, dt = 0.01, 0.1
    speed = W_RATED / RPM + e_rpm
    pitch, pitch_f, integral, above, _ = step(params, 0.0, 0.0, 0.0, 1.0, speed, dt)
    assert pitch == pytest.approx(KP0 * e_rpm, rel=1e-9)                 # proportional kick 0.1388 deg
    assert integral == pytest.approx(KI0 * e_rpm * dt, rel=1e-9)         # 9.9e-4 deg
    assert above == 1.0
    pitch2, _, integral2, _, _ = step(params, pitch, pitch_f, integral, above, speed, dt)
    # the filtered pitch fed to the scheduler after one step is still 0 (it saw pitch 0): GK = 1
    assert pitch2 == pytest.approx(KP0 * e_rpm + KI0 * e_rpm * dt, rel=1e-9)
    assert integral2 == pytest.approx(2.0 * KI0 * e_rpm * dt, rel=1e-9)


def test_scheduled_proportional_gain(params):
    e_rpm = 0.001
    pitch, _, _, _, cmd = step(params, 10.1822, 10.1822, 10.1822, 1.0, W_RATED / RPM + e_rpm, 0.01)
    assert cmd - 10.1822 == pytest.approx(0.3883 * KP0 * e_rpm, rel=1e-6)
    assert pitch == pytest.approx(cmd, rel=1e-12)


def test_rate_limit(params):
    pitch, *_ = step(params, 0.0, 0.0, 0.0, 1.0, W_RATED / RPM + 1.0, 0.01)
    assert pitch == pytest.approx(0.08, rel=1e-9)                        # 8 deg/s x 10 ms (cmd is 13.9 deg)
    pitch, *_ = step(params, 20.0, 20.0, 20.0, 0.0, W_RATED / RPM - 1.0, 0.25)
    assert pitch == pytest.approx(18.0, rel=1e-9)                        # -8 deg/s x 0.25 s


def test_limits(params):
    pitch, _, integral, _, cmd = step(params, 0.0, 0.0, 0.0, 0.0, 5.0, 1.0)   # far below rated
    assert pitch == 0.0 and integral == 0.0 and cmd == 0.0
    pitch, _, integral, _, cmd = step(params, 89.99, 89.99, 89.99, 1.0, 20.0, 1.0)
    assert pitch == pytest.approx(90.0) and cmd == pytest.approx(90.0) and integral == pytest.approx(90.0)


def test_integrator_reset_when_speed_crosses_rated(params):
    # speed crosses rated upwards (previous state: below); stale integral 5 deg, current pitch 3 deg
    e_rpm, dt = 0.001, 0.01
    pitch, _, integral, above, _ = step(params, 3.0, 3.0, 5.0, 0.0, W_RATED / RPM + e_rpm, dt)
    w = (3.0 - 2.8811) / (3.3990 - 2.8811)
    gk = 0.6914 + w * (0.6570 - 0.6914)                                   # 0.68350 at 3 deg
    assert above == 1.0
    assert pitch == pytest.approx(3.0 + gk * KP0 * e_rpm, rel=1e-9)      # from 3 deg, not from 5 deg
    assert integral == pytest.approx(3.0 + gk * KI0 * e_rpm * dt, rel=1e-9)
    # crossing downwards: reset again to the current pitch
    _, _, integral, above, _ = step(params, 4.0, 4.0, 7.0, 1.0, W_RATED / RPM - e_rpm, dt)
    assert above == 0.0
    assert integral < 4.0 and integral == pytest.approx(4.0, abs=1e-3)
    # no crossing: no reset
    _, _, integral, _, _ = step(params, 4.0, 4.0, 7.0, 1.0, W_RATED / RPM + e_rpm, dt)
    assert integral == pytest.approx(7.0, abs=1e-3)


def test_feather_above_cut_out(params):
    pitch, _, integral, _, cmd = step(params, 10.0, 10.0, 10.0, 1.0, 9.0, 0.5, wind=26.0)
    assert cmd == pytest.approx(90.0)
    assert pitch == pytest.approx(14.0, rel=1e-9)                        # 8 deg/s x 0.5 s towards 90
    assert integral == pytest.approx(pitch, rel=1e-12)                   # tracks: bumpless restart
