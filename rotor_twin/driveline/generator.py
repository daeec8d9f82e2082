"""Generator torque controller: speed lookup, constant-power mode, rate limit, cut-out.

Correspondence with the NREL 5 MW baseline (Jonkman et al. 2009, NREL/TP-500-38060, sec. 7.2),
whose constants the published 10 MW model scales:

=====================  ==================================  ===================================
item                   NREL 5 MW (generator side, N = 97)  this model (rotor side, direct drive)
=====================  ==================================  ===================================
speed filter           1st order, corner 0.25 Hz           1/(0.005 s + 1)
region 1 / cut-in      0 below 670 rpm                     0 up to 4.91 rpm
region 1.5             linear 670 -> 871 rpm               linear 4.91 -> 6.38 rpm
region 2               K = 0.0255764 N m/rpm^2             K = pi rho R^5 Cp_opt / (2 lambda^3)
region 2.5             line to rated, 10 % slip            linear 8 rpm -> rated (8.566 rpm)
region 3               P / Omega, 5.296610 MW mechanical   P_mech / Omega, 10 MW / 0.944
region-3 switch        pitch >= 1 deg or speed >= rated    pitch > 1 deg and speed > cut-in
rate limit             15 kN m/s (0.35 T_rated/s)          ``torque_rate_limit_n_m_s``
=====================  ==================================  ===================================

The lookup is the published model's: breakpoints (0, cut-in) with 0 N m, ``region2_points``
points of K Omega^2, ``region3_points`` points of P_mech / Omega from rated to 1.1 rated, linear
in between and held beyond the last point.  Above cut-out wind, and while the supervisor keeps
the turbine stopped (:mod:`.supervisor`), the generator is disconnected: the torque drops to zero
at once (the rate limiter is bypassed and restarts from zero).
"""
import numpy as np

from .._jit import njit
from ..units import RPM_TO_RAD_S
from .layout import (
    P_CONST_POWER_PITCH,
    P_CUT_IN_SPEED,
    P_CUT_OUT_WIND,
    P_MECH_POWER,
    P_OMEGA_RATED,
    P_REGION2_END,
    P_REGION2_START,
    P_TORQUE_RATE,
)
from .lookup import interp_clamped

__all__ = ["REGION_1", "REGION_1_5", "REGION_2", "REGION_2_5", "REGION_3", "REGION_CUT_OUT",
           "generator_lookup_table", "generator_region", "generator_torque_target", "generator_step"]

REGION_1 = 1.0        # at or below cut-in speed: no torque
REGION_1_5 = 1.5      # cut-in to region-2 start: linear
REGION_2 = 2.0        # K Omega^2 (optimal tip-speed ratio)
REGION_2_5 = 2.5      # region-2 end to rated: linear
REGION_3 = 3.0        # at or above rated speed, or constant-power mode
REGION_CUT_OUT = 4.0  # wind above cut-out: generator off


def generator_lookup_table(spec):
    """Breakpoints of the torque-versus-filtered-speed lookup.

    Parameters
    ----------
    spec : DrivelineSpec

    Returns
    -------
    speed_rad_s : ndarray, shape (2 + n2 + n3,)
        [0, cut-in, n2 points over region 2, n3 points from rated to 1.1 rated] [rad/s].
    torque_n_m : ndarray, same shape
        [0, 0, K Omega^2, P_mech / Omega] [N m].
    """
    g, r = spec.generator, spec.rating
    w2 = np.linspace(g.region2_start_rpm, g.region2_end_rpm, g.region2_points) * RPM_TO_RAD_S
    w_r = spec.rated_speed_rad_s
    w3 = np.linspace(w_r, g.region3_end_ratio * w_r, g.region3_points)
    speed = np.concatenate(([0.0, r.cut_in_speed_rpm * RPM_TO_RAD_S], w2, w3))
    torque = np.concatenate(([0.0, 0.0], spec.optimal_mode_gain * w2 ** 2, r.mechanical_power_w / w3))
    return np.ascontiguousarray(speed), np.ascontiguousarray(torque)


@njit(inline="always")
def generator_region(omega_f_rad_s, p):
    """Region code (1, 1.5, 2, 2.5, 3) of the lookup at filtered speed ``omega_f_rad_s`` [rad/s]."""
    if omega_f_rad_s <= p[P_CUT_IN_SPEED]:
        return REGION_1
    if omega_f_rad_s < p[P_REGION2_START]:
        return REGION_1_5
    if omega_f_rad_s <= p[P_REGION2_END]:
        return REGION_2
    if omega_f_rad_s < p[P_OMEGA_RATED]:
        return REGION_2_5
    return REGION_3


@njit(inline="always")
def generator_torque_target(omega_f_rad_s, pitch_rad, wind_m_s, p, gen_speed, gen_torque, stopped=False):
    """Torque the controller asks for before the rate limit.

    Parameters
    ----------
    omega_f_rad_s : float
        Filtered rotor speed [rad/s].
    pitch_rad : float
        Current blade pitch [rad] (the pitch applied in the previous step).
    wind_m_s : float
        Wind speed the rotor sees [m/s] (for the cut-out test).
    p : ndarray, shape (N_PARAMS,)
        Packed parameters (see :mod:`rotor_twin.driveline.layout`).
    gen_speed, gen_torque : ndarray
        The lookup (see :func:`generator_lookup_table`).
    stopped : bool
        The supervisor has stopped the turbine (:mod:`.supervisor`): generator off as above cut-out.

    Returns
    -------
    target_n_m : float
        Requested torque [N m].
    region : float
        Region code (REGION_*).
    constant_power : bool
        True in constant-power mode (pitch > P_CONST_POWER_PITCH and speed > cut-in).
    """
    if stopped or wind_m_s > p[P_CUT_OUT_WIND]:
        return 0.0, REGION_CUT_OUT, False
    if pitch_rad > p[P_CONST_POWER_PITCH] and omega_f_rad_s > p[P_CUT_IN_SPEED]:
        return p[P_MECH_POWER] / omega_f_rad_s, REGION_3, True
    return interp_clamped(omega_f_rad_s, gen_speed, gen_torque), generator_region(omega_f_rad_s, p), False


@njit(inline="always")
def generator_step(torque_prev_n_m, omega_f_rad_s, pitch_rad, wind_m_s, dt_s, p, gen_speed, gen_torque,
                   stopped=False):
    """One step of the generator torque controller (pure: state in, new state out).

    Parameters
    ----------
    torque_prev_n_m : float
        Controller state: the torque applied in the previous step [N m].
    omega_f_rad_s, pitch_rad, wind_m_s, p, gen_speed, gen_torque, stopped
        As for :func:`generator_torque_target`.
    dt_s : float
        Step [s].

    Returns
    -------
    torque_n_m : float
        Torque to apply over this step [N m] (also the new state): the target moved towards by at
        most P_TORQUE_RATE dt; exactly 0 above cut-out.
    region : float
        Region code.
    constant_power : bool
        Constant-power mode flag.
    """
    target, region, const_power = generator_torque_target(omega_f_rad_s, pitch_rad, wind_m_s, p, gen_speed,
                                                          gen_torque, stopped)
    if region == REGION_CUT_OUT:
        return 0.0, region, const_power
    max_change = p[P_TORQUE_RATE] * dt_s
    change = target - torque_prev_n_m
    if change > max_change:
        change = max_change
    elif change < -max_change:
        change = -max_change
    return torque_prev_n_m + change, region, const_power
