"""Settings of the live twin: one table of parameters shared by the ROS node, its YAML file and tests.

Each :class:`ParamDef` carries the name (dots group them: ``alarm.warn_force_n``), type, default,
a description with units, and the allowed range or choices.  :func:`validate` turns a mapping of
values into frozen :class:`TwinSettings`, raising ConfigError that names the parameter and its
allowed range; the node uses the same table to declare ROS parameters with descriptors and to
check changes in its parameter callback.
"""
from dataclasses import dataclass

from ..config import ConfigError
from ..config._checks import check_number
from ..methods import METHOD_HELP, METHODS

__all__ = ["ParamDef", "PARAMS", "TwinSettings", "validate", "defaults", "load_params_yaml", "check_overrides",
           "check_type", "check_paths", "unknown_message", "ROS_BUILTIN"]


@dataclass(frozen=True)
class ParamDef:
    name: str
    kind: str                  # 'double', 'int', 'bool', 'string', 'double_array', 'string_array'
    default: object
    description: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple = ()
    read_only: bool = True     # needs a restart (model, step, mode, topics); False: may change live

    @property
    def attr(self):
        return self.name.replace(".", "_")


PARAMS = (
    ParamDef("model_file", "string", "", "model file (YAML); empty: the packaged 10 MW model"),
    ParamDef("method", "string", "sde", METHOD_HELP, choices=METHODS),
    ParamDef("dof", "int", 0, "DOF as the paper counts them, first-order states for cm (0: the model file's default)",
             0, 2000),
    ParamDef("dt_s", "double", 5e-4, "integration step [s]", 1e-5, 1e-2),
    ParamDef("publish_rate_hz", "double", 100.0, "tick and publish rate [Hz]", 1.0, 1000.0),
    ParamDef("mode", "string", "follow", "follow: shaft speed comes in on a topic; plant: the twin integrates the "
             "driveline itself and publishes the speed", choices=("follow", "plant")),
    ParamDef("controller", "string", "builtin", "plant mode: builtin controllers, external commands, or external with "
             "fallback to builtin when commands go stale", choices=("builtin", "external", "external_with_fallback")),
    ParamDef("command_timeout_s", "double", 0.5, "external commands older than this are stale [s]", 0.01, 60.0),
    ParamDef("shaft_speed_topic", "string", "shaft_speed", "shaft speed, std_msgs/Float64 [rad/s]"),
    ParamDef("wind_speed_topic", "string", "wind_speed", "wind speed, std_msgs/Float64 [m/s]"),
    ParamDef("generator_torque_cmd_topic", "string", "generator_torque_cmd", "plant mode: torque command [N m]"),
    ParamDef("pitch_cmd_topic", "string", "pitch_cmd", "plant mode: collective pitch command [rad]"),
    ParamDef("bearing_forces_topic", "string", "bearing_forces",
             "prefix: WrenchStamped per bearing at <prefix>/<bearing>"),
    ParamDef("bearing_peaks_topic", "string", "bearing_force_peaks",
             "prefix: moving-window peak |force| per bearing and axis, WrenchStamped at <prefix>/<bearing>"),
    ParamDef("modal_states_topic", "string", "modal_states", "Float64MultiArray, 2 x n: q then qdot"),
    ParamDef("status_topic", "string", "twin/status", "Float64MultiArray [sim_time_s, ticks, late_ticks, "
             "inputs_received] after every tick (replay_node's lock-step acknowledgement)"),
    ParamDef("initial_speed_rpm", "double", 0.0, "plant mode: initial rotor speed [rpm]", 0.0, 100.0),
    ParamDef("wind_filter_time_constant_s", "double", 5.0, "plant mode: rotor-effective wind filter 1/(tau s + 1) "
             "[s] (the paper's 5 s)", 0.0, 600.0),
    ParamDef("max_speed_rpm", "double", 25.7, "speeds above this are rejected as absurd [rpm] (3 x rated)",
             0.1, 1000.0),
    ParamDef("speed_timeout_s", "double", 0.5, "no accepted speed for this long: STALE [s]", 0.01, 3600.0),
    ParamDef("envelope_window_s", "double", 1.0, "moving window of the published peak forces [s]", 0.01, 600.0),
    ParamDef("alarm.warn_force_n", "double_array", [30000.0], "WARN limit per bearing [N] (one value: all bearings)",
             0.0, 1e9, read_only=False),
    ParamDef("alarm.error_force_n", "double_array", [40000.0], "ERROR limit per bearing [N] (one value: all)",
             0.0, 1e9, read_only=False),
    ParamDef("alarm.hysteresis", "double", 0.1, "a level clears below limit x (1 - hysteresis) [-]", 0.0, 0.9,
             read_only=False),
    ParamDef("alarm.on_delay_s", "double", 0.2, "above a limit this long before the level rises [s]", 0.0, 600.0,
             read_only=False),
    ParamDef("alarm.off_delay_s", "double", 1.0, "below the clear level this long before it falls [s]", 0.0, 600.0,
             read_only=False),
    ParamDef("predict.enabled", "bool", True, "forecast exceedances from the steady-state response and speed trend",
             read_only=False),
    ParamDef("predict.horizon_s", "double", 30.0, "look-ahead of the forecast [s]", 0.1, 3600.0, read_only=False),
    ParamDef("predict.trend_window_s", "double", 2.0, "speed-trend fit window [s]", 0.05, 600.0, read_only=False),
    ParamDef("diagnostics_rate_hz", "double", 2.0, "/diagnostics publish rate [Hz]", 0.1, 100.0),
    ParamDef("peaks_rate_hz", "double", 10.0, "bearing_force_peaks publish rate [Hz] (at most publish_rate_hz; "
             "wall time: twin/status too)", 0.1, 1000.0),
    ParamDef("record_file", "string", "",
             "record inputs and outputs to this rosbag2 bag directory (MCAP; *.mcap: one file; empty: none)"),
    ParamDef("record_flush_period_s", "double", 0.5, "recording: flush to disk at least this often [s]", 0.01, 60.0),
    ParamDef("cache_dir", "string", "", "cache of built models keyed by model-file content (empty: ~/.cache/"
             "rotor_twin/models; 'off': no cache)"),
    ParamDef("fatigue.enabled", "bool", True, "count rainflow cycles of every bearing force online and publish "
             "bearing_damage"),
    ParamDef("fatigue.topic", "string", "bearing_damage", "Float64MultiArray 5 x channels: DEL over the window, DEL "
             "over the run [N], damage [-], damage rate [1/h], remaining life [h]"),
    ParamDef("fatigue.publish_rate_hz", "double", 1.0, "bearing_damage publish rate [Hz]", 0.01, 100.0),
    ParamDef("fatigue.window_s", "double", 600.0, "moving window of the DEL and the damage rate [s]", 1.0, 86400.0),
    ParamDef("fatigue.window_blocks", "int", 10, "the window is counted in this many consecutive blocks", 1, 1000),
    ParamDef("fatigue.warn_remaining_life_h", "double", 43830.0, "WARN when the remaining life at the current "
             "damage rate falls below this [h] (5 years)", 0.0, 1e9, read_only=False),
    ParamDef("fatigue.error_remaining_life_h", "double", 8766.0, "ERROR below this remaining life [h] (1 year)",
             0.0, 1e9, read_only=False),
    ParamDef("fatigue.state_file", "string", "", "accumulated damage persists here (JSON, written atomically; "
             "empty: not persisted)"),
    ParamDef("fatigue.save_period_s", "double", 10.0, "write the state file at least this often [s]", 0.1, 86400.0),
)
_BY_NAME = {p.name: p for p in PARAMS}


