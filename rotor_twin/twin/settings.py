"""Settings of the live twin: one table of parameters shared by the ROS node, its YAML file and tests.

Every parameter is written once, as a field of the frozen dataclass :class:`TwinSettings` made by
:func:`~rotor_twin.config.params.param`: its default, and in the field's metadata its ROS type, a
description ending in its unit (``[s]``), the allowed range or choices and whether it may change
while the node runs.  :data:`PARAMS`, the ROS parameter table, is generated from those fields
(:func:`~rotor_twin.config.params.param_table`, the machinery every node's settings share); dots
group names (``alarm.warn_force_n`` is the field ``alarm_warn_force_n``).  :func:`validate` turns a
mapping of values into TwinSettings, raising ConfigError that names the parameter and its allowed
range, and adds the twin's checks across parameters; the node uses the same table to declare ROS
parameters with descriptors and to check changes in its parameter callback.
"""
from dataclasses import dataclass

from ..config import ConfigError
from ..config.params import check_value, defaults, param, param_table, unknown_message
from ..config.scenario import WIND_FILTER_TIME_CONSTANT_S
from ..estimate.tables import NoiseSettings
from ..fatigue.settings import FatigueSettings
from ..methods import METHOD_HELP, METHODS
from .modes import Controller, Mode, choices
from .sink import status_description

__all__ = ["PARAMS", "TwinSettings", "validate", "check_paths"]

_FAT = FatigueSettings        # the fatigue defaults are FatigueSettings' own


