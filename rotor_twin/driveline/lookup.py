"""Clamped table lookups (1-D linear, 2-D bilinear) as numba-compatible plain functions.

Breakpoints must be strictly increasing.  Outside the breakpoints the value at the nearest edge is
held (Simulink's "clip" extrapolation), which is how the published model's Cp table and the
gain-correction table are read.
"""
from .._jit import njit

__all__ = ["find_interval", "interp_clamped", "bilinear_clamped"]


@njit(inline="always")
def find_interval(xs, x):
    """Index i of the interval [xs[i], xs[i+1]] holding ``x``, clamped to [0, len(xs) - 2].

    Parameters
    ----------
    xs : ndarray, shape (n,), n >= 2
        Strictly increasing breakpoints.
    x : float
        Query point (NaN gives an arbitrary valid index).
    """
    lo = 0
    hi = xs.shape[0] - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if x >= xs[mid]:
            lo = mid
        else:
            hi = mid
    return lo


@njit(inline="always")
def interp_clamped(x, xs, ys):
    """Linear interpolation of (xs, ys) at ``x``, held constant outside [xs[0], xs[-1]].

    Parameters
    ----------
    x : float
        Query point.
    xs, ys : ndarray, shape (n,)
        Breakpoints (strictly increasing) and values; n = 1 gives a constant.
    """
    n = xs.shape[0]
    if n == 1 or x <= xs[0]:
        return ys[0]
    if x >= xs[n - 1]:
        return ys[n - 1]
    i = find_interval(xs, x)
    w = (x - xs[i]) / (xs[i + 1] - xs[i])
    return ys[i] + w * (ys[i + 1] - ys[i])


@njit(inline="always")
def _weight(xs, x):
    """Interval index and weight of ``x`` in ``xs`` with clamping: returns (i, w), w in [0, 1]."""
    n = xs.shape[0]
    if n == 1:
        return 0, 0.0
    if x <= xs[0]:
        return 0, 0.0
    if x >= xs[n - 1]:
        return n - 2, 1.0
    i = find_interval(xs, x)
    return i, (x - xs[i]) / (xs[i + 1] - xs[i])


@njit(inline="always")
def bilinear_clamped(x, y, xs, ys, z_flat):
    """Bilinear interpolation of a table z(xs[i], ys[j]) at (x, y), clamped at the edges.

    Parameters
    ----------
    x, y : float
        Query point (row coordinate, column coordinate).
    xs : ndarray, shape (nx,)
        Row breakpoints, strictly increasing (nx = 1 allowed).
    ys : ndarray, shape (ny,)
        Column breakpoints, strictly increasing (ny = 1 allowed).
    z_flat : ndarray, shape (nx * ny,)
        Row-major table: ``z_flat[i * ny + j] = z(xs[i], ys[j])``.
    """
    ny = ys.shape[0]
    i, wx = _weight(xs, x)
    j, wy = _weight(ys, y)
    i1 = i + 1 if xs.shape[0] > 1 else i
    j1 = j + 1 if ny > 1 else j
    z00 = z_flat[i * ny + j]
    z01 = z_flat[i * ny + j1]
    z10 = z_flat[i1 * ny + j]
    z11 = z_flat[i1 * ny + j1]
    return ((1.0 - wx) * ((1.0 - wy) * z00 + wy * z01)
            + wx * ((1.0 - wy) * z10 + wy * z11))
