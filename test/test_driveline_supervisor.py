"""rotor_twin.driveline.supervisor: cut-out, cut-back-in with hysteresis and delay, commanded stop.

Source: closed-form sequences of the state machine written out by hand (module docstring: stop at
the first step above V_out; restart at t_k0 + delay, k0 the first step of a calm at or below the
restart wind); the published model's stateless cut-out as the no-hysteresis limit; the plant and
the stand-alone controller against each other.
"""
import dataclasses
import math

import numpy as np
import pytest

from rotor_twin.config import ConfigError, load_model, parse_model, read_yaml
from rotor_twin.driveline import DrivelineParams, WindSeries, simulate_driveline
from rotor_twin.driveline.controller import BuiltinController
from rotor_twin.driveline.layout import (
    FLAG_BRAKE,
    FLAG_RESTART,
    FLAG_SHUTDOWN,
    MODE_OPERATING,
    P_CUT_OUT_WIND,
    P_RESTART_DELAY,
    P_RESTART_WIND,
    P_STOP_TIME,
    X_MODE,
)
from rotor_twin.driveline.plant import run_driveline
from rotor_twin.driveline.supervisor import supervisor_step
from rotor_twin.resources import default_model_path

SPEC = load_model(default_model_path())
RPM = math.pi / 30.0


def _p(cut_out=25.0, restart=22.0, delay=3.0, stop=math.inf):
    p = np.zeros(30)
    p[P_CUT_OUT_WIND], p[P_RESTART_WIND], p[P_RESTART_DELAY], p[P_STOP_TIME] = cut_out, restart, delay, stop
    return p


def _run(winds, p, dt=1.0, mode=MODE_OPERATING, below=0.0):
    stopped, restarts = [], []
    for k, v in enumerate(winds):
        s, mode, below, r = supervisor_step(mode, below, float(v), k * dt, dt, p)
        stopped.append(bool(s))
        restarts.append(bool(r))
    return stopped, restarts


def test_a_hand_written_sequence_stops_above_cut_out_and_restarts_after_the_delay():
    #        0   1   2   3   4   5   6   7   8   9  10
    winds = [24, 26, 24, 21, 21, 23, 21, 21, 21, 21, 26]
    stopped, restarts = _run(winds, _p(delay=3.0))
    # 1: above 25 -> stop; 2: 24 > 22, no wait; 3-4: a calm of 2 s, broken at 5 by 23 > 22;
    # 6-8: a calm of 3 s, so 9 = 6 + 3 operates again; 10: above 25 -> stop again
    assert stopped == [False, True, True, True, True, True, True, True, True, False, True]
    assert [k for k, r in enumerate(restarts) if r] == [9]


def test_exactly_at_cut_out_operates_and_exactly_at_the_restart_wind_counts_as_calm():
    stopped, _ = _run([25.0, 25.0 + 1e-9, 22.0, 22.0, 22.0], _p(delay=2.0))
    assert stopped == [False, True, True, True, False]


@pytest.mark.parametrize("delay,dt", [(30.0, 1e-3), (30.0, 0.01), (7.3, 0.1), (0.0, 0.01)])
def test_the_restart_comes_at_the_start_of_the_calm_plus_the_delay_on_the_step_grid(delay, dt):
    n_storm = 50
    n = n_storm + int(round(delay / dt)) + 20
    winds = np.full(n, 21.0)
    winds[:n_storm] = 27.0
    stopped, restarts = _run(winds, _p(delay=delay), dt=dt)
    assert np.flatnonzero(restarts).tolist() == [n_storm + int(round(delay / dt))]
    assert all(stopped[:n_storm + int(round(delay / dt))]) and not any(stopped[n_storm + int(round(delay / dt)):])


def test_without_hysteresis_it_is_the_stateless_cut_out():
    rng = np.random.default_rng(3)
    winds = 25.0 + rng.normal(0.0, 1.0, 2000)
    stopped, _ = _run(winds, _p(restart=25.0, delay=0.0), dt=0.01)
    assert stopped == [bool(v > 25.0) for v in winds]


def test_a_commanded_stop_holds_whatever_the_wind():
    stopped, restarts = _run([10.0] * 20, _p(stop=5.0))
    assert stopped == [k >= 5 for k in range(20)] and not any(restarts)


