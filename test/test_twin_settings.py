"""The twin's parameter table, its YAML file and validation (issue 4)."""
from dataclasses import fields
from pathlib import Path

import pytest

from rotor_twin.config import ConfigError
from rotor_twin.twin.settings import PARAMS, TwinSettings, defaults, load_params_yaml, validate

ROOT = Path(__file__).resolve().parent.parent


def test_dataclass_and_table_agree():
    assert {f.name for f in fields(TwinSettings)} == {p.attr for p in PARAMS}


def test_yaml_file_and_declared_parameters_agree():
    values = load_params_yaml(ROOT / "config/twin_node.yaml")
    assert set(values) == {p.name for p in PARAMS}
    for p in PARAMS:
        expected = list(p.default) if p.kind == "double_array" else p.default
        assert values[p.name] == expected, p.name
    validate(values)


def test_defaults_are_valid_and_si():
    s = validate()
    assert s.dt_s <= 5e-4 and s.publish_rate_hz == 100.0 and s.method == "sde" and s.mode == "follow"
    assert s.steps_per_tick == 20
    assert set(defaults()) == {p.name for p in PARAMS}


@pytest.mark.parametrize("name,value,message", [
    ("dt_s", -1.0, "dt_s: -1 is outside the allowed range [1e-05, 0.01]"),
    ("publish_rate_hz", 5000.0, "publish_rate_hz: 5000 is outside the allowed range [1, 1000]"),
    ("mode", "drive", "mode: 'drive' is not one of follow, plant"),
    ("method", "fem", "method: 'fem' is not one of lumped, static, sde, cb"),
    ("alarm.warn_force_n", [1.0, -2.0], "alarm.warn_force_n[1]: -2 is outside"),
    ("predict.enabled", "yes", "predict.enabled: expected true or false"),
    ("nonsense", 1, "nonsense: not a parameter of twin_node"),
])
def test_bad_values_name_the_parameter_and_range(name, value, message):
    with pytest.raises(ConfigError) as exc:
        validate({name: value})
    assert message in str(exc.value)


def test_cross_checks():
    with pytest.raises(ConfigError, match="alarm.error_force_n: 1000 N is below alarm.warn_force_n 2000 N"):
        validate({"alarm.warn_force_n": [2000.0], "alarm.error_force_n": [1000.0]})
    with pytest.raises(ConfigError, match="dt_s: 0.01 s is longer than one tick"):
        validate({"dt_s": 0.01, "publish_rate_hz": 200.0})
