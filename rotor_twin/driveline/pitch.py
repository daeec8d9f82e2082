"""Gain-scheduled PI pitch controller on the speed error (NREL 5 MW baseline structure).

pitch_cmd = GK(beta_f) Kp0 e + I,  dI/dt = GK(beta_f) Ki0 e,  e = Omega_f - Omega_rated,

with the published model's gains Kp0 = 40 I Omega_r zeta wn / |dP/dtheta| [deg/rpm] and
Ki0 = 5 I Omega_r wn^2 / |dP/dtheta| [deg/(rpm s)] (about 13.9 and 0.99; converted to SI inside:
1 deg/rpm = 1/6 rad per rad/s), and GK the gain-correction table read at the pitch filtered by
1/(0.0125 s + 1).  The command is limited to [min, max] (0..90 deg) and to +-8 deg/s.  The
integral I (in radians of pitch) is reset to the current pitch whenever the filtered speed
crosses rated, and clamped to the pitch limits (anti-windup).  Below rated the error is negative
and the command saturates at the minimum pitch, so the loop acts only in region 3, as in the
NREL controller.  Above cut-out wind, and while the supervisor keeps the turbine stopped
(:mod:`.supervisor`), the command is the feather angle (90 deg) and I tracks the pitch, so a
restart is bumpless.

Correspondence with NREL/TP-500-38060 (Jonkman et al. 2009, sec. 7.3): there
Kp = 2 I Omega_0 zeta wn GK / (N |dP/dtheta|), Ki = I Omega_0 wn^2 GK / (N |dP/dtheta|) with
zeta = 0.6-0.7, wn = 0.6 rad/s, GK = 1 / (1 + theta / 6.302336 deg), KP(0) = 0.01882681 s and
KI(0) = 0.008068634 (generator side, N = 97; rotor side 10.96 deg/rpm and 4.70 deg/(rpm s)),
limits 0..90 deg, rate 8 deg/s.  NREL integrates the error and multiplies by the current GK;
here, as the published model's reset-to-current-pitch implies, the integrator accumulates the
scheduled term GK Ki0 e (identical at constant GK).
"""

import numpy as np

from .._jit import njit
from ..units import DEG_TO_RAD, RPM_TO_RAD_S
from .filters import lowpass_gain, lowpass_output
from .layout import (
    P_CUT_OUT_WIND,
    P_FEATHER,
    P_KI0,
    P_KP0,
    P_OMEGA_RATED,
    P_PITCH_MAX,
    P_PITCH_MIN,
    P_PITCH_RATE,
    P_PITCH_TAU,
)
from .lookup import interp_clamped

__all__ = ["pitch_gains", "gain_correction_arrays", "gain_correction", "pitch_step", "DEG_PER_RPM_TO_SI"]

DEG_PER_RPM_TO_SI = DEG_TO_RAD / RPM_TO_RAD_S
"""1 deg/rpm expressed in rad per rad/s (= 1/6)."""


def pitch_gains(spec):
    """Zero-pitch PI gains of the published model.

    Parameters
    ----------
    spec : DrivelineSpec

    Returns
    -------
    kp0_deg_per_rpm : float
        kp_factor I Omega_r zeta wn / |dP/dtheta| [deg/rpm], Omega_r in rad/s, dP/dtheta in W/deg.
    ki0_deg_per_rpm_s : float
        ki_factor I Omega_r wn^2 / |dP/dtheta| [deg/(rpm s)].
    """
    c = spec.pitch
    w_r = spec.rated_speed_rad_s
    sens = abs(c.power_sensitivity_w_deg)
    kp0 = c.kp_factor * c.design_inertia_kg_m2 * w_r * c.damping_ratio * c.natural_frequency_rad_s / sens
    ki0 = c.ki_factor * c.design_inertia_kg_m2 * w_r * c.natural_frequency_rad_s ** 2 / sens
    return kp0, ki0


def gain_correction_arrays(spec):
    """The gain-correction table as (pitch [rad], factor [-]) arrays for the kernels."""
    c = spec.pitch
    return (np.ascontiguousarray(np.asarray(c.gain_correction_pitch_deg, dtype=float) * DEG_TO_RAD),
            np.ascontiguousarray(np.asarray(c.gain_correction_factor, dtype=float)))


@njit(inline="always")
def gain_correction(pitch_f_rad, gk_pitch_rad, gk_factor):
    """Gain-scheduling factor GK [-] at filtered pitch ``pitch_f_rad`` [rad] (linear, clamped)."""
    return interp_clamped(pitch_f_rad, gk_pitch_rad, gk_factor)


@njit(inline="always")
def pitch_step(pitch_rad, pitch_f_rad, integral_rad, above_rated, omega_f_rad_s, wind_m_s, dt_s, p,
               gk_pitch_rad, gk_factor, pitch_gain=-1.0, stopped=False):
    """One step of the pitch controller (pure: state in, new state out).

    Parameters
    ----------
    pitch_rad : float
        State: pitch applied in the previous step (the current blade pitch) [rad].
    pitch_f_rad : float
        State: pitch filtered for the scheduler [rad].
    integral_rad : float
        State: integral term I [rad].
    above_rated : float
        State: 1.0 if the filtered speed was above rated at the previous step, else 0.0.
    omega_f_rad_s : float
        Filtered rotor speed [rad/s].
    wind_m_s : float
        Wind the rotor sees [m/s] (cut-out test).
    dt_s : float
        Step [s].
    p : ndarray, shape (N_PARAMS,)
        Packed parameters.
    gk_pitch_rad, gk_factor : ndarray
        Gain-correction table.
    pitch_gain : float
        Gain 1 - exp(-dt / tau) of the scheduler's pitch filter, precomputed for a fixed step
        (negative: computed here from ``dt_s``).
    stopped : bool
        The supervisor has stopped the turbine (:mod:`.supervisor`): feather as above cut-out.

    Returns
    -------
    pitch_rad : float
        Pitch to apply over this step [rad] (new state).
    pitch_f_rad : float
        New filtered pitch [rad].
    integral_rad : float
        New integral term [rad].
    above_rated : float
        1.0 if the filtered speed is above rated now, else 0.0.
    command_rad : float
        Command before the rate limit (already limited to [min, max]) [rad].
    """
    a = pitch_gain if pitch_gain >= 0.0 else lowpass_gain(dt_s, p[P_PITCH_TAU])
    pitch_f_new = pitch_f_rad + a * (pitch_rad - pitch_f_rad)
    err = omega_f_rad_s - p[P_OMEGA_RATED]
    above = 1.0 if err > 0.0 else 0.0
    lo = p[P_PITCH_MIN]
    hi = p[P_PITCH_MAX]
    shutdown = stopped or wind_m_s > p[P_CUT_OUT_WIND]
    if shutdown:
        cmd = p[P_FEATHER]
        integral = integral_rad
    else:
        integral = pitch_rad if above != above_rated else integral_rad
        gk = gain_correction(lowpass_output(pitch_f_rad, pitch_rad, p[P_PITCH_TAU]), gk_pitch_rad, gk_factor)
        cmd = gk * p[P_KP0] * err + integral
        integral = integral + gk * p[P_KI0] * err * dt_s
        integral = min(max(integral, lo), hi)
    cmd = min(max(cmd, lo), hi)
    max_change = p[P_PITCH_RATE] * dt_s
    change = min(max(cmd - pitch_rad, -max_change), max_change)
    pitch_new = pitch_rad + change
    if shutdown:
        integral = pitch_new
    return pitch_new, pitch_f_new, integral, above, cmd
