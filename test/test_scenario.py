"""Wind scenarios: the paper's ramp, the first-order filter, YAML and CSV loaders and their errors.

Expected values: the scenario's breakpoints (paper section 3.3), the exact step and ramp responses
of 1/(tau s + 1): 1 - exp(-t/tau) and a (t - tau (1 - exp(-t/tau))).
"""
import math
from pathlib import Path

import numpy as np
import pytest

from rotor_twin.config import ConfigError
from rotor_twin.config.scenario import load_scenario, parse_scenario, read_wind_csv
from rotor_twin.driveline import WindSeries, load_wind_scenario

RAMP = Path(__file__).resolve().parent.parent / "config" / "scenarios" / "paper_ramp.yaml"


def test_paper_ramp_file():
    spec, wind = load_wind_scenario(RAMP)
    assert spec.name == "paper_ramp"
    assert spec.times_s == (0.0, 30.0, 60.0, 90.0, 100.0)
    assert spec.wind_m_s == (0.0, 20.0, 20.0, 0.0, 0.0)
    assert spec.filter_time_constant_s == 5.0 and spec.t_end_s == 100.0 and spec.dt_s == 0.001
    assert wind.filter_time_constant_s == 5.0


@pytest.mark.parametrize("t, v", [(-5.0, 0.0), (0.0, 0.0), (15.0, 10.0), (30.0, 20.0), (45.0, 20.0),
                                  (75.0, 10.0), (89.0, 2.0 / 3.0), (95.0, 0.0), (150.0, 0.0)])
def test_piecewise_linear_wind(t, v):
    _, wind = load_wind_scenario(RAMP)
    assert wind.at(t) == pytest.approx(v, abs=1e-12)


def test_held_constant_outside_the_samples():
    wind = WindSeries([10.0, 20.0], [5.0, 7.0])
    np.testing.assert_allclose(wind.at([0.0, 10.0, 15.0, 20.0, 99.0]), [5.0, 5.0, 6.0, 7.0, 7.0])
    assert WindSeries([3.0], [8.0]).at(-1.0) == 8.0


@pytest.mark.parametrize("dt", [1e-3, 0.1, 2.0, 20.0])
def test_filter_step_response_is_exact(dt):
    wind = WindSeries([0.0], [1.0], filter_time_constant_s=5.0)
    t, raw, filtered = wind.sample(dt, 40.0, initial_filtered_m_s=0.0)
    assert np.all(raw == 1.0)
    np.testing.assert_allclose(filtered, 1.0 - np.exp(-t / 5.0), rtol=0, atol=1e-12)


def test_filter_ramp_response():
    # u = a t (the paper ramp's first 30 s, a = 2/3 m/s^2): y = a (t - tau (1 - exp(-t / tau)))
    _, wind = load_wind_scenario(RAMP)
    t, _, filtered = wind.sample(1e-3, 30.0)
    a, tau = 20.0 / 30.0, 5.0
    exact = a * (t - tau * (1.0 - np.exp(-t / tau)))
    assert exact[-1] == pytest.approx(16.6749, abs=1e-4)
    np.testing.assert_allclose(filtered, exact, rtol=0, atol=a * 1e-3)   # sample-and-hold lag <= a dt


def test_no_filter_passes_the_wind():
    wind = WindSeries([0.0, 1.0], [0.0, 1.0])
    t, raw, filtered = wind.sample(0.25, 1.0)
    np.testing.assert_array_equal(filtered, raw)


