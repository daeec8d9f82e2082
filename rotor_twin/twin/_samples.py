"""Compiled per-sample loops of the live estimator (:mod:`rotor_twin.twin.estimation`): a batch's checks
and the speed and angle of the filter's steps.

Each is the plain loop of what :meth:`LiveEstimation.offer` and :meth:`StepHistory.at` describe, in
one call instead of a dozen numpy calls a batch or a tick (whose overhead, not their arithmetic, was
the cost).  ``test/test_twin_estimation.py`` checks them against the numpy formulation.
"""
import numpy as np

from .._jit import njit

__all__ = ["screen", "place", "steps_at"]


@njit(cache=True)
def screen(v, limit, ok):
    """Mark in ``ok`` the values that are finite and within +-``limit``; (non-finite, absurd, first ok or -1)."""
    nonfinite = absurd = 0
    first = -1
    for j in range(len(v)):
        x = v[j]
        if not np.isfinite(x):
            nonfinite += 1
            ok[j] = False
        elif abs(x) > limit:
            absurd += 1
            ok[j] = False
        else:
            ok[j] = True
            if first < 0:
                first = j
    return nonfinite, absurd, first


@njit(cache=True)
def place(t, v, ok, grid0, dt, tol, t_future, next_k, L, ybuf, col, seen, batch_id):
    """Put the ``ok`` samples (stamps ``t`` [ns], values ``v``) into column ``col`` of the ring ``ybuf`` (L rows).

    In order, a sample is: off the grid (more than ``tol`` [ns] from ``grid0 + k dt``), in the future
    (``t > t_future``), late (``k < next_k``), beyond the ring (``k >= next_k + L``: counted as future),
    a second one for its step (in this batch, ``seen[row] == batch_id``, or already in the ring) or taken.

    Returns (off_grid, future, late, duplicate, taken, newest taken stamp, oldest in-time stamp); the
    stamps are -1 when there is none (an in-time sample is one not dropped as off-grid, future or late).
    """
    off = fut = late = dup = taken = 0
    newest = -1
    oldest = -1
    for j in range(len(t)):
        if not ok[j]:
            continue
        d = t[j] - grid0
        r = d % dt
        if min(r, dt - r) > tol:
            off += 1
            continue
        if t[j] > t_future:
            fut += 1
            continue
        k = np.int64(np.rint(d / dt))
        if k < next_k:
            late += 1
            continue
        if oldest < 0 or t[j] < oldest:
            oldest = t[j]
        if k >= next_k + L:
            fut += 1
            continue
        row = k % L
        if seen[row] == batch_id:
            dup += 1
            continue
        seen[row] = batch_id
        if np.isnan(ybuf[row, col]):
            ybuf[row, col] = v[j]
            taken += 1
            if t[j] > newest:
                newest = t[j]
        else:
            dup += 1
    return off, fut, late, dup, taken, newest, oldest


@njit(cache=True)
def steps_at(times, omega, theta, n, dt, t, w_out, th_out):
    """Speed and angle at times ``t`` [ns] from the first ``n`` kept steps (start ``times``, speed ``omega``,
    angle ``theta``): the step's speed and its angle carried on at it.  False when a time lies outside them."""
    if n == 0:
        return False
    for i in range(len(t)):
        # the last step starting at or before t[i] (binary search, as np.searchsorted(..., "right") - 1)
        lo, hi = 0, n
        while lo < hi:
            mid = (lo + hi) // 2
            if times[mid] <= t[i]:
                lo = mid + 1
            else:
                hi = mid
        j = lo - 1
        if j < 0 or t[i] - times[j] >= dt:
            return False
        w_out[i] = omega[j]
        th_out[i] = theta[j] + omega[j] * ((t[i] - times[j]) * 1e-9)
    return True
