"""Rotor aerodynamics: power coefficient Cp(lambda, beta) and the aerodynamic torque.

P_aero = 0.5 rho pi R^2 V^3 Cp(lambda, beta) with lambda = Omega R / V, so the torque is
T_aero = P_aero / Omega = 0.5 rho pi R^3 V^2 Cp(lambda, beta) / lambda.  The torque form needs no
division by Omega; lambda is floored at ``tsr_floor`` (Cp/lambda held at its floor value below
it) so the standstill torque is finite, and there is no torque without wind (V <= 1e-6 m/s).

Blade pitch acts quasi-statically: the Cp lookup uses the pitch of the current step, as the
published model does ("responding instantaneously to the pitch controller command").  This is the
same Cp(lambda, beta) surface idea as the NREL 5 MW baseline (Jonkman et al. 2009,
NREL/TP-500-38060), here from the published 10 MW model's table.
"""
import math

import numpy as np

from .._jit import njit
from ..units import DEG_TO_RAD
from .lookup import bilinear_clamped

__all__ = ["cp_lookup", "aero_torque", "cp_table_arrays", "WIND_EPS_M_S"]

WIND_EPS_M_S = 1e-6
"""Wind speed [m/s] at or below which the aerodynamic torque is zero."""


@njit(inline="always")
def cp_lookup(tsr, pitch_rad, cp_pitch_rad, cp_tsr, cp_flat):
    """Power coefficient at tip-speed ratio ``tsr`` [-] and pitch ``pitch_rad`` [rad].

    Bilinear in (pitch, tsr) and clamped at the table edges.

    Parameters
    ----------
    tsr : float
        Tip-speed ratio lambda = Omega R / V [-].
    pitch_rad : float
        Collective blade pitch [rad].
    cp_pitch_rad : ndarray, shape (np,)
        Pitch breakpoints [rad] (table rows).
    cp_tsr : ndarray, shape (nt,)
        Tip-speed-ratio breakpoints [-] (table columns).
    cp_flat : ndarray, shape (np * nt,)
        Row-major Cp table [-].
    """
    return bilinear_clamped(pitch_rad, tsr, cp_pitch_rad, cp_tsr, cp_flat)


@njit(inline="always")
def aero_torque(omega_rad_s, wind_m_s, pitch_rad, rho_kg_m3, radius_m, tsr_floor, cp_pitch_rad, cp_tsr, cp_flat):
    """Aerodynamic torque on the rotor.

    Parameters
    ----------
    omega_rad_s : float
        Rotor speed Omega [rad/s].
    wind_m_s : float
        Wind speed the rotor sees V [m/s].
    pitch_rad : float
        Collective blade pitch [rad].
    rho_kg_m3, radius_m : float
        Air density [kg/m^3] and rotor radius R [m].
    tsr_floor : float
        Smallest lambda used in Cp/lambda [-].
    cp_pitch_rad, cp_tsr, cp_flat : ndarray
        The Cp table (see :func:`cp_lookup`).

    Returns
    -------
    torque_n_m : float
        T_aero = 0.5 rho pi R^3 V^2 Cp(lambda_e) / lambda_e, lambda_e = max(lambda, tsr_floor) [N m].
    tsr : float
        lambda = Omega R / V [-] (0 without wind).
    cp : float
        Cp(lambda_e, pitch) [-] (0 without wind).
    """
    if wind_m_s <= WIND_EPS_M_S:
        return 0.0, 0.0, 0.0
    tsr = omega_rad_s * radius_m / wind_m_s
    lam = tsr if tsr > tsr_floor else tsr_floor
    cp = cp_lookup(lam, pitch_rad, cp_pitch_rad, cp_tsr, cp_flat)
    torque = 0.5 * rho_kg_m3 * math.pi * radius_m ** 3 * wind_m_s * wind_m_s * cp / lam
    return torque, tsr, cp


def cp_table_arrays(aero):
    """Pack an :class:`~rotor_twin.config.driveline.AeroSpec` table for the kernels.

    Returns
    -------
    pitch_rad : ndarray, shape (np,)
        Row breakpoints [rad].
    tsr : ndarray, shape (nt,)
        Column breakpoints [-].
    cp_flat : ndarray, shape (np * nt,)
        Row-major Cp [-].
    """
    pitch = np.ascontiguousarray(np.asarray(aero.cp_pitch_deg, dtype=float) * DEG_TO_RAD)
    tsr = np.ascontiguousarray(np.asarray(aero.cp_tsr, dtype=float))
    cp = np.ascontiguousarray(np.asarray(aero.cp, dtype=float).reshape(-1))
    return pitch, tsr, cp
