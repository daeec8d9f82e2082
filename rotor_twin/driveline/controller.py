"""The built-in generator-torque and pitch controllers as a stand-alone controller.

This is the same logic the plant runs internally (:func:`~rotor_twin.driveline.plant.plant_step`,
steps 1 and 4, with the supervisor's cut-out and restart), packaged for a controller under test
that lives outside the plant: it measures the
shaft speed and the wind and returns the commands.  ``controller_node`` wraps it for
controller-in-the-loop runs against ``twin_node`` in plant mode.
"""
import numpy as np

from ..config.scenario import WIND_FILTER_TIME_CONSTANT_S
from .filters import lowpass_output, lowpass_step
from .generator import generator_step
from .layout import (
    MODE_OPERATING,
    P_OMEGA_RATED,
    P_SPEED_TAU,
    P_WIND_TAU,
    T_GEN_SPEED,
    T_GEN_TORQUE,
    T_GK_FACTOR,
    T_GK_PITCH,
)
from .params import DrivelineParams
from .pitch import pitch_step
from .supervisor import supervisor_step

__all__ = ["BuiltinController"]


class BuiltinController:
    """Generator torque and pitch commands from measured speed [rad/s] and raw wind [m/s].

    Parameters
    ----------
    spec : DrivelineSpec or ModelSpec
    wind_filter_time_constant_s : float
        The rotor-effective wind filter the controllers see (the plant's, 5 s in the paper).
    """

    def __init__(self, spec, wind_filter_time_constant_s=WIND_FILTER_TIME_CONSTANT_S):
        spec = getattr(spec, "driveline", spec)
        self.params = DrivelineParams.from_spec(spec, wind_filter_time_constant_s)
        self.reset()

    def reset(self, omega_rad_s=0.0, wind_m_s=0.0, pitch_rad=0.0):
        """Settled filters at the given speed and wind, torque 0, pitch as given."""
        self.wind_f = float(wind_m_s)
        self.omega_f = float(omega_rad_s)
        self.torque = 0.0
        self.pitch = float(pitch_rad)
        self.pitch_f = float(pitch_rad)
        self.integral = float(pitch_rad)
        self.above = 1.0 if omega_rad_s > self.params.p[P_OMEGA_RATED] else 0.0
        self.region = 1.0
        self.mode = MODE_OPERATING
        self.below_s = 0.0
        self.time_s = 0.0

    def step(self, omega_rad_s, wind_m_s, dt_s):
        """Commands for the next ``dt_s`` [s]: (generator torque [N m], pitch [rad])."""
        p, t = self.params.p, self.params.tables
        wind_f = lowpass_output(self.wind_f, wind_m_s, p[P_WIND_TAU])
        omega_f = lowpass_output(self.omega_f, omega_rad_s, p[P_SPEED_TAU])
        stopped, self.mode, self.below_s, _ = supervisor_step(self.mode, self.below_s, wind_f, self.time_s, dt_s, p)
        torque, region, _ = generator_step(self.torque, omega_f, self.pitch, wind_f, dt_s, p, t[T_GEN_SPEED],
                                           t[T_GEN_TORQUE], stopped)
        pitch, pitch_f, integral, above, _ = pitch_step(self.pitch, self.pitch_f, self.integral, self.above, omega_f,
                                                        wind_f, dt_s, p, t[T_GK_PITCH], t[T_GK_FACTOR], -1.0, stopped)
        self.time_s += dt_s
        self.wind_f = lowpass_step(wind_f, wind_m_s, dt_s, p[P_WIND_TAU])
        self.omega_f = lowpass_step(omega_f, omega_rad_s, dt_s, p[P_SPEED_TAU])
        self.torque, self.pitch, self.pitch_f, self.integral, self.above = torque, pitch, pitch_f, integral, above
        self.region = region
        return float(torque), float(pitch)

    @property
    def state(self):
        return np.array([self.wind_f, self.omega_f, self.torque, self.pitch, self.pitch_f, self.integral, self.above])
