"""Build the packed parameter vector and lookup tables of the driveline kernels once, from a spec."""
from dataclasses import dataclass, field, replace

import numpy as np

from ..units import DEG_TO_RAD, RPM_TO_RAD_S
from .aero import cp_table_arrays
from .generator import generator_lookup_table, generator_torque_target
from .layout import (
    MODE_STOPPED,
    N_PARAMS,
    N_STATE,
    P_BRAKE_KINETIC,
    P_BRAKE_STATIC,
    P_CONST_POWER_PITCH,
    P_CUT_IN_SPEED,
    P_CUT_OUT_WIND,
    P_EFFICIENCY,
    P_FEATHER,
    P_INERTIA,
    P_KI0,
    P_KP0,
    P_LOSS_DAMPING,
    P_MECH_POWER,
    P_OMEGA_RATED,
    P_PITCH_MAX,
    P_PITCH_MIN,
    P_PITCH_RATE,
    P_PITCH_TAU,
    P_RADIUS,
    P_REGION2_END,
    P_REGION2_START,
    P_RESTART_DELAY,
    P_RESTART_WIND,
    P_RHO,
    P_SPEED_TAU,
    P_STOP_TIME,
    P_TORQUE_RATE,
    P_TSR_FLOOR,
    P_WIND_TAU,
    T_GEN_SPEED,
    T_GEN_TORQUE,
    X_ABOVE_RATED,
    X_BELOW_S,
    X_GEN_TORQUE,
    X_MODE,
    X_OMEGA,
    X_OMEGA_F,
    X_PITCH,
    X_PITCH_F,
    X_PITCH_INT,
    X_TIME,
    X_WIND_F,
)
from .pitch import DEG_PER_RPM_TO_SI, gain_correction_arrays, pitch_gains

__all__ = ["DrivelineParams"]