@dataclass(frozen=True)
class TwinSettings:
    """Validated twin parameters; attribute names are the parameter names with dots as underscores."""

    model_file: str
    method: str
    dof: int
    dt_s: float
    publish_rate_hz: float
    mode: str
    controller: str
    command_timeout_s: float
    shaft_speed_topic: str
    wind_speed_topic: str
    generator_torque_cmd_topic: str
    pitch_cmd_topic: str
    bearing_forces_topic: str
    bearing_peaks_topic: str
    modal_states_topic: str
    status_topic: str
    initial_speed_rpm: float
    wind_filter_time_constant_s: float
    max_speed_rpm: float
    speed_timeout_s: float
    envelope_window_s: float
    alarm_warn_force_n: tuple
    alarm_error_force_n: tuple
    alarm_hysteresis: float
    alarm_on_delay_s: float
    alarm_off_delay_s: float
    predict_enabled: bool
    predict_horizon_s: float
    predict_trend_window_s: float
    diagnostics_rate_hz: float
    record_file: str
    record_flush_period_s: float
    cache_dir: str
    fatigue_enabled: bool = True
    fatigue_topic: str = "bearing_damage"
    fatigue_publish_rate_hz: float = 1.0
    fatigue_window_s: float = 600.0
    fatigue_window_blocks: int = 10
    fatigue_warn_remaining_life_h: float = 43830.0
    fatigue_error_remaining_life_h: float = 8766.0
    fatigue_state_file: str = ""
    fatigue_save_period_s: float = 10.0
    peaks_rate_hz: float = 10.0

    @property
    def steps_per_tick(self):
        """Integration steps per tick at the nominal rate (the loop integrates whatever is due)."""
        return max(int(round(1.0 / (self.publish_rate_hz * self.dt_s))), 1)


