"""Disc brake with static and kinetic friction, applied above cut-out wind.

Capacity: T = mu n_pads F r_mean (static mu_s at standstill, kinetic mu_k while sliding), the
same law as Simscape's Disc Brake block with the pressure times pad area given as a clamp force.

The friction torque is computed implicitly: it is the torque that would bring the speed to
exactly zero at the end of the step, T_hold = T_drive + J Omega / dt, limited to the capacity.  If
the capacity suffices the rotor stops (and stays at Omega = 0 while |T_drive| <= static capacity);
otherwise the brake slips with the kinetic torque, in the direction of T_hold.  Omega = 0 is thus
a true sticking state: no chattering at any step size.  (The NREL 5 MW baseline has a
high-speed-shaft brake used for shutdown; this is the published 10 MW model's rotor disc brake.)
"""
from .._jit import njit

__all__ = ["brake_torque", "brake_capacity"]


def brake_capacity(spec):
    """(static, kinetic) torque capacity [N m] of a :class:`~rotor_twin.config.driveline.BrakeSpec`."""
    return spec.static_torque_n_m, spec.kinetic_torque_n_m


@njit(inline="always")
def brake_torque(omega_rad_s, drive_torque_n_m, inertia_kg_m2, dt_s, engaged, static_torque_n_m,
                 kinetic_torque_n_m):
    """Brake torque for one explicit step of J dOmega/dt = T_drive - T_brake.

    Parameters
    ----------
    omega_rad_s : float
        Speed at the start of the step [rad/s].
    drive_torque_n_m : float
        All other torques, T_aero - T_gen - T_loss [N m].
    inertia_kg_m2 : float
        J [kg m^2].
    dt_s : float
        Step [s].
    engaged : bool
        Brake applied.
    static_torque_n_m, kinetic_torque_n_m : float
        Capacities [N m].

    Returns
    -------
    torque_n_m : float
        T_brake [N m] (positive opposes positive rotation).
    held : bool
        True if the rotor ends the step at exactly Omega = 0 (set it so).
    """
    if not engaged:
        return 0.0, False
    hold = drive_torque_n_m + inertia_kg_m2 * omega_rad_s / dt_s
    cap = static_torque_n_m if omega_rad_s == 0.0 else kinetic_torque_n_m
    if abs(hold) <= cap:
        return hold, True
    return (kinetic_torque_n_m if hold > 0.0 else -kinetic_torque_n_m), False
