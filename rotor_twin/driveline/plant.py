"""The combined driveline step and a whole-run kernel (numba).

J dOmega/dt = T_aero(Omega, V_f, beta) - T_gen - c Omega - T_brake, one rigid inertia (the
shaft's bending does not feed back).  Step k maps the state x_k at t_k to x_{k+1}:

1. the supervisor (:mod:`.supervisor`) decides from V_f,k and t_k whether the turbine operates or
   is stopped (cut out, waiting to cut back in, or stopped on command); the controllers read the
   filtered speed Omega_f,k, the filtered wind V_f,k and the pitch of the previous step; the
   generator torque and the pitch for [t_k, t_k+1) follow (or the external commands replace them);
2. T_aero uses Omega_k, V_f,k and the new pitch (quasi-static pitch); T_loss = c Omega_k; the
   brake (engaged while stopped) is implicit (see :mod:`.brake`);
3. Omega_{k+1} = Omega_k + dt Omega_dot_k (explicit Euler; the rotor time constants J/c and
   J/|dT_aero/dOmega| are seconds to minutes and the filters and brake are exact or implicit, so
   it stays stable at large steps; on the paper scenario the peak speed moves by 1e-3 rpm from
   dt = 1 ms to 0.1 ms and by 0.01 rpm at 10 ms);
   theta_{k+1} = theta_k + dt (Omega_k + Omega_{k+1}) / 2 (trapezoidal: exact for the piecewise
   linear Omega(t) that Euler produces, so theta is consistent with the speed samples);
4. the filters (wind 1/(tau_w s + 1), speed sensor 1/(0.005 s + 1)) advance exactly with their
   input held over the step; their outputs at t_k are their states (with tau = 0: the input).

External commands (controller in the loop) come with explicit flags (``has_torque_cmd``,
``has_pitch_cmd``): the plant applies them as given (no limits); the internal controller's state
then tracks them so that handing control back is bumpless.  NaN entries of a command array
(``run_driveline``'s "no command at this step") become flags at the Python boundary, so the
compiled loop never tests for NaN.

The filter gains 1 - exp(-dt / tau) are constant for a run: :func:`filter_gains` computes them
once (three ``exp`` calls per run instead of five per step), and ``run_driveline_rows`` writes only
the output rows a caller asks for.  :class:`~rotor_twin.driveline.DrivelineBatch` wraps
:func:`run_driveline` with named results, so its callers need not know the row layout.

The controller, aero and brake functions are compiled inline (``inline="always"``) into
:func:`plant_step`, and it into :func:`run_driveline`: passing the parameter and table arrays
through real calls costs reference counting on every step and doubled the run time.  Numba's
own cache would key a kernel on its source file only and miss an edit to an inlined helper; the
cache directory is therefore named by a hash of all rotor_twin sources (:mod:`rotor_twin._jit`),
so an edit anywhere starts a fresh cache and nothing needs deleting (``test_driveline_plant``
still compares the compiled and the pure-Python kernels).
"""
import numpy as np

from .._jit import njit
from .aero import aero_torque
from .brake import brake_torque
from .filters import lowpass_gain, lowpass_output
from .generator import generator_step
from .layout import (
    FLAG_BRAKE,
    FLAG_CONSTANT_POWER,
    FLAG_EXTERNAL_PITCH,
    FLAG_EXTERNAL_TORQUE,
    FLAG_HELD,
    FLAG_RESTART,
    FLAG_SHUTDOWN,
    N_OUT,
    P_BRAKE_KINETIC,
    P_BRAKE_STATIC,
    P_EFFICIENCY,
    P_INERTIA,
    P_LOSS_DAMPING,
    P_OMEGA_RATED,
    P_PITCH_TAU,
    P_RADIUS,
    P_RHO,
    P_SPEED_TAU,
    P_TSR_FLOOR,
    P_WIND_TAU,
    T_CP,
    T_CP_PITCH,
    T_CP_TSR,
    T_GEN_SPEED,
    T_GEN_TORQUE,
    T_GK_FACTOR,
    T_GK_PITCH,
    X_ABOVE_RATED,
    X_BELOW_S,
    X_GEN_TORQUE,
    X_MODE,
    X_OMEGA,
    X_OMEGA_F,
    X_PITCH,
    X_PITCH_F,
    X_PITCH_INT,
    X_THETA,
    X_TIME,
    X_WIND_F,
    Y_AERO_TORQUE,
    Y_BRAKE_TORQUE,
    Y_CP,
    Y_FLAGS,
    Y_GEN_POWER,
    Y_GEN_TORQUE,
    Y_LOSS_TORQUE,
    Y_OMEGA,
    Y_OMEGA_DOT,
    Y_OMEGA_F,
    Y_PITCH,
    Y_POWER,
    Y_REGION,
    Y_THETA,
    Y_TIME,
    Y_TSR,
    Y_WIND,
    Y_WIND_F,
)
from .pitch import pitch_step
from .supervisor import supervisor_step

