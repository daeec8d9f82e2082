"""rotor_twin.twin.controller_loop: controller_node's loop without ROS (time passed in as ns)."""
import math

import pytest

from rotor_twin.config import load_model
from rotor_twin.driveline.controller import BuiltinController
from rotor_twin.monitor.inputs import MAX_WIND_SPEED_M_S
from rotor_twin.resources import default_model_path
from rotor_twin.twin.controller_loop import PARAMS, ControllerLoop

SPEC = load_model(default_model_path())
RPM = math.pi / 30
S = 1_000_000_000


def _loop(max_step_s=0.1):
    return ControllerLoop(BuiltinController(SPEC, 5.0), max_step_s)


def test_first_sample_settles_then_each_sample_steps_by_the_time_since_the_last():
    loop, ref = _loop(), BuiltinController(SPEC, 5.0)
    assert loop.offer_wind(11.0)
    t0 = 1_700_000_000 * S                                  # wall-clock ROS time: integer ns
    assert loop.on_speed(t0, 8.0 * RPM) == (0.0, 0.0)      # settled at the speed: torque 0, pitch 0
    ref.reset(8.0 * RPM, 11.0)
    assert loop.on_speed(t0 + 50_000_000, 8.1 * RPM) == ref.step(8.1 * RPM, 11.0, 0.05)
    # a 0.25 s gap is 0.1 + 0.1 + 0.05 s steps
    out = loop.on_speed(t0 + 300_000_000, 8.2 * RPM)
    for h in (0.1, 0.1, 0.05):
        expected = ref.step(8.2 * RPM, 11.0, h)
    assert out == pytest.approx(expected, rel=1e-12) and loop.steps == 2


def test_bad_samples_are_refused_and_the_wind_is_held():
    loop = _loop()
    for bad in (math.nan, math.inf, -1.0, MAX_WIND_SPEED_M_S + 1.0):
        assert not loop.offer_wind(bad)
    assert loop.wind_m_s == 0.0 and loop.offer_wind(MAX_WIND_SPEED_M_S) and loop.wind_m_s == MAX_WIND_SPEED_M_S
    assert loop.on_speed(0, math.nan) is None and loop.on_speed(0, 2e3) is None and loop.t_last_ns is None
    assert loop.on_speed(10 * S, 1.0) is not None
    assert loop.on_speed(10 * S, 1.0) is None and loop.on_speed(9 * S, 1.0) is None   # not later: refused
    assert loop.rejected == 8 and loop.steps == 0


def test_parameters_are_generated_with_units_and_ranges():
    by = {p.name: p for p in PARAMS}
    assert set(by) == {"model_file", "wind_filter_time_constant_s", "max_step_s"}
    assert by["wind_filter_time_constant_s"].default == 5.0 and "[s]" in by["max_step_s"].description
    assert all(p.read_only for p in PARAMS)
