"""The hot loop: advance the discrete shaft model over many steps (numba, falls back to Python).

One step: locate the speed on the uniform grid, form z = [x_k; F(Omega) cos phi_k, F sin phi_k]
and multiply by the table matrix interpolated linearly in speed.  The first 2n rows of the
product are x_{k+1}; the last m rows are the bearing forces of x_k.  Nothing is allocated per step.

The interpolation weight t in [0, 1] between grid speeds is quantised to 1/``levels`` and the
blended matrix is rebuilt only when (interval, quantised weight) changes.  The speed moves slowly
compared with the step (the rotor inertia is 1.5e8 kg m^2), so most steps cost one
matrix-vector product instead of two; the speed resolution is grid_step / levels (0.5 rpm / 128
= 0.004 rpm by default).  ``levels = 0`` blends exactly at every step.
"""
import math

import numpy as np

from rotor_twin._jit import njit

__all__ = ["shaft_steps", "locate"]


@njit(fastmath=True)
def locate(omega, start, step, n_grid):
    """(i, t): grid interval and fraction for a speed, clamped to the grid."""
    s = (omega - start) / step
    if s <= 0.0:
        return 0, 0.0
    i = int(s)
    if i >= n_grid - 1:
        return n_grid - 2, 1.0
    return i, s - i


@njit(fastmath=True)
def shaft_steps(W, start, step, x, omega, phase, amp, y_out, q_out, decimate, decimate_q, y_max, y_min, y_absmax,
                levels=128):
    """Advance ``x`` in place over ``len(omega)`` steps.

    Parameters
    ----------
    W : (g, 2n+m, 2n+2) float64
        Discrete tables (see :class:`~rotor_twin.sim.discrete.DiscreteShaft`).
    start, step : float
        Grid of speeds [rad/s].
    x : (2n,) float64
        State [q, q'] at the first step; overwritten with the state after the last step.
    omega, phase, amp : (k,) float64
        Speed [rad/s], excitation phase p theta + xi [rad], and amplitude [N] at each step.
    y_out : (k_out, m) float64
        Bearing forces of every ``decimate``-th step (k_out = ceil(k / decimate)); may have 0 rows.
    q_out : (k_q, 2n) float64
        States of every ``decimate_q``-th step (k_q = ceil(k / decimate_q)); may have 0 rows.
    y_max, y_min, y_absmax : (m,) float64
        Running maximum, minimum and maximum magnitude of each output, updated in place.
    levels : int
        Quantisation of the interpolation weight (0: exact blend at every step).
    """
    n2 = x.shape[0]
    rows = W.shape[1]
    m = rows - n2
    cols = W.shape[2]
    g = W.shape[0]
    z = np.empty(cols)
    new = np.empty(rows)
    Wt = np.empty((rows, cols))
    cur_i = -1
    cur_q = -1
    store_y = y_out.shape[0] > 0
    store_q = q_out.shape[0] > 0
    for k in range(omega.shape[0]):
        i, t = locate(omega[k], start, step, g)
        for c in range(n2):
            z[c] = x[c]
        z[n2] = amp[k] * math.cos(phase[k])
        z[n2 + 1] = amp[k] * math.sin(phase[k])
        Wa = W[i]
        Wb = W[i + 1]
        if levels > 0:
            tq = int(t * levels + 0.5)
            if i != cur_i or tq != cur_q:
                cur_i = i
                cur_q = tq
                w = tq / levels
                for r in range(rows):
                    for c in range(cols):
                        Wt[r, c] = Wa[r, c] + w * (Wb[r, c] - Wa[r, c])
            for r in range(rows):
                a = 0.0
                for c in range(cols):
                    a += Wt[r, c] * z[c]
                new[r] = a
        else:
            for r in range(rows):
                a = 0.0
                b = 0.0
                for c in range(cols):
                    a += Wa[r, c] * z[c]
                    b += Wb[r, c] * z[c]
                new[r] = a + t * (b - a)
        for r in range(m):
            v = new[n2 + r]
            if v > y_max[r]:
                y_max[r] = v
            if v < y_min[r]:
                y_min[r] = v
            if abs(v) > y_absmax[r]:
                y_absmax[r] = abs(v)
        if store_y and k % decimate == 0:
            j = k // decimate
            for r in range(m):
                y_out[j, r] = new[n2 + r]
        if store_q and k % decimate_q == 0:
            j = k // decimate_q
            for c in range(n2):
                q_out[j, c] = x[c]
        for c in range(n2):
            x[c] = new[c]
    return x
