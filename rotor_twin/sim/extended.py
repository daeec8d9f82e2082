"""The shaft kernel's recurrence in extended precision: what the float64 kernel rounds.

:func:`extended_steps` takes the same grid interval and quantised weight as the kernel at every
step (the compiled :func:`~rotor_twin.sim.kernel.locate`), the same float64 excitation, and blends
and multiplies the tables in numpy's ``longdouble`` (x87 80-bit on x86-64 Linux: 64-bit
mantissa).  The difference between a float64 kernel and this is the kernel's rounding alone,
whatever order its sums take.  It is a plain Python loop (about 30 us a step for SDE-20's 56 x 42
table, 1 ms for the lumped 200-DOF one, measured on a 2-core AMD EPYC): a check, not a solver.
:func:`relative_errors` is how a float64 result is compared with it (or with another kernel).
"""
import numpy as np

from .kernel import locate

__all__ = ["extended_steps", "relative_errors", "EXTENDED_MANTISSA_BITS"]

EXTENDED_MANTISSA_BITS = np.finfo(np.longdouble).nmant
"""Mantissa bits of numpy's longdouble here (52: no wider than float64 on this platform)."""


def extended_steps(W, start_rad_s, step_rad_s, omega_rad_s, phase_rad, amp_n, levels=128, progress=None):
    """States (k, N) and bearing forces (k, m) of ``k`` kernel steps from rest, in extended precision.

    ``W`` (g, N+m, N+2S): :attr:`DiscreteShaft.W`; the other arguments as for
    :func:`~rotor_twin.sim.kernel.shaft_steps` (``levels`` = 0: the exact weight at every step).
    Row k of the states is the state at the start of step k (the kernel's ``q_out`` with
    ``decimate_q`` = 1); row k of the forces is step k's output.  ``progress(k)`` is called every
    10 000 steps.  Both are returned as float64.
    """
    L = np.longdouble
    Wl = np.asarray(W).astype(L)
    g, rows, cols = Wl.shape
    ph = np.asarray(phase_rad, dtype=float).reshape(len(omega_rad_s), -1)
    am = np.asarray(amp_n, dtype=float).reshape(len(omega_rad_s), -1)
    n2 = cols - 2 * ph.shape[1]
    u = np.empty((len(omega_rad_s), 2 * ph.shape[1]))
    u[:, 0::2] = am * np.cos(ph)
    u[:, 1::2] = am * np.sin(ph)
    z = np.zeros(cols, dtype=L)
    k_steps = len(omega_rad_s)
    q = np.zeros((k_steps, n2))
    y = np.zeros((k_steps, rows - n2))
    cur = None
    for k in range(k_steps):
        i, t = locate(float(omega_rad_s[k]), float(start_rad_s), float(step_rad_s), g)
        w = L(int(t * levels + 0.5)) / L(levels) if levels else L(t)
        if (i, w) != cur:
            cur = (i, w)
            T = Wl[i] + w * (Wl[i + 1] - Wl[i])
        q[k] = z[:n2]
        z[n2:] = u[k]
        new = T @ z
        y[k] = new[n2:]
        z[:n2] = new[:n2]
        if progress is not None and k % 10000 == 0:
            progress(k)
    return q, y


def relative_errors(a, ref):
    """(whole array, worst column) of max |a - ref|: over the array's max |ref|, and per column over
    that column's max |ref| (states: per state; forces: per channel).  A 1-D array is one row.  A
    column whose reference is all zero counts 0 if ``a`` is zero there too, else infinity."""
    ref = np.atleast_2d(np.asarray(ref, dtype=float))
    d = np.abs(np.atleast_2d(np.asarray(a, dtype=float)) - ref)
    top = np.abs(ref).max(axis=0)
    worst = d.max(axis=0)
    per_column = np.where(top > 0, worst / np.where(top > 0, top, 1.0), np.where(worst > 0, np.inf, 0.0))
    return float(d.max() / top.max()), float(per_column.max())