def _unit(p: ParamDef):
    """The unit in a description's trailing brackets ('integration step [s]' -> ' s'), or ''."""
    d = p.description
    return f" {d[d.rindex('[') + 1:-1]}" if d.endswith("]") and "[" in d else ""


_KIND_TEXT = {"double": "a floating-point number", "int": "an integer", "bool": "true or false",
              "string": "a string", "double_array": "a list of floating-point numbers",
              "string_array": "a list of strings, e.g. [/wind_speed]"}


def _type_name(value):
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, int):
        return f"the integer {value}"
    if isinstance(value, float):
        return f"the number {value:g}"
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, (list, tuple)):
        return f"the list {list(value)!r}"
    return repr(value)


def check_type(p: ParamDef, value):
    """Raise ConfigError when ``value`` has the wrong ROS type for ``p`` (an integer is not a double).

    ROS 2 parameters are typed: ``dt_s:=1`` is an integer and would not be accepted for a double
    parameter, so the message says how to write it.
    """
    kind = p.kind
    ok = {"double": lambda v: isinstance(v, float),
          "int": lambda v: isinstance(v, int) and not isinstance(v, bool),
          "bool": lambda v: isinstance(v, bool),
          "string": lambda v: isinstance(v, str),
          "double_array": lambda v: isinstance(v, (list, tuple)) and all(isinstance(x, float) for x in v),
          "string_array": lambda v: isinstance(v, (list, tuple)) and all(isinstance(x, str) for x in v)}[kind]
    if ok(value):
        return
    hint = ""
    if kind == "double" and isinstance(value, int) and not isinstance(value, bool):
        hint = f" (write {value}.0, not {value})"
    elif kind == "double_array" and isinstance(value, (list, tuple)):
        hint = " (write every number with a decimal point, e.g. [30000.0])"
    rng = f"; allowed range [{p.lo:g}, {p.hi:g}]{_unit(p)}" if p.lo is not None and kind != "double_array" else ""
    choices = f"; one of {', '.join(p.choices)}" if p.choices else ""
    raise ConfigError(f"{p.name}: expected {_KIND_TEXT[kind]}{hint}, got {_type_name(value)}{rng}{choices}")


def _check(p: ParamDef, value):
    where = p.name
    if p.kind == "string":
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        if p.choices and value not in p.choices:
            raise ConfigError(f"{where}: {value!r} is not one of {', '.join(p.choices)}")
        return value
    if p.kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if p.kind == "string_array":
        return tuple(value or ())
    try:
        if p.kind == "double_array":
            seq = [value] if isinstance(value, (int, float)) and not isinstance(value, bool) else list(value or ())
            if not seq:
                raise ConfigError(f"{where}: expected at least one number")
            return tuple(check_number(v, f"{where}[{i}]", lo=p.lo, hi=p.hi) for i, v in enumerate(seq))
        return check_number(value, where, lo=p.lo, hi=p.hi, integer=p.kind == "int")
    except ConfigError as exc:
        raise ConfigError(f"{exc}{_unit(p)}") from None


