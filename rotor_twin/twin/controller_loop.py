"""controller_node's loop without ROS: the built-in controllers stepped by the time between speed samples.

:class:`ControllerLoop` holds the latest accepted wind and the time of the last speed sample; each
accepted speed sample at ``t_ns`` advances :class:`~rotor_twin.driveline.controller.BuiltinController`
by the time since the previous one (split into steps of at most ``max_step_s``) and returns the
commands to publish.  Time is passed in as integer ROS nanoseconds (wall or /clock), never read.
:class:`ControllerSettings` is controller_node's parameter table, written once.
"""
import math
from dataclasses import dataclass

from ..config.params import param, param_table
from ..config.scenario import WIND_FILTER_TIME_CONSTANT_S
from ..monitor.inputs import ABSURD_SPEED_RAD_S, MAX_WIND_SPEED_M_S

__all__ = ["ControllerSettings", "PARAMS", "ControllerLoop"]


@dataclass(frozen=True)
class ControllerSettings:
    """controller_node's parameters (each field: default, description with unit, range)."""

    model_file: str = param("", "model file with the driveline section (empty: the packaged 10 MW model)")
    wind_filter_time_constant_s: float = param(WIND_FILTER_TIME_CONSTANT_S, "rotor-effective wind filter the "
                                               "controllers see [s]", 0.0, 600.0)
    max_step_s: float = param(0.1, "longest controller step; longer gaps are split [s]", 1e-4, 10.0)


PARAMS = param_table(ControllerSettings)
"""controller_node's parameter table, generated from :class:`ControllerSettings`."""


class ControllerLoop:
    """Commands from speed samples and the latest wind.

    Parameters
    ----------
    controller : BuiltinController
        Stepped in place.
    max_step_s : float
        Longest controller step [s]; a longer gap between speed samples is split.
    """

    def __init__(self, controller, max_step_s):
        self.ctrl, self.max_step_s = controller, float(max_step_s)
        self.wind_m_s = 0.0
        self.t_last_ns = None
        self.steps = 0
        """Speed samples that advanced the controllers."""
        self.rejected = 0
        """Samples refused (not finite, out of range, or not later than the previous one)."""

    def offer_wind(self, wind_m_s):
        """Take a wind sample [m/s] if finite and in [0, MAX_WIND_SPEED_M_S]; else hold the last. Returns accepted."""
        if math.isfinite(wind_m_s) and 0.0 <= wind_m_s <= MAX_WIND_SPEED_M_S:
            self.wind_m_s = float(wind_m_s)
            return True
        self.rejected += 1
        return False

    def on_speed(self, t_ns, omega_rad_s):
        """A speed sample [rad/s] at ROS time ``t_ns`` [ns]: returns (torque [N m], pitch [rad]) to publish, or None.

        The first sample settles the controllers at that speed and the wind (and returns their
        initial commands); a sample that is not finite, absurd (|omega| >= ABSURD_SPEED_RAD_S) or
        not later than the previous one is refused.
        """
        if not (math.isfinite(omega_rad_s) and abs(omega_rad_s) < ABSURD_SPEED_RAD_S):
            self.rejected += 1
            return None
        t_ns = int(t_ns)
        if self.t_last_ns is None:
            self.t_last_ns = t_ns
            self.ctrl.reset(omega_rad_s, self.wind_m_s)
            return float(self.ctrl.torque), float(self.ctrl.pitch)
        dt = (t_ns - self.t_last_ns) * 1e-9
        if dt <= 0.0:
            self.rejected += 1
            return None
        self.t_last_ns = t_ns
        while dt > 1e-12:                     # steps of max_step_s, then the remainder
            h = min(dt, self.max_step_s)
            torque, pitch = self.ctrl.step(omega_rad_s, self.wind_m_s, h)
            dt -= h
        self.steps += 1
        return torque, pitch
