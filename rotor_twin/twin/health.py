"""The twin's health and alarms: inputs, sim clock, exceedance, forecast and loop, without ROS.

:class:`TwinHealth` wires the :mod:`rotor_twin.monitor` components to the twin's signals and
returns diagnostics as (name, level, message, values) tuples, which the node turns into
diagnostic_msgs/DiagnosticStatus.  Per tick it costs about 30 us (envelope, alarm, forecast);
the per-bearing summaries are built only at the diagnostics rate.
"""
import math

import numpy as np

from ..config import ConfigError
from ..monitor import (
    ERROR,
    LOOP_WINDOW_S,
    MAX_PITCH_COMMAND_RAD,
    MAX_TORQUE_COMMAND_N_M,
    MIN_PITCH_COMMAND_RAD,
    MIN_WIND_TIMEOUT_S,
    OK,
    ExceedanceAlarm,
    ExceedanceForecast,
    ExceedanceSettings,
    LoopHealth,
    PeakEnvelope,
    SpeedInput,
    pitch_command_input,
    sim_clock_input,
    torque_command_input,
    wind_input,
)
from ..units import RPM_TO_RAD_S
from .modes import Controller, Mode
from .settings import TwinSettings

FORECAST_RESCALE = 0.005
"""The forecast's table follows the identified amplitude factors (:meth:`TwinHealth.scale_forecast`) when one
moved by more than this share since the table in use (0.5 %: well inside the forecast's own accuracy; a
steady factor then costs nothing)."""

__all__ = ["TwinHealth", "channel_limits", "FORECAST_RESCALE"]

PREFIX = "rotor_twin: "
MIN_FORECAST_RATE_RAD_S2 = 0.01 * RPM_TO_RAD_S      # slower trends than 0.01 rpm/s are "steady"
FAULTS_KEPT = 20              # model faults remembered (the latest is reported)
FAULT_RECENT_S = 10.0         # the model diagnostic stays ERROR this long after a fault [s]


def channel_limits(values, n_bearings, name):
    """Per-bearing limits (one value or one per bearing) as per-channel (x, y) arrays."""
    v = list(values)
    if len(v) == 1:
        v = v * n_bearings
    if len(v) != n_bearings:
        raise ConfigError(f"parameter {name}: give 1 value or {n_bearings} (one per bearing), got {len(v)}")
    return np.repeat(np.asarray(v, dtype=float), 2)


