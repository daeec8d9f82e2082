"""rotor_twin.twin.sim_inputs: which /clock an input belongs to, and the wind ramp between samples."""
import pytest

from rotor_twin.twin.sim_inputs import NEVER_NS, SimTimeInputs, wind_ramp


def test_an_input_belongs_to_the_first_clock_published_after_it():
    inputs = SimTimeInputs()
    inputs.add("wind", "w(t1)", source_ns=100)        # data(t1), then /clock(t1) at 110 ...
    inputs.add("wind", "w(t2)", source_ns=120)        # ... and data(t2) already here when /clock(t1) is handled
    assert inputs.peek("wind", 110) == ["w(t1)"]
    assert inputs.due(110, clock_stamp_ns=1) == [("wind", "w(t1)", 1)]
    assert len(inputs) == 1
    assert inputs.due(130, clock_stamp_ns=2) == [("wind", "w(t2)", 2)] and len(inputs) == 0
    assert inputs.late == 0


def test_an_input_delayed_past_its_clock_keeps_its_original_stamp():
    inputs = SimTimeInputs()
    inputs.add("wind", "w(t1)", source_ns=100)
    assert inputs.due(110, clock_stamp_ns=1) == [("wind", "w(t1)", 1)]
    assert inputs.due(130, clock_stamp_ns=2) == []               # w(t2), published at 120, not here yet
    inputs.add("wind", "w(t2)", source_ns=120)
    assert inputs.due(150, clock_stamp_ns=3) == [("wind", "w(t2)", 2)] and inputs.late == 1


def test_an_input_without_a_source_timestamp_goes_to_the_next_clock():
    inputs = SimTimeInputs()
    inputs.add("speed", 1.0, source_ns=0)
    assert inputs.due(NEVER_NS, clock_stamp_ns=5) == [("speed", 1.0, 5)]


def test_wind_ramps_linearly_to_the_new_sample_or_is_held():
    ramp = wind_ramp(10.0, 1_700_000_000_000_000_000, 1_700_000_000_050_000_000, 12.0)
    assert ramp(1_700_000_000_000_000_000) == 10.0
    assert ramp(1_700_000_000_025_000_000) == pytest.approx(11.0, abs=1e-12)
    assert ramp(1_700_000_000_050_000_000) == pytest.approx(12.0, abs=1e-12)
    assert wind_ramp(10.0, 0, 50, None)(25) == 10.0 and wind_ramp(10.0, 50, 50, 12.0)(50) == 10.0