def test_parked_state_starts_at_once_below_the_restart_wind_and_waits_above_it():
    params = DrivelineParams.from_spec(SPEC.driveline, 0.0)
    dt = 0.01
    calm = np.full(2000, 12.0)
    out, x = run_driveline(params.parked_state(12.0), calm, dt, params.p, params.tables, np.empty(0), np.empty(0))
    flags = out[17].astype(int)
    assert flags[0] & FLAG_RESTART and not np.any(flags & FLAG_SHUTDOWN) and x[X_MODE] == MODE_OPERATING
    assert out[1][-1] > 2.0 * RPM                                       # the rotor spins up
    windy = np.full(2000, 23.0)                                         # between restart and cut-out wind
    out, _ = run_driveline(params.parked_state(23.0), windy, dt, params.p, params.tables, np.empty(0), np.empty(0))
    assert np.all(out[17].astype(int) & FLAG_SHUTDOWN) and np.all(out[1] == 0.0)


def test_the_plant_cuts_out_brakes_waits_and_cuts_back_in():
    """Unfiltered wind: 27 m/s for 40 s, then 21 m/s; the restart comes 30 s (the model file's delay) later."""
    dt = 0.01
    wind = WindSeries([0.0, 40.0 - 1e-9, 40.0, 200.0], [27.0, 27.0, 21.0, 21.0], 0.0)
    run = simulate_driveline(SPEC, wind, dt, 150.0, initial_speed_rad_s=8.5 * RPM)
    r = SPEC.driveline.rating
    assert (r.restart_wind_m_s, r.restart_delay_s) == (22.0, 30.0)
    k_calm = int(round(40.0 / dt))
    k_restart = k_calm + int(round(r.restart_delay_s / dt))
    assert np.flatnonzero(run.flags & FLAG_RESTART).tolist() == [k_restart]
    assert np.all(run.flags[:k_restart] & FLAG_BRAKE) and not np.any(run.flags[k_restart:] & FLAG_BRAKE)
    assert np.all(run.omega_rad_s[k_calm - 100:k_restart + 1] == 0.0)   # parked through the wait
    assert run.pitch_deg[k_restart - 1] == pytest.approx(90.0)
    assert run.speed_rpm[-1] > 5.0 and run.power_w[-1] > 0.0             # producing again


def test_the_stand_alone_controller_follows_the_same_sequence_as_the_plant():
    dt = 0.02
    wind = WindSeries([0.0, 30.0, 31.0, 200.0], [26.0, 26.0, 20.0, 20.0], 5.0)
    run = simulate_driveline(SPEC, wind, dt, 120.0, initial_speed_rad_s=8.5 * RPM)
    ctrl = BuiltinController(SPEC, 5.0)
    ctrl.reset(8.5 * RPM, float(run.wind_m_s[0]))
    got = np.array([ctrl.step(w, v, dt) for w, v in zip(run.omega_rad_s, run.wind_m_s)])
    assert np.any(run.flags & FLAG_RESTART)
    np.testing.assert_allclose(got[:, 0], run.gen_torque_n_m, rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(got[:, 1], run.pitch_rad, rtol=1e-12, atol=1e-12)


def test_a_restart_wind_above_cut_out_is_refused_with_the_key():
    data, _ = read_yaml(default_model_path())
    data["driveline"]["rating"]["restart_wind_m_s"] = 26.0
    with pytest.raises(ConfigError, match=r"rating\.restart_wind_m_s: 26 m/s is above cut_out_wind_m_s; allowed "
                                          r"range \(0, 25\]"):
        parse_model(data)


def test_without_the_keys_the_cut_out_is_stateless():
    r = dataclasses.replace(SPEC.driveline.rating, restart_wind_m_s=None, restart_delay_s=0.0)
    assert r.restart_wind == r.cut_out_wind_m_s
    p = DrivelineParams.from_spec(dataclasses.replace(SPEC.driveline, rating=r)).p
    assert p[P_RESTART_WIND] == 25.0 and p[P_RESTART_DELAY] == 0.0 and p[P_STOP_TIME] == math.inf