def test_wind_series_validation():
    with pytest.raises(ValueError, match="strictly increasing"):
        WindSeries([0.0, 0.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="same non-zero length"):
        WindSeries([0.0, 1.0], [1.0])
    with pytest.raises(ValueError, match="finite"):
        WindSeries([0.0, 1.0], [1.0, math.nan])
    with pytest.raises(ValueError, match=">= 0"):
        WindSeries([0.0], [-1.0])
    w = WindSeries([0.0, 1.0], [1.0, 2.0])
    with pytest.raises(ValueError):
        w.times_s[0] = 5.0                                               # read-only


def write(tmp_path, text, name="wind.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_csv_loader(tmp_path):
    p = write(tmp_path, "# gusts\n\ntime_s, wind_m_s, note\n0, 5, a\n10, 12.5, b\n20.5, 8, c\n")
    t, v = read_wind_csv(p)
    assert t == (0.0, 10.0, 20.5) and v == (5.0, 12.5, 8.0)
    wind = WindSeries.from_csv(p, filter_time_constant_s=5.0)
    assert wind.at(5.0) == pytest.approx(8.75)
    # columns in another order
    t, v = read_wind_csv(write(tmp_path, "wind_m_s,time_s\n3,0\n4,1\n", "b.csv"))
    assert t == (0.0, 1.0) and v == (3.0, 4.0)


@pytest.mark.parametrize("text, message", [
    ("time_s,speed\n0,1\n", "line 1: header must name the columns time_s, wind_m_s; missing wind_m_s"),
    ("0,1\n1,2\n", "line 1: header must name the columns time_s, wind_m_s; missing time_s, wind_m_s"),
    ("time_s,wind_m_s\n0,1\n1,2\n1,3\n", "line 4, column 1 (time_s): time 1 s is not greater than the previous"),
    ("time_s,wind_m_s\n0,1\n1,nan\n", "line 3, column 2 (wind_m_s): nan is not a finite number"),
    ("time_s,wind_m_s\n0,1\nx,2\n", "line 3, column 1 (time_s): 'x' is not a number"),
    ("time_s,wind_m_s\n0,1\n1\n", "line 3: expected 2 columns as in the header, got 1"),
    ("time_s,wind_m_s\n0,-2\n", "line 2, column 2 (wind_m_s): -2 is outside the allowed range [0, 80] m/s"),
    ("time_s,wind_m_s\n", "no data rows after the header"),
    ("", "line 1: expected a header row"),
])
def test_csv_errors_name_file_line_and_column(tmp_path, text, message):
    p = write(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        read_wind_csv(p)
    msg = str(err.value)
    assert msg.startswith(f"{p}: ") and message in msg and "\n" not in msg


def test_missing_csv(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        read_wind_csv(tmp_path / "nope.csv")


def test_scenario_yaml_with_csv(tmp_path):
    write(tmp_path, "time_s,wind_m_s\n0,4\n50,14\n", "w.csv")
    yml = tmp_path / "s.yaml"
    yml.write_text("name: gust\nt_end_s: 50\nwind: {csv: w.csv, filter_time_constant_s: 2.0}\n")
    spec = load_scenario(yml)
    assert spec.times_s == (0.0, 50.0) and spec.wind_m_s == (4.0, 14.0)
    assert spec.dt_s == 0.001 and spec.filter_time_constant_s == 2.0
    assert spec.wind_file == str(tmp_path / "w.csv")
    assert WindSeries.from_scenario(spec).at(25.0) == pytest.approx(9.0)


@pytest.mark.parametrize("data, message", [
    ({"t_end_s": 10, "wind": {"time_s": [0, 1], "wind_m_s": [1]}},
     "wind.wind_m_s: expected 2 values (one per time_s entry), got 1"),
    ({"t_end_s": 10, "wind": {"time_s": [0, 2, 1], "wind_m_s": [1, 1, 1]}}, "wind.time_s: values must be strictly"),
    ({"t_end_s": -1, "wind": {"time_s": [0], "wind_m_s": [1]}}, "t_end_s: -1 is outside the allowed range (0, 1e+07]"),
    ({"t_end_s": 10, "wind": {"time_s": [0], "wind_m_s": [120]}},
     "wind.wind_m_s[0]: 120 is outside the allowed range [0, 80]"),
    ({"t_end_s": 10, "wind": {"time_s": [0], "wind_m_s": [1], "filter_time_constant_s": -5}},
     "wind.filter_time_constant_s: -5 is outside the allowed range [0, 3600]"),
    ({"t_end_s": 10, "wind": {"time_s": [0], "wind_m_s": [1], "csv": "a.csv"}}, "wind.csv: give either csv"),
    ({"t_end_s": 10, "wind": {"time_s": [0], "wind_m_s": [1]}, "dt": 0.1}, "unknown key(s) dt"),
    ({"wind": {"time_s": [0], "wind_m_s": [1]}}, "t_end_s: missing required key"),
])
def test_scenario_yaml_errors(data, message):
    with pytest.raises(ConfigError) as err:
        parse_scenario(data, source="s.yaml")
    assert message in str(err.value) and str(err.value).startswith("s.yaml: ")