def defaults():
    """{name: default} for every parameter."""
    return {p.name: p.default for p in PARAMS}


def validate(values=None, base: TwinSettings = None) -> TwinSettings:
    """Settings from ``values`` (names as in :data:`PARAMS`) over ``base`` or the defaults.

    Raises ConfigError naming the parameter and the allowed range, also for unknown names.
    """
    merged = {p.name: getattr(base, p.attr) for p in PARAMS} if base is not None else defaults()
    for k, v in (values or {}).items():
        if k not in _BY_NAME:
            raise ConfigError(unknown_message(k, _BY_NAME))
        merged[k] = v
    checked = {p.attr: _check(p, merged[p.name]) for p in PARAMS}
    s = TwinSettings(**checked)
    for w, e in zip(s.alarm_warn_force_n, s.alarm_error_force_n):
        if e < w:
            raise ConfigError(f"alarm.error_force_n: {e:g} N is below alarm.warn_force_n {w:g} N; allowed "
                              "at least alarm.warn_force_n")
    if s.fatigue_error_remaining_life_h > s.fatigue_warn_remaining_life_h:
        raise ConfigError(f"fatigue.error_remaining_life_h: {s.fatigue_error_remaining_life_h:g} h is above "
                          f"fatigue.warn_remaining_life_h {s.fatigue_warn_remaining_life_h:g} h; allowed at most "
                          "fatigue.warn_remaining_life_h")
    if s.dt_s * s.publish_rate_hz > 1.0 + 1e-9:
        raise ConfigError(f"dt_s: {s.dt_s:g} s is longer than one tick at publish_rate_hz "
                          f"{s.publish_rate_hz:g} Hz; allowed dt_s <= {1.0 / s.publish_rate_hz:g} s")
    return s


ROS_BUILTIN = ("use_sim_time", "start_type_description_service")
"""Parameters every rclpy node declares itself (also allowed: ``qos_overrides.*``)."""


def unknown_message(name, known, node_name="twin_node"):
    """'<name>: not a parameter of <node>; did you mean <nearest>?' (one line)."""
    import difflib
    names = sorted(known)
    near = difflib.get_close_matches(name, names, n=1, cutoff=0.5)
    hint = f"; did you mean {near[0]}?" if near else ""
    return (f"{name}: not a parameter of {node_name}{hint} (known: {', '.join(names)})")


def check_overrides(values, params=PARAMS, node_name="twin_node"):
    """Check start-up parameter overrides (names, ROS types, values) before they are declared.

    Parameters
    ----------
    values : dict
        {name: value} as ROS parsed them (``dt_s:=1`` is an int, ``dt_s:=nan`` a float).
    params : sequence of ParamDef
        The node's parameter table.

    Raises
    ------
    ConfigError
        One line ``<name>: <what is wrong and what is allowed>``: an unknown name (with the
        nearest known name), a wrong type, or a value out of range.
    """
    table = {p.name: p for p in params}
    for name, value in values.items():
        if name in ROS_BUILTIN or name.startswith("qos_overrides."):
            continue
        p = table.get(name)
        if p is None:
            raise ConfigError(unknown_message(name, table, node_name))
        check_type(p, value)
        _check(p, list(value) if p.kind == "double_array" else value)


def check_paths(s: TwinSettings):
    """Check the output paths of validated settings before anything is built: the record file
    (its directory must exist; not a directory; writable) and an explicit cache directory."""
    from ..outputs import check_output_dir, check_output_file
    if s.record_file:
        check_output_file(s.record_file, "record_file", create_parents=False)
    if s.cache_dir and s.cache_dir not in ("off", "none"):
        check_output_dir(s.cache_dir, "cache_dir")


def _flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def load_params_yaml(path, node_name="twin_node"):
    """Flattened ``ros__parameters`` of ``node_name`` (or ``/**``) from a ROS 2 parameter file."""
    from ..config import read_yaml
    data, _ = read_yaml(path)
    for key in (node_name, "/" + node_name, "/**"):
        if isinstance(data, dict) and key in data:
            params = data[key].get("ros__parameters", {}) if isinstance(data[key], dict) else {}
            return _flatten(params)
    raise ConfigError(f"{path}: no '{node_name}: ros__parameters:' section")