class TwinHealth:
    """Monitors of one twin.

    Parameters
    ----------
    settings : TwinSettings
    bearing_names : sequence of str
    forecast_speeds_rad_s, forecast_amplitude_n : ndarray, shapes (s,), (s, 2 n_bearings)
        The model's steady-state bearing-force amplitude over speed.
    sim_time : bool
        The node runs on /clock (loop health then has no real-time target).
    forecast_orders : (ndarray (s, P, 2 n_bearings), ndarray (P,) int), optional
        Each excitation order's share of that amplitude (its phasors' moduli; the table is their sum)
        and its one source (-1: several share it) (:func:`~rotor_twin.twin.build.forecast_sources`):
        with it, :meth:`scale_forecast` scales the forecast by identified amplitude factors.
    """

    def __init__(self, settings: TwinSettings, bearing_names, forecast_speeds_rad_s, forecast_amplitude_n,
                 sim_time=False, forecast_orders=None):
        self.names = tuple(bearing_names)
        self.channels = tuple(f"{b}.{a}" for b in self.names for a in ("fx", "fy"))
        self.speeds = np.asarray(forecast_speeds_rad_s)
        self.amp = np.asarray(forecast_amplitude_n)
        self.order_amp, self.order_source = (None, None) if forecast_orders is None else forecast_orders
        self.forecast_scale = None                # the amplitude factors the forecast's table is scaled by
        self._forecast_amp = self.amp
        self.sim_time = sim_time
        s = settings
        self.inputs = {"speed": SpeedInput(s.max_speed_rpm * RPM_TO_RAD_S, s.speed_timeout_s)}
        if s.mode == Mode.PLANT:
            self.inputs["wind"] = wind_input(max(s.speed_timeout_s, MIN_WIND_TIMEOUT_S))
            if s.controller != Controller.BUILTIN:
                self.inputs["torque"] = torque_command_input(MAX_TORQUE_COMMAND_N_M, s.command_timeout_s)
                self.inputs["pitch"] = pitch_command_input(MIN_PITCH_COMMAND_RAD, MAX_PITCH_COMMAND_RAD,
                                                           s.command_timeout_s)
        self.topics = {"speed": s.shaft_speed_topic, "wind": s.wind_speed_topic,
                       "torque": s.generator_torque_cmd_topic, "pitch": s.pitch_cmd_topic}
        self.clock = sim_clock_input(s.publish_rate_hz)
        self.loop = LoopHealth(s.publish_rate_hz, LOOP_WINDOW_S, real_time_factor=None if sim_time else 1.0)
        self.faults = []
        self.t_s = 0.0
        self.omega = 0.0
        self.forecast_result = None
        self._configure(s)

    def _configure(self, s: TwinSettings):
        nb = len(self.names)
        warn = channel_limits(s.alarm_warn_force_n, nb, "alarm.warn_force_n")
        err = channel_limits(s.alarm_error_force_n, nb, "alarm.error_force_n")
        if np.any(warn <= 0):
            raise ConfigError("parameter alarm.warn_force_n: limits must be > 0 N")
        self.settings = s
        self.envelope = PeakEnvelope(len(self.channels), s.envelope_window_s)
        self._fed_peak = self._env = None         # the read-only peaks fed last, the window maximum then
        self.alarm = ExceedanceAlarm(ExceedanceSettings(warn, err, s.alarm_hysteresis, s.alarm_on_delay_s,
                                                        s.alarm_off_delay_s), self.channels)
        self._warn = warn
        self._build_forecast()

    def _build_forecast(self):
        s = self.settings
        self.forecast = None
        if s.predict_enabled:
            self.forecast = ExceedanceForecast(self.speeds, self._forecast_amp, self._warn, s.predict_horizon_s,
                                               MIN_FORECAST_RATE_RAD_S2, s.predict_trend_window_s, self.channels)

    def scale_forecast(self, factors):
        """The estimator identified each source's amplitude factor (S,) [-]: the forecast's steady table,
        linear in each order's force, becomes sum_p factor_p |y_p(Omega)| with the factor of the order's
        source (the nominal table at factors 1; an order several sources share keeps its nominal share:
        their sum depends on their phases too).  Rebuilt only when a factor moved by more than
        :data:`FORECAST_RESCALE` since the table in use (the speed trend carries over).  Without the
        orders' shares: nothing."""
        if self.order_amp is None:
            return
        f = np.maximum(np.asarray(factors, dtype=float), 0.0)
        if not np.all(np.isfinite(f)) or (len(self.order_source) and f.shape[0] <= self.order_source.max()):
            return
        old = self.forecast_scale
        if old is not None and old.shape == f.shape and np.all(np.abs(f - old) <= FORECAST_RESCALE * old):
            return
        self.forecast_scale = f
        per_order = np.where(self.order_source >= 0, f[np.maximum(self.order_source, 0)], 1.0)
        self._forecast_amp = np.einsum("p,gpm->gm", per_order, self.order_amp)
        if self.forecast is not None:
            trend = self.forecast.trend
            self._build_forecast()
            self.forecast.trend = trend

    def update_settings(self, s: TwinSettings):
        """Apply changed alarm / forecast settings (the live-changeable parameters)."""
        self._configure(s)

    # -- inputs ----------------------------------------------------------------------------
    def offer(self, key, t_s, value):
        """Check an input value; returns the value to use, or None when it was rejected."""
        verdict = self.inputs[key].offer(t_s, value)
        return verdict.value_used if verdict.accepted else None

    def wind_ok(self, value):
        """Whether a wind sample [m/s] lies in the wind input's accepted range (plant mode)."""
        inp = self.inputs.get("wind")
        return inp is not None and math.isfinite(value) and inp.spec.lo <= value <= inp.spec.hi

    def clock_action(self, sim_s, core_t_s, wall_s):
        """What a tick should do with the node's sim time: 'run', 'skip' (a stamp out of order) or
        'restart' (the clock restarted, e.g. a looped bag: the caller resets the model there).
        ``wall_s``: the steady wall clock [s] (the clock's staleness is measured on it)."""
        if not self.sim_time:
            return "run"
        v = self.clock.offer(wall_s, sim_s)
        if v.accepted:
            return "restart" if v.code == "restart" or sim_s < core_t_s - 1e-9 else "run"
        return "run" if v.code == "repeat" else "skip"

    def reset_signals(self):
        """Forget the signal history (envelope, alarm states, speed trend), e.g. after a clock restart."""
        self._configure(self.settings)

    def report_fault(self, t_s, message):
        self.faults.append((t_s, message))
        del self.faults[:-FAULTS_KEPT]

    # -- per tick ---------------------------------------------------------------------------
    def after_tick(self, out, forecast=True):
        """Feed one output instant; returns the moving-window peak |force| per channel (never NaN), a
        read-only array.

        The envelope and the alarm see every instant; the speed-trend forecast only those with
        ``forecast`` (the live loop: at the peaks' rate, plenty for trends over seconds).
        """
        self.t_s, self.omega = out.t_s, out.omega_rad_s
        peak = out.peak_abs_n
        if peak is self._fed_peak:                # the same read-only array: a twin at rest (TickOutput.at_rest)
            if self.envelope.repeat(out.t_s):
                self._env = None
        else:
            self.envelope.update(out.t_s, peak)
            self._fed_peak = peak if not peak.flags.writeable else None
            self._env = None
        env = self._env
        if env is None:
            env = self.envelope.value()
            if not math.isfinite(env.sum()):      # an empty window (the sum of |forces| is NaN or inf)
                env = np.nan_to_num(env, nan=0.0, posinf=0.0)
            env.flags.writeable = False
            self._env = env
        self.alarm.observe(out.t_s, env)
        if forecast and self.forecast is not None:
            self.forecast_result = self.forecast.update(out.t_s, out.omega_rad_s)
        return env

    def loop_tick(self, wall_s, sim_s, work_s, steps, late):
        self.loop.tick(wall_s, sim_s, work_s, steps, late)

    # -- diagnostics ------------------------------------------------------------------------
    def statuses(self, t_s, wall_s, ros_time_s):
        """All diagnostics now: list of (name, level, message, values).

        ``t_s``: the twin's time since its epoch [s]; ``wall_s``: the steady wall clock [s];
        ``ros_time_s``: the ROS time of the twin's state [s], reported as ``sim_time_s`` as on
        ``twin/status``."""
        out = [(f"{PREFIX}exceedance {b}", st.level, st.message, st.values)
               for b, st in zip(self.names, self.alarm.summary(list(self.names)))]
        if self.forecast is not None:
            f = self.forecast_result
            if f is None:
                out.append((PREFIX + "forecast", OK, "no speed trend yet", {}))
            else:
                out.append((PREFIX + "forecast", f.level, f.message, f.values))
        ls = self.loop.status(wall_s)
        out.append((PREFIX + "loop", ls.level, ls.message, ls.values))
        for key, inp in self.inputs.items():
            if key == "speed" and self.settings.mode == Mode.PLANT:
                continue
            st = inp.status(t_s)
            out.append((f"{PREFIX}input {self.topics[key]}", st.level, st.message, st.values))
        if self.sim_time:
            st = self.clock.status(wall_s)
            out.append((PREFIX + "sim clock", st.level, st.message, st.values))
        recent = [(t, m) for t, m in self.faults if t_s - t < FAULT_RECENT_S]
        out.append((PREFIX + "model", ERROR if recent else OK,
                     recent[-1][1] if recent else "model state finite",
                     {"faults": str(len(self.faults)), "speed_rad_s": f"{self.omega:.6g}",
                      "sim_time_s": f"{ros_time_s:.9f}"}))
        return out
