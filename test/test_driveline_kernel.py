"""Driveline kernel (issue 10): constant filter gains once per run, only the asked-for outputs,
explicit "no external command" flags (NaN entries become flags at the Python boundary)."""
import math

import numpy as np

from rotor_twin.driveline import DrivelineParams
from rotor_twin.driveline.layout import (
    FLAG_EXTERNAL_TORQUE,
    P_PITCH_TAU,
    P_SPEED_TAU,
    P_WIND_TAU,
    Y_FLAGS,
    Y_GEN_TORQUE,
    Y_OMEGA,
    Y_POWER,
    Y_THETA,
)
from rotor_twin.driveline.plant import filter_gains, run_driveline


def setup(spec, n=4000):
    params = DrivelineParams.from_spec(spec.driveline, 5.0)
    wind = np.linspace(6.0, 14.0, n)
    return params, params.initial_state(0.6, 6.0, 0.0, 0.0), wind


def test_filter_gains_are_the_exact_one_step_gains(spec):
    params, _, _ = setup(spec)
    p, dt = params.p, 1e-3
    g = filter_gains(dt, p)
    for k, slot in enumerate((P_WIND_TAU, P_SPEED_TAU, P_PITCH_TAU)):
        tau = p[slot]
        assert g[k] == (1.0 - math.exp(-dt / tau) if tau > 0 else 1.0)


def test_selected_rows_equal_the_full_run(spec):
    params, x0, wind = setup(spec)
    none = np.empty(0)
    full, xf = run_driveline(x0, wind, 1e-3, params.p, params.tables, none, none)
    rows = [Y_THETA, Y_OMEGA, Y_POWER]
    part, xp = run_driveline(x0, wind, 1e-3, params.p, params.tables, none, none, rows=rows)
    assert part.shape == (3, wind.size)
    np.testing.assert_array_equal(part, full[rows])
    np.testing.assert_array_equal(xp, xf)


def test_nan_entries_mean_no_command_and_commands_are_flagged(spec):
    params, x0, wind = setup(spec)
    none = np.empty(0)
    free, _ = run_driveline(x0, wind, 1e-3, params.p, params.tables, none, none)
    all_nan, _ = run_driveline(x0, wind, 1e-3, params.p, params.tables, np.full(wind.size, np.nan), none)
    np.testing.assert_array_equal(all_nan, free)
    cmd = np.full(wind.size, np.nan)
    cmd[1000:2000] = 2.0e6
    out, _ = run_driveline(x0, wind, 1e-3, params.p, params.tables, cmd, none)
    external = (out[Y_FLAGS].astype(int) & FLAG_EXTERNAL_TORQUE) != 0
    np.testing.assert_array_equal(external, ~np.isnan(cmd))
    np.testing.assert_array_equal(out[Y_GEN_TORQUE, 1000:2000], 2.0e6)
    np.testing.assert_array_equal(out[:, :1000], free[:, :1000])
