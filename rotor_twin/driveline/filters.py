"""First-order low-pass filters 1/(tau s + 1), discretised exactly for a sample-and-hold input.

y_{k+1} = y_k + (1 - exp(-dt/tau)) (u_k - y_k) is the exact solution of tau dy/dt = u - y over one
step when u is held at u_k, so it is stable and exact (for a held input) at any step size.

The filter output at t_k is its state y_k (it depends on inputs before t_k only), so the step
response sampled at t_k is exactly 1 - exp(-t_k / tau).  A time constant of 0 means no filter:
the output is the current input (:func:`lowpass_output`), not the previous one.
"""
import math

import numpy as np

from .._jit import njit

__all__ = ["lowpass_gain", "lowpass_step", "lowpass_output", "lowpass_series"]


@njit(inline="always")
def lowpass_gain(dt_s, tau_s):
    """Gain a = 1 - exp(-dt/tau) of one exact step [-]; 1 when ``tau_s`` <= 0 (no filter)."""
    if tau_s <= 0.0:
        return 1.0
    return 1.0 - math.exp(-dt_s / tau_s)


@njit(inline="always")
def lowpass_step(y, u, dt_s, tau_s):
    """One exact step of tau dy/dt = u - y with u held over ``dt_s`` [s]; returns y_{k+1}."""
    return y + lowpass_gain(dt_s, tau_s) * (u - y)


@njit(inline="always")
def lowpass_output(y, u, tau_s):
    """Filter output at t_k: the state ``y`` [any unit], or the current input ``u`` when ``tau_s`` <= 0."""
    return u if tau_s <= 0.0 else y


@njit(inline="always")
def lowpass_series(u, dt_s, tau_s, y0):
    """Filter a uniformly sampled signal.

    Parameters
    ----------
    u : ndarray, shape (n,)
        Input samples u(t_k), t_k = t_0 + k dt, each held over [t_k, t_{k+1}).
    dt_s : float
        Sample interval [s].
    tau_s : float
        Time constant [s] (0: no filter).
    y0 : float
        Filter state at t_0.

    Returns
    -------
    ndarray, shape (n,)
        y(t_k); y[0] = y0 and y[k+1] = y[k] + a (u[k] - y[k]).  For u = 1 and y0 = 0 this is
        exactly 1 - exp(-t_k / tau).  With ``tau_s`` <= 0: a copy of ``u``.
    """
    n = u.shape[0]
    y = np.empty(n)
    if tau_s <= 0.0:
        y[:] = u
        return y
    a = lowpass_gain(dt_s, tau_s)
    state = y0
    for k in range(n):
        y[k] = state
        state = state + a * (u[k] - state)
    return y