@dataclass(frozen=True, eq=False)
class DrivelineParams:
    """Kernel inputs built from a :class:`~rotor_twin.config.driveline.DrivelineSpec`.

    Attributes
    ----------
    p : ndarray, shape (N_PARAMS,)
        Packed SI parameters (slots in :mod:`rotor_twin.driveline.layout`).
    tables : tuple of 7 ndarray
        (Cp pitch [rad], Cp tsr [-], Cp row-major, generator speed [rad/s], generator torque [N m],
        gain-correction pitch [rad], gain-correction factor [-]).
    spec : DrivelineSpec
        The specification they came from.
    kp0_deg_per_rpm, ki0_deg_per_rpm_s : float
        The zero-pitch PI gains in the controller's own units (for reports).
    """

    p: np.ndarray
    tables: tuple
    spec: object = field(repr=False)
    kp0_deg_per_rpm: float = 0.0
    ki0_deg_per_rpm_s: float = 0.0

    @classmethod
    def from_spec(cls, spec, wind_filter_time_constant_s=0.0):
        """Pack ``spec``; ``wind_filter_time_constant_s`` [s] is the wind input's filter (0: none)."""
        if spec is None:
            raise ValueError("the model file has no driveline: section")
        r, g, c, b = spec.rating, spec.generator, spec.pitch, spec.brake
        kp0, ki0 = pitch_gains(spec)
        p = np.zeros(N_PARAMS)
        p[P_RHO] = spec.aero.air_density_kg_m3
        p[P_RADIUS] = spec.aero.radius_m
        p[P_INERTIA] = spec.inertia_kg_m2
        p[P_TSR_FLOOR] = spec.aero.tsr_floor
        p[P_OMEGA_RATED] = spec.rated_speed_rad_s
        p[P_MECH_POWER] = r.mechanical_power_w
        p[P_EFFICIENCY] = r.efficiency
        p[P_LOSS_DAMPING] = spec.loss_damping_n_m_s
        p[P_CUT_IN_SPEED] = r.cut_in_speed_rpm * RPM_TO_RAD_S
        p[P_CUT_OUT_WIND] = r.cut_out_wind_m_s
        p[P_RESTART_WIND] = r.restart_wind
        p[P_RESTART_DELAY] = r.restart_delay_s
        p[P_STOP_TIME] = np.inf
        p[P_SPEED_TAU] = g.speed_filter_time_constant_s
        p[P_CONST_POWER_PITCH] = g.constant_power_min_pitch_deg * DEG_TO_RAD
        p[P_TORQUE_RATE] = g.torque_rate_limit_n_m_s
        p[P_REGION2_START] = g.region2_start_rpm * RPM_TO_RAD_S
        p[P_REGION2_END] = g.region2_end_rpm * RPM_TO_RAD_S
        p[P_KP0] = kp0 * DEG_PER_RPM_TO_SI
        p[P_KI0] = ki0 * DEG_PER_RPM_TO_SI
        p[P_PITCH_MIN] = c.min_deg * DEG_TO_RAD
        p[P_PITCH_MAX] = c.max_deg * DEG_TO_RAD
        p[P_PITCH_RATE] = c.rate_limit_deg_s * DEG_TO_RAD
        p[P_FEATHER] = c.feather_deg * DEG_TO_RAD
        p[P_PITCH_TAU] = c.pitch_filter_time_constant_s
        p[P_BRAKE_STATIC] = b.static_torque_n_m
        p[P_BRAKE_KINETIC] = b.kinetic_torque_n_m
        p[P_WIND_TAU] = wind_filter_time_constant_s
        tables = (*cp_table_arrays(spec.aero), *generator_lookup_table(spec), *gain_correction_arrays(spec))
        return cls(p=p, tables=tuple(tables), spec=spec, kp0_deg_per_rpm=kp0, ki0_deg_per_rpm_s=ki0)

    def with_wind_filter(self, wind_filter_time_constant_s):
        """A copy whose wind filter time constant is ``wind_filter_time_constant_s`` [s]."""
        p = self.p.copy()
        p[P_WIND_TAU] = float(wind_filter_time_constant_s)
        return replace(self, p=p)

    def with_stop_time(self, stop_time_s):
        """A copy whose supervisor stops the turbine at ``stop_time_s`` [s] and keeps it stopped (inf: never)."""
        p = self.p.copy()
        p[P_STOP_TIME] = float(stop_time_s)
        return replace(self, p=p)

    def parked_state(self, wind_m_s=0.0, t_s=0.0):
        """Stopped at standstill, feathered, brake on, ready to start (the wait already served).

        The first step starts the turbine if the filtered wind is at or below the restart wind
        (a start-up, IEC 61400-1 DLC 3.1); above it the turbine stays parked until the wind has
        stayed at or below it for the restart delay.
        """
        x = self.initial_state(0.0, wind_m_s, self.p[P_FEATHER], 0.0 if t_s is None else t_s)
        x[X_GEN_TORQUE] = 0.0
        x[X_MODE] = MODE_STOPPED
        x[X_BELOW_S] = self.p[P_RESTART_DELAY]
        return x

    def initial_state(self, omega_rad_s=0.0, wind_m_s=0.0, pitch_rad=0.0, t_s=0.0):
        """A steady initial state: filters settled on the given speed, wind and pitch.

        Parameters
        ----------
        omega_rad_s : float
            Initial rotor speed [rad/s].
        wind_m_s : float
            Initial wind (the wind filter starts settled on it) [m/s].
        pitch_rad : float
            Initial pitch (and PI integral) [rad].
        t_s : float
            Initial time [s].

        Returns
        -------
        ndarray, shape (N_STATE,)
            The generator torque starts at its lookup target for that state (0 at rest); the
            supervisor starts operating (a first step above cut-out wind stops it).
        """
        x = np.zeros(N_STATE)
        x[X_TIME] = t_s
        x[X_OMEGA] = omega_rad_s
        x[X_WIND_F] = wind_m_s
        x[X_OMEGA_F] = omega_rad_s
        target, _, _ = generator_torque_target(float(omega_rad_s), float(pitch_rad), float(wind_m_s), self.p,
                                               self.tables[T_GEN_SPEED], self.tables[T_GEN_TORQUE])
        x[X_GEN_TORQUE] = target
        x[X_PITCH] = pitch_rad
        x[X_PITCH_F] = pitch_rad
        x[X_PITCH_INT] = pitch_rad
        x[X_ABOVE_RATED] = 1.0 if omega_rad_s > self.p[P_OMEGA_RATED] else 0.0
        return x