__all__ = ["plant_step", "run_driveline", "run_driveline_rows", "filter_gains", "command_flags"]


@njit(inline="always")
def plant_step(x, wind_m_s, dt_s, p, tables, gains, has_torque_cmd, gen_torque_cmd_n_m, has_pitch_cmd, pitch_cmd_rad,
               y):
    """Advance the driveline by one step (x_k -> x_{k+1} in place) and fill the outputs y_k.

    Parameters
    ----------
    x : ndarray, shape (N_STATE,)
        State at t_k (layout X_*); overwritten with the state at t_k + dt.
    wind_m_s : float
        Raw (unfiltered) wind at t_k [m/s].
    dt_s : float
        Step [s], > 0.
    p : ndarray, shape (N_PARAMS,)
        Packed parameters (layout P_*).
    tables : tuple of 7 ndarray
        Lookup tables (layout T_*).
    gains : ndarray, shape (3,)
        :func:`filter_gains` for ``dt_s``: wind, speed-sensor and scheduler-pitch filters.
    has_torque_cmd, has_pitch_cmd : bool
        Whether an external generator torque / pitch command replaces the internal controller.
    gen_torque_cmd_n_m : float
        External generator torque [N m] (used when ``has_torque_cmd``).
    pitch_cmd_rad : float
        External pitch [rad] (used when ``has_pitch_cmd``).
    y : ndarray, shape (N_OUT,)
        Filled with the outputs of step k (layout Y_*).
    """
    omega = x[X_OMEGA]
    wind_f = lowpass_output(x[X_WIND_F], wind_m_s, p[P_WIND_TAU])
    omega_f = lowpass_output(x[X_OMEGA_F], omega, p[P_SPEED_TAU])
    pitch_prev = x[X_PITCH]
    flags = 0
    shutdown, mode, below, restarted = supervisor_step(x[X_MODE], x[X_BELOW_S], wind_f, x[X_TIME], dt_s, p)
    if restarted:
        flags |= FLAG_RESTART

    torque, region, const_power = generator_step(x[X_GEN_TORQUE], omega_f, pitch_prev, wind_f, dt_s, p,
                                                 tables[T_GEN_SPEED], tables[T_GEN_TORQUE], shutdown)
    if const_power:
        flags |= FLAG_CONSTANT_POWER
    if has_torque_cmd:
        torque = gen_torque_cmd_n_m
        flags |= FLAG_EXTERNAL_TORQUE

    if not has_pitch_cmd:
        pitch, pitch_f, integral, above, _ = pitch_step(pitch_prev, x[X_PITCH_F], x[X_PITCH_INT], x[X_ABOVE_RATED],
                                                        omega_f, wind_f, dt_s, p, tables[T_GK_PITCH],
                                                        tables[T_GK_FACTOR], gains[2], shutdown)
    else:
        pitch = pitch_cmd_rad
        pitch_f = x[X_PITCH_F] + gains[2] * (pitch_prev - x[X_PITCH_F])
        integral = pitch
        above = 1.0 if omega_f > p[P_OMEGA_RATED] else 0.0
        flags |= FLAG_EXTERNAL_PITCH

    t_aero, tsr, cp = aero_torque(omega, wind_f, pitch, p[P_RHO], p[P_RADIUS], p[P_TSR_FLOOR],
                                  tables[T_CP_PITCH], tables[T_CP_TSR], tables[T_CP])
    t_loss = p[P_LOSS_DAMPING] * omega
    drive = t_aero - torque - t_loss
    inertia = p[P_INERTIA]
    if shutdown:
        flags |= FLAG_SHUTDOWN | FLAG_BRAKE
    t_brake, held = brake_torque(omega, drive, inertia, dt_s, shutdown, p[P_BRAKE_STATIC], p[P_BRAKE_KINETIC])
    if held:
        flags |= FLAG_HELD
        omega_dot = -omega / dt_s
        omega_next = 0.0
    else:
        omega_dot = (drive - t_brake) / inertia
        omega_next = omega + dt_s * omega_dot

    y[Y_TIME] = x[X_TIME]
    y[Y_OMEGA] = omega
    y[Y_THETA] = x[X_THETA]
    y[Y_OMEGA_DOT] = omega_dot
    y[Y_OMEGA_F] = omega_f
    y[Y_PITCH] = pitch
    y[Y_GEN_TORQUE] = torque
    y[Y_AERO_TORQUE] = t_aero
    y[Y_LOSS_TORQUE] = t_loss
    y[Y_BRAKE_TORQUE] = t_brake
    y[Y_GEN_POWER] = torque * omega
    y[Y_POWER] = p[P_EFFICIENCY] * torque * omega
    y[Y_WIND] = wind_m_s
    y[Y_WIND_F] = wind_f
    y[Y_TSR] = tsr
    y[Y_CP] = cp
    y[Y_REGION] = region
    y[Y_FLAGS] = flags

    x[X_TIME] = x[X_TIME] + dt_s
    x[X_THETA] = x[X_THETA] + 0.5 * dt_s * (omega + omega_next)
    x[X_OMEGA] = omega_next
    x[X_WIND_F] = wind_f + gains[0] * (wind_m_s - wind_f)
    x[X_OMEGA_F] = omega_f + gains[1] * (omega - omega_f)
    x[X_GEN_TORQUE] = torque
    x[X_PITCH] = pitch
    x[X_PITCH_F] = pitch_f
    x[X_PITCH_INT] = integral
    x[X_ABOVE_RATED] = above
    x[X_MODE] = mode
    x[X_BELOW_S] = below


