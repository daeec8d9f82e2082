"""Condition monitoring behind the twin node's /diagnostics, free of ROS.

Each component takes the time as an argument (seconds, float, sim or wall as documented) and
returns results with ``level`` (OK, WARN, ERROR, STALE as in diagnostic_msgs/DiagnosticStatus),
``message`` (one line) and ``values`` (dict of str to str), which the ROS adapter copies into
DiagnosticStatus messages.

- :mod:`.levels`: the levels, :class:`Status` and number formatting;
- :mod:`.envelope`: moving-window peak of |force| per channel;
- :mod:`.exceedance`: warn/error alarm per bearing axis, with hysteresis and on/off delays;
- :mod:`.predictive`: speed trend and the look-ahead exceedance forecast;
- :mod:`.inputs`: range checks, hold-last-good and staleness of the inputs and the sim clock, and
  the input limits, named once (``MAX_WIND_SPEED_M_S``, ``MAX_TORQUE_COMMAND_N_M``, ...);
- :mod:`.loop`: rate, late ticks, work time and sim-time lag of the twin loop.
"""
from .envelope import PeakEnvelope
from .exceedance import ChannelAlarm, ExceedanceAlarm, ExceedanceSettings
from .inputs import (
    ABSURD_SPEED_RAD_S,
    CLOCK_MAX_JUMP_S,
    CLOCK_TIMEOUT_S,
    CLOCK_TIMEOUT_TICKS,
    MAX_PITCH_COMMAND_RAD,
    MAX_TORQUE_COMMAND_N_M,
    MAX_WIND_SPEED_M_S,
    MIN_PITCH_COMMAND_RAD,
    MIN_WIND_TIMEOUT_S,
    RECENT_S,
    ClockInput,
    ScalarInput,
    ScalarInputSpec,
    SpeedInput,
    Verdict,
    pitch_command_input,
    sim_clock_input,
    torque_command_input,
    wind_input,
)
from .levels import ERROR, OK, STALE, WARN, Status, level_name, worst
from .loop import LOOP_WINDOW_S, LoopHealth, LoopHealthSpec
from .predictive import ExceedanceForecast, Forecast, SpeedTrend

__all__ = ["OK", "WARN", "ERROR", "STALE", "Status", "level_name", "worst", "PeakEnvelope", "ExceedanceSettings",
           "ChannelAlarm", "ExceedanceAlarm", "SpeedTrend", "Forecast", "ExceedanceForecast", "Verdict",
           "ScalarInputSpec", "ScalarInput", "SpeedInput", "ClockInput", "wind_input", "torque_command_input",
           "pitch_command_input", "sim_clock_input", "LoopHealth", "LoopHealthSpec", "LOOP_WINDOW_S",
           "MAX_WIND_SPEED_M_S", "MIN_WIND_TIMEOUT_S", "MAX_TORQUE_COMMAND_N_M", "MIN_PITCH_COMMAND_RAD",
           "MAX_PITCH_COMMAND_RAD",
           "ABSURD_SPEED_RAD_S", "RECENT_S", "CLOCK_MAX_JUMP_S", "CLOCK_TIMEOUT_S", "CLOCK_TIMEOUT_TICKS"]
