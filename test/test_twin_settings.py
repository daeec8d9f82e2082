"""The twin's parameter table, its YAML file and validation (issue 4)."""
from dataclasses import fields
from pathlib import Path

import pytest

from rotor_twin.config import ConfigError
from rotor_twin.config.params import defaults, load_params_yaml
from rotor_twin.twin.settings import PARAMS, TwinSettings, validate

ROOT = Path(__file__).resolve().parent.parent


def test_dataclass_and_table_agree():
    assert {f.name for f in fields(TwinSettings)} == {p.attr for p in PARAMS}


def test_yaml_file_and_declared_parameters_agree():
    values = load_params_yaml(ROOT / "config/twin_node.yaml", "twin_node")
    assert set(values) == {p.name for p in PARAMS}
    for p in PARAMS:
        expected = list(p.default) if p.kind == "double_array" else p.default
        assert values[p.name] == expected, p.name
    validate(values)


def test_defaults_are_valid_and_si():
    s = validate()
    assert s.dt_s <= 5e-4 and s.publish_rate_hz == 100.0 and s.method == "sde" and s.mode == "follow"
    assert s.steps_per_tick == 20
    assert set(defaults(PARAMS)) == {p.name for p in PARAMS}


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


# ------------------------------------------------------------------ one source (issue 9 item 4)
_UNIT_OF_SUFFIX = {"_s": "[s]", "_hz": "[Hz]", "_n": "[N]", "_rpm": "[rpm]", "_h": "[h]"}


def test_the_table_is_generated_from_the_dataclass_fields():
    from rotor_twin.config.params import ParamDef
    assert PARAMS == tuple(ParamDef.from_field(f) for f in fields(TwinSettings))
    assert [p.attr for p in PARAMS] == [f.name for f in fields(TwinSettings)]
    assert TwinSettings() == validate()                  # the field defaults are the parameter defaults
    for p in PARAMS:
        assert p.description and p.kind in ("double", "int", "bool", "string", "double_array"), p.name
        if p.kind in ("double", "int", "double_array") and p.name != "dof":
            assert p.lo is not None and p.lo <= (min(p.default) if p.kind == "double_array" else p.default) <= p.hi


@pytest.mark.parametrize("p", PARAMS, ids=lambda p: p.name)
def test_a_unit_suffix_is_stated_in_the_description(p):
    suffix = next((s for s in _UNIT_OF_SUFFIX if p.name.endswith(s)), None)
    if suffix is not None and p.kind != "string":
        assert _UNIT_OF_SUFFIX[suffix] in p.description, p.name


def test_live_parameters_are_the_alarm_forecast_and_life_thresholds():
    live = {p.name for p in PARAMS if not p.read_only}
    assert live == {n for n in (p.name for p in PARAMS) if n.startswith(("alarm.", "predict."))} | {
        "fatigue.warn_remaining_life_h", "fatigue.error_remaining_life_h"}
    by = {p.name: p for p in PARAMS}
    assert by["dt_s"].read_only and by["peaks_rate_hz"].read_only


def test_peaks_rate_parameter():
    by = {p.name: p for p in PARAMS}
    p = by["peaks_rate_hz"]
    assert (p.kind, p.default, p.lo, p.hi) == ("double", 10.0, 0.1, 1000.0) and "[Hz]" in p.description
    assert validate({"peaks_rate_hz": 50.0}).peaks_rate_hz == 50.0
    with pytest.raises(ConfigError, match=r"peaks_rate_hz: 0.01 is outside the allowed range \[0.1, 1000\] Hz"):
        validate({"peaks_rate_hz": 0.01})


def test_fatigue_defaults_are_the_monitors_own():
    from rotor_twin.fatigue.settings import FatigueSettings
    from rotor_twin.twin.fatigue_hook import fatigue_settings
    assert fatigue_settings(validate()) == FatigueSettings()


def test_a_field_without_param_metadata_is_refused():
    from dataclasses import dataclass, field

    from rotor_twin.config.params import param, param_table

    @dataclass(frozen=True)
    class Bad:
        x_s: float = field(default=1.0)

    with pytest.raises(TypeError, match="x_s: not made by param"):
        param_table(Bad)

    @dataclass(frozen=True)
    class Grouped:
        alarm_x_s: float = param(1.0, "x [s]", 0.0, 2.0, group="alarm")
        names: tuple[str, ...] = param((), "topics")

    (x, names) = param_table(Grouped)
    assert (x.name, x.attr, x.kind, x.read_only) == ("alarm.x_s", "alarm_x_s", "double", True)
    assert names.kind == "string_array"


def test_yaml_comments_state_the_units():
    """Each line of config/twin_node.yaml with a unit in its description says that unit in its comment."""
    text = (ROOT / "config/twin_node.yaml").read_text()
    leaf = {p.name.rsplit(".", 1)[-1]: p for p in PARAMS}
    for line in text.splitlines():
        key = line.strip().split(":", 1)[0]
        p = leaf.get(key)
        if p is None or "#" not in line or not p.description.endswith("]"):
            continue
        unit = p.description[p.description.rindex("["):]
        assert unit in line.split("#", 1)[1], line