@njit
def filter_gains(dt_s, p):
    """Exact one-step gains 1 - exp(-dt/tau) of the wind, speed-sensor and scheduler-pitch filters."""
    g = np.empty(3)
    g[0] = lowpass_gain(dt_s, p[P_WIND_TAU])
    g[1] = lowpass_gain(dt_s, p[P_SPEED_TAU])
    g[2] = lowpass_gain(dt_s, p[P_PITCH_TAU])
    return g


@njit
def run_driveline_rows(x0, wind_m_s, dt_s, p, tables, gen_torque_cmd_n_m, gen_torque_given, pitch_cmd_rad,
                       pitch_given, rows):
    """Run ``n = len(wind_m_s)`` steps from state ``x0`` (not modified), keeping only output ``rows``.

    Parameters
    ----------
    x0 : ndarray, shape (N_STATE,)
        Initial state; ``x0[X_TIME]`` is t_0.
    wind_m_s : ndarray, shape (n,)
        Raw wind at t_k = t_0 + k dt [m/s].
    dt_s : float
        Fixed step [s].
    p, tables
        Packed parameters and tables.
    gen_torque_cmd_n_m, pitch_cmd_rad : ndarray, shape (n,) or (0,)
        External commands per step; empty: none.
    gen_torque_given, pitch_given : ndarray of bool, shape (n,) or (0,)
        Whether the command of each step is given (else the internal controller acts).
    rows : ndarray of int64, shape (r,)
        The Y_* outputs to keep.

    Returns
    -------
    out : ndarray, shape (r, n)
        ``out[j, k]`` is output ``rows[j]`` of step k.
    x : ndarray, shape (N_STATE,)
        State after the last step (at t_0 + n dt).
    """
    n = wind_m_s.shape[0]
    nr = rows.shape[0]
    out = np.empty((nr, n))
    x = x0.copy()
    y = np.empty(N_OUT)
    t0 = x0[X_TIME]
    gains = filter_gains(dt_s, p)
    use_gen = gen_torque_cmd_n_m.shape[0] > 0
    use_pitch = pitch_cmd_rad.shape[0] > 0
    for k in range(n):
        x[X_TIME] = t0 + k * dt_s
        has_g = use_gen and gen_torque_given[k]
        has_b = use_pitch and pitch_given[k]
        g = gen_torque_cmd_n_m[k] if has_g else 0.0
        b = pitch_cmd_rad[k] if has_b else 0.0
        plant_step(x, wind_m_s[k], dt_s, p, tables, gains, has_g, g, has_b, b, y)
        for j in range(nr):
            out[j, k] = y[rows[j]]
    x[X_TIME] = t0 + n * dt_s
    return out, x


ALL_ROWS = np.arange(N_OUT, dtype=np.int64)


def command_flags(cmd):
    """(values, given) of a command array: NaN entries (no command at that step) become flags."""
    cmd = np.ascontiguousarray(cmd, dtype=float)
    given = ~np.isnan(cmd)
    return np.where(given, cmd, 0.0), given


def run_driveline(x0, wind_m_s, dt_s, p, tables, gen_torque_cmd_n_m, pitch_cmd_rad, rows=None):
    """Run ``n = len(wind_m_s)`` steps from state ``x0`` (not modified).

    ``gen_torque_cmd_n_m``, ``pitch_cmd_rad``: ndarray, shape (n,) or (0,) of external commands
    per step (NaN entries: the internal controller; empty: none).  ``rows`` (default all): the
    Y_* outputs to compute and return.  Returns ``out`` (N_OUT, n) (``out[Y_*, k]`` is output Y_*
    of step k; with ``rows``: (len(rows), n) in that order) and the final state.
    """
    g, g_on = command_flags(gen_torque_cmd_n_m)
    b, b_on = command_flags(pitch_cmd_rad)
    r = ALL_ROWS if rows is None else np.ascontiguousarray(rows, dtype=np.int64)
    return run_driveline_rows(x0, np.ascontiguousarray(wind_m_s, dtype=float), float(dt_s), p, tables, g, g_on, b,
                              b_on, r)
