"""The supervisor: cut-out above V_out, cut back in with hysteresis, and a commanded normal stop.

IEC 61400-1 defines the *cut-out wind speed* V_out as the "highest wind speed at hub height at
which the wind turbine is designed to produce power" and the *cut-in wind speed* V_in as the
"lowest wind speed at hub height at which the wind turbine starts to produce power"; the standard
leaves when a turbine that has cut out starts again to its control system.  Real controllers cut
back in below a lower wind (the *cut-back-in* or restart wind) once the wind has stayed there for
a while, so that a gusty wind about V_out does not stop and start the turbine every few seconds.

The state machine, on the filtered wind V_f,k the controllers see (the rotor-effective 5 s filter)
and the step time t_k:

- OPERATING -> STOPPED at the first step with V_f,k > ``cut_out_wind_m_s`` or t_k >= the commanded
  stop time (that step is already stopped);
- STOPPED -> OPERATING at the first step k with V_f,k <= ``restart_wind_m_s`` that follows
  ``restart_delay_s`` of steps all at or below it (the wait ``below`` counts them; a step above
  resets it to 0), and never after a commanded stop.  So the wind must stay at or below the
  restart wind for ``restart_delay_s``, and the turbine restarts at t_k0 + restart_delay_s exactly
  (k0 the first step of the calm, on the step grid).

While STOPPED the generator torque is zero, the pitch goes to feather at its rate limit and the
disc brake is engaged (the shutdown sequence of :mod:`.generator`, :mod:`.pitch` and :mod:`.brake`);
on the restart the brake is released, the pitch controller takes over from the feathered pitch
(bumpless: its integral tracked the pitch) and the generator torque rises from zero at its rate
limit.  With ``restart_wind_m_s`` = ``cut_out_wind_m_s`` and no delay this is the published model's
stateless cut-out (stopped exactly at the steps with V_f > V_out).
"""
from .._jit import njit
from .layout import MODE_OPERATING, MODE_STOPPED, P_CUT_OUT_WIND, P_RESTART_DELAY, P_RESTART_WIND, P_STOP_TIME

__all__ = ["supervisor_step", "MODE_OPERATING", "MODE_STOPPED"]


@njit(inline="always")
def supervisor_step(mode, below_s, wind_f_m_s, t_s, dt_s, p):
    """One step of the supervisor (pure: state in, new state out).

    Parameters
    ----------
    mode : float
        State: MODE_OPERATING or MODE_STOPPED at the previous step.
    below_s : float
        State: while stopped, how long the filtered wind has stayed at or below the restart wind [s].
    wind_f_m_s : float
        Filtered wind at t_k [m/s].
    t_s : float
        Step time t_k [s] (for the commanded stop).
    dt_s : float
        Step [s].
    p : ndarray, shape (N_PARAMS,)
        Packed parameters (P_CUT_OUT_WIND, P_RESTART_WIND, P_RESTART_DELAY, P_STOP_TIME).

    Returns
    -------
    stopped : bool
        The turbine is stopped over this step.
    mode : float
        New state (the mode of this step).
    below_s : float
        New wait [s].
    restarted : bool
        This step is the first operating step after a stop.
    """
    if mode == MODE_OPERATING:
        if wind_f_m_s > p[P_CUT_OUT_WIND] or t_s >= p[P_STOP_TIME]:
            return True, MODE_STOPPED, 0.0, False
        return False, MODE_OPERATING, 0.0, False
    if t_s >= p[P_STOP_TIME] or wind_f_m_s > p[P_RESTART_WIND]:
        return True, MODE_STOPPED, 0.0, False
    if below_s >= p[P_RESTART_DELAY] - 0.5 * dt_s:      # half a step: the sum of k steps is not k dt exactly
        return False, MODE_OPERATING, 0.0, True
    return True, MODE_STOPPED, below_s + dt_s, False
