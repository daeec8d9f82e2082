"""The parameter machinery every node's settings use (rotor_twin.config.params), on a made-up node."""
import copy
import pickle
from dataclasses import dataclass

import pytest

from rotor_twin.config import ConfigError
from rotor_twin.config.params import ParamTable, check_overrides, defaults, load_params_yaml, param, param_table


@dataclass(frozen=True)
class _Pump:
    rate_hz: float = param(10.0, "pump rate [Hz]", 1.0, 100.0)
    topics: tuple[str, ...] = param((), "topics")
    alarm_limit_n: tuple[float, ...] = param((5.0,), "limit [N]", 0.0, 10.0, live=True, group="alarm")


PUMP = param_table(_Pump)


def test_the_table_is_looked_up_by_name_and_survives_pickling():
    assert isinstance(PUMP, ParamTable) and isinstance(PUMP, tuple)
    assert [p.name for p in PUMP] == ["rate_hz", "topics", "alarm.limit_n"]
    assert all(PUMP.by_name[p.name] is p for p in PUMP)
    with pytest.raises(TypeError):
        PUMP.by_name["x"] = PUMP[0]                        # the lookup is read-only
    for other in (pickle.loads(pickle.dumps(PUMP)), copy.deepcopy(PUMP)):
        assert type(other) is ParamTable and other == PUMP and other.by_name == PUMP.by_name
    assert defaults(PUMP) == {"rate_hz": 10.0, "topics": [], "alarm.limit_n": [5.0]}


def test_overrides_name_the_node_the_parameter_and_the_range():
    check_overrides({"rate_hz": 20.0, "use_sim_time": True, "qos_overrides./x.publisher.depth": 3}, PUMP, "pump")
    for values, message in [({"rate": 20.0}, "rate: not a parameter of pump; did you mean rate_hz?"),
                            ({"rate_hz": 20}, "rate_hz: expected a floating-point number (write 20.0, not 20)"),
                            ({"rate_hz": 200.0}, "rate_hz: 200 is outside the allowed range [1, 100] Hz"),
                            ({"alarm.limit_n": [11.0]}, "alarm.limit_n[0]: 11 is outside the allowed range")]:
        with pytest.raises(ConfigError) as exc:
            check_overrides(values, list(PUMP), "pump")    # a plain sequence of ParamDef works too
        assert str(exc.value).startswith(message), str(exc.value)


def test_a_parameter_file_section_is_found_by_node_name(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("pump:\n  ros__parameters:\n    rate_hz: 5.0\n    alarm: {limit_n: [1.0]}\n")
    assert load_params_yaml(f, "pump") == {"rate_hz": 5.0, "alarm.limit_n": [1.0]}
    with pytest.raises(ConfigError, match="no 'valve: ros__parameters:' section"):
        load_params_yaml(f, "valve")