@dataclass(frozen=True)
class TwinSettings:
    """Validated twin parameters; attribute names are the parameter names with dots as underscores.

    Each field's default, unit, range and live-changeability are in its :func:`param` metadata;
    :data:`PARAMS` is generated from them.
    """

    model_file: str = param("", "model file (YAML); empty: the packaged 10 MW model")
    method: str = param("sde", METHOD_HELP, choices=METHODS)
    dof: int = param(0, "DOF as the paper counts them, first-order states for cm (0: the model file's default)",
                     0, 2000)
    dt_s: float = param(5e-4, "integration step [s]", 1e-5, 1e-2)
    publish_rate_hz: float = param(100.0, "tick and publish rate [Hz]", 1.0, 1000.0)
    peaks_rate_hz: float = param(10.0, "bearing_force_peaks (and, on wall time, twin/status) publish rate [Hz] "
                                 "(at most publish_rate_hz)", 0.1, 1000.0)
    mode: str = param(Mode.FOLLOW.value, "follow: shaft speed comes in on a topic; plant: the twin integrates the "
                      "driveline itself and publishes the speed", choices=choices(Mode))
    controller: str = param(Controller.BUILTIN.value, "plant mode: builtin controllers, external commands, or "
                            "external with fallback to builtin when commands go stale",
                            choices=choices(Controller))
    command_timeout_s: float = param(0.5, "external commands older than this are stale [s]", 0.01, 60.0)
    shaft_speed_topic: str = param("shaft_speed", "shaft speed, std_msgs/Float64 [rad/s]")
    wind_speed_topic: str = param("wind_speed", "wind speed, std_msgs/Float64 [m/s]")
    generator_torque_cmd_topic: str = param("generator_torque_cmd", "plant mode: torque command [N m]")
    pitch_cmd_topic: str = param("pitch_cmd", "plant mode: collective pitch command [rad]")
    bearing_forces_topic: str = param("bearing_forces", "prefix: WrenchStamped per bearing at <prefix>/<bearing>")
    bearing_peaks_topic: str = param("bearing_force_peaks", "prefix: moving-window peak |force| per bearing and "
                                     "axis, WrenchStamped at <prefix>/<bearing>")
    modal_states_topic: str = param("modal_states", "Float64MultiArray, 2 x n: q then qdot")
    status_topic: str = param("twin/status", status_description())
    initial_speed_rpm: float = param(0.0, "plant mode: initial rotor speed [rpm]", 0.0, 100.0)
    wind_filter_time_constant_s: float = param(WIND_FILTER_TIME_CONSTANT_S, "plant mode: rotor-effective wind "
                                               "filter 1/(tau s + 1) [s] (the paper's 5 s)", 0.0, 600.0)
    max_speed_rpm: float = param(25.7, "speeds above this are rejected as absurd [rpm] (3 x rated)", 0.1, 1000.0)
    speed_timeout_s: float = param(0.5, "no accepted speed for this long: STALE [s]", 0.01, 3600.0)
    envelope_window_s: float = param(1.0, "moving window of the published peak forces [s]", 0.01, 600.0)
    alarm_warn_force_n: tuple[float, ...] = param((30000.0,), "WARN limit per bearing [N] (one value: all "
                                                  "bearings)", 0.0, 1e9, live=True, group="alarm")
    alarm_error_force_n: tuple[float, ...] = param((40000.0,), "ERROR limit per bearing [N] (one value: all)",
                                                   0.0, 1e9, live=True, group="alarm")
    alarm_hysteresis: float = param(0.1, "a level clears below limit x (1 - hysteresis) [-]", 0.0, 0.9, live=True,
                                    group="alarm")
    alarm_on_delay_s: float = param(0.2, "above a limit this long before the level rises [s]", 0.0, 600.0,
                                    live=True, group="alarm")
    alarm_off_delay_s: float = param(1.0, "below the clear level this long before it falls [s]", 0.0, 600.0,
                                     live=True, group="alarm")
    predict_enabled: bool = param(True, "forecast exceedances from the steady-state response and speed trend",
                                  live=True, group="predict")
    predict_horizon_s: float = param(30.0, "look-ahead of the forecast [s]", 0.1, 3600.0, live=True,
                                     group="predict")
    predict_trend_window_s: float = param(2.0, "speed-trend fit window [s]", 0.05, 600.0, live=True,
                                          group="predict")
    diagnostics_rate_hz: float = param(2.0, "/diagnostics publish rate [Hz]", 0.1, 100.0)
    record_file: str = param("", "record inputs and outputs to this rosbag2 bag directory (MCAP; *.mcap: one "
                             "file; empty: none)")
    record_flush_period_s: float = param(0.5, "recording: flush to disk at least this often [s]", 0.01, 60.0)
    cache_dir: str = param("", "cache of built models keyed by model-file content (empty: ~/.cache/rotor_twin/"
                           "models; 'off': no cache)")
    fatigue_enabled: bool = param(True, "count rainflow cycles of every bearing force online and publish "
                                  "bearing_damage", group="fatigue")
    fatigue_topic: str = param("bearing_damage", "Float64MultiArray 5 x channels: DEL over the window, DEL over "
                               "the run [N], damage [-], damage rate [1/h], remaining life [h]", group="fatigue")
    fatigue_publish_rate_hz: float = param(1.0, "bearing_damage publish rate [Hz]", 0.01, 100.0, group="fatigue")
    fatigue_window_s: float = param(_FAT.window_s, "moving window of the DEL and the damage rate [s]",
                                    1.0, 86400.0, group="fatigue")
    fatigue_window_blocks: int = param(_FAT.blocks, "the window is counted in this many consecutive blocks",
                                       1, 1000, group="fatigue")
    fatigue_warn_remaining_life_h: float = param(_FAT.warn_remaining_life_h, "WARN when the remaining life at "
                                                 "the current damage rate falls below this [h] (5 years)",
                                                 0.0, 1e9, live=True, group="fatigue")
    fatigue_error_remaining_life_h: float = param(_FAT.error_remaining_life_h, "ERROR below this remaining life "
                                                  "[h] (1 year)", 0.0, 1e9, live=True, group="fatigue")
    fatigue_state_file: str = param(_FAT.state_file, "accumulated damage persists here (JSON, written "
                                    "atomically; empty: not persisted)", group="fatigue")
    fatigue_save_period_s: float = param(_FAT.save_period_s, "write the state file at least this often [s]",
                                         0.1, 86400.0, group="fatigue")

    estimator_enabled: bool = param(False, "correct the twin with the vibration sensors (a speed-scheduled Kalman "
                                    "filter): the published bearing forces become estimates", group="estimator")
    estimator_sensors_file: str = param("", "the sensors (a YAML sensors list; empty: the model file's sensors "
                                        "section); their sample rate must be 1 / dt_s", group="estimator")
    estimator_sensors_topic: str = param("sensors", "prefix: trajectory_msgs/JointTrajectory batches at "
                                         "<prefix>/<sensor> (one sample per point)", group="estimator")
    estimator_force_std_topic: str = param("bearing_force_std", "prefix: WrenchStamped per bearing at "
                                           "<prefix>/<bearing>, force x, y the estimates' standard deviations [N]",
                                           group="estimator")
    estimator_excitation_topic: str = param("excitation", "prefix: WrenchStamped per source at <prefix>/<source>, "
                                            "force x, y its identified F_x, F_y [N]; and <prefix>_identified, "
                                            "Float64MultiArray 4 x sources: amplitude [N], its std [N], phase [rad], "
                                            "its std [rad]", group="estimator")
    estimator_status_topic: str = param("estimator/status", "Float64MultiArray of the estimator's numbers, with "
                                        "every estimate (fields in its layout label)", group="estimator")
    estimator_variant: str = param("steady", "steady: blended steady-state gains; full: covariance update every "
                                   "step", choices=("steady", "full"), group="estimator")
    estimator_delay_s: float = param(0.06, "the filter runs this far behind the twin's time: samples up to this "
                                     "late are used, later ones are counted and dropped [s] (a 50 ms batch and "
                                     "10 ms of transport)", 0.0, 1.0, group="estimator")
    estimator_future_tolerance_s: float = param(0.1, "samples stamped further ahead of the twin's time are "
                                                "counted and dropped [s]", 0.0, 10.0, group="estimator")
    estimator_sensor_timeout_s: float = param(0.25, "no sample from a sensor for this long: STALE, the filter "
                                              "runs on the others [s]", 0.001, 3600.0, group="estimator")
    estimator_gate_sigma: float = param(0.0, "per-sample Mahalanobis gate: a sample whose innovation lies beyond "
                                        "this many standard deviations is not used [-] (0: no gate)", 0.0, 100.0,
                                        group="estimator")
    estimator_settle_s: float = param(5.0, "steady variant: the first seconds with the full covariance update [s]",
                                      0.0, 3600.0, group="estimator")
    estimator_baseline_s: float = param(120.0, "fault detection learns the healthy NIS and amplitudes over this "
                                        "time from the first estimate [s]", 1.0, 86400.0, group="estimator")
    estimator_alarms_per_day: float = param(1.0, "false-alarm budget of the fault detection [1/day] (the NIS "
                                            "test takes half, the excitation tests the other half)", 1e-6, 1e4,
                                            group="estimator")
    estimator_model_error: float = param(NoiseSettings.model_error, "relative one-step model error of the "
                                         "process noise [-] (the tuning rule of rotor_twin.estimate.tables)",
                                         0.0, 10.0, group="estimator")
    estimator_amplitude_walk: float = param(NoiseSettings.amplitude_walk_per_sqrt_s, "random-walk rate of the "
                                            "excitation amplitude factors [1/sqrt(s)]", 1e-9, 10.0, group="estimator")
    estimator_grid_step_rpm: float = param(0.25, "speed grid of the filter tables, 0 to max_speed_rpm [rpm]",
                                           0.01, 10.0, group="estimator")

    @property
    def dt_ns(self):
        """The integration step in integer nanoseconds (as :class:`~rotor_twin.twin.core.TwinCore` holds it)."""
        return int(round(self.dt_s * 1e9))

    @property
    def tick_period_ns(self):
        """The tick and output period [ns]: ``1 / publish_rate_hz`` rounded to whole steps (at least one),
        so the output instants lie on the step grid.  The one place the period is derived (the live
        loop, the node's timer or deadline and the benchmarks use it)."""
        dt_ns = self.dt_ns
        return max(dt_ns, int(round(1e9 / self.publish_rate_hz / dt_ns)) * dt_ns)

    @property
    def steps_per_tick(self):
        """Integration steps per tick at the nominal rate (the loop integrates whatever is due)."""
        return self.tick_period_ns // self.dt_ns


PARAMS = param_table(TwinSettings)
"""twin_node's ROS parameter table, generated from :class:`TwinSettings`'s fields."""
def validate(values=None, base: TwinSettings = None) -> TwinSettings:
    """Settings from ``values`` (names as in :data:`PARAMS`) over ``base`` or the defaults.

    Raises ConfigError naming the parameter and the allowed range, also for unknown names.
    """
    merged = {p.name: getattr(base, p.attr) for p in PARAMS} if base is not None else defaults(PARAMS)
    for k, v in (values or {}).items():
        if k not in PARAMS.by_name:
            raise ConfigError(unknown_message(k, PARAMS.by_name, "twin_node"))
        merged[k] = v
    checked = {p.attr: check_value(p, merged[p.name]) for p in PARAMS}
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


def check_paths(s: TwinSettings):
    """Check the output paths of validated settings before anything is built: the record file
    (its directory must exist; not a directory; writable) and an explicit cache directory."""
    from ..outputs import check_output_dir, check_output_file
    if s.record_file:
        check_output_file(s.record_file, "record_file", create_parents=False)
    if s.cache_dir and s.cache_dir not in ("off", "none"):
        check_output_dir(s.cache_dir, "cache_dir")
