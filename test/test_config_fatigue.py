"""The model file's fatigue section and the twin's fatigue.* parameters: validated, one-line errors."""
import pytest

from rotor_twin.config import ConfigError, load_model, parse_model, read_yaml
from rotor_twin.resources import config_path
from rotor_twin.twin.settings import validate


def model_with(fatigue):
    data, _ = read_yaml(config_path("turbine_10mw.yaml"))
    if fatigue is None:
        data.pop("fatigue")
    else:
        data["fatigue"] = fatigue
    return parse_model(data, source="m.yaml")


def test_shipped_models_have_one_curve_per_bearing():
    for name in ("turbine_10mw.yaml", "paper_table1.yaml"):
        spec = load_model(config_path(name))
        assert spec.fatigue.from_file and len(spec.fatigue.sn_curves) == len(spec.bearings)
        assert spec.fatigue.f_eq_hz == 1.0 and spec.fatigue.curve(1).wohler_m == 4.0


def test_per_bearing_curves_and_defaults():
    curves = [{"wohler_m": m, "s_ref_n": 1e6, "n_ref_cycles": 1e7} for m in (3.0, 10 / 3, 4.0, 5.0)]
    spec = model_with({"f_eq_hz": 0.5, "sn_curves": curves})
    assert [c.wohler_m for c in spec.fatigue.sn_curves] == [3.0, 10 / 3, 4.0, 5.0] and spec.fatigue.f_eq_hz == 0.5
    default = model_with(None).fatigue
    assert not default.from_file and len(default.sn_curves) == 4


@pytest.mark.parametrize("fatigue, message", [
    ({"sn_curves": [{"wohler_m": 0.5, "s_ref_n": 1e6, "n_ref_cycles": 1e6}]},
     "m.yaml: fatigue.sn_curves[0].wohler_m: 0.5 is outside the allowed range [1, 20]"),
    ({"sn_curves": [{"wohler_m": 4, "s_ref_n": 0.0, "n_ref_cycles": 1e6}]},
     "fatigue.sn_curves[0].s_ref_n: 0 is outside the allowed range (0, 1e+12]"),
    ({"sn_curves": [{"wohler_m": 4, "s_ref_n": 1e6}]}, "fatigue.sn_curves[0].n_ref_cycles: missing required key"),
    ({"sn_curves": [{"wohler_m": 4, "s_ref_n": 1e6, "n_ref_cycles": 1e6}] * 2},
     "fatigue.sn_curves: give 1 entry (all bearings) or 4 (one per bearing, in the order of bearings), got 2"),
    ({"f_eq_hz": -1, "sn_curves": [{"wohler_m": 4, "s_ref_n": 1e6, "n_ref_cycles": 1e6}]},
     "fatigue.f_eq_hz: -1 is outside the allowed range (0, 1e+06]"),
    ({"sn_curve": []}, "fatigue.sn_curves: missing required key"),
    ({"sn_curves": [{"wohler_m": 4, "s_ref_n": 1e6, "n_ref_cycles": 1e6, "slope": 3}]}, "unknown key(s) slope"),
])
def test_bad_fatigue_sections_name_the_key(fatigue, message):
    with pytest.raises(ConfigError) as exc:
        model_with(fatigue)
    assert message in str(exc.value) and "\n" not in str(exc.value)


def test_twin_fatigue_parameters_are_checked():
    s = validate({"fatigue.window_s": 60.0, "fatigue.warn_remaining_life_h": 100.0,
                  "fatigue.error_remaining_life_h": 10.0})
    assert s.fatigue_window_s == 60.0 and s.fatigue_enabled
    with pytest.raises(ConfigError, match="fatigue.error_remaining_life_h: 200 h is above fatigue.warn_remaining"):
        validate({"fatigue.warn_remaining_life_h": 100.0, "fatigue.error_remaining_life_h": 200.0})
    with pytest.raises(ConfigError, match=r"^fatigue.publish_rate_hz: 0 is outside the allowed range"):
        validate({"fatigue.publish_rate_hz": 0.0})
