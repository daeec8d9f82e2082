"""The hot loop: advance the discrete shaft model over many steps (numba, falls back to Python).

One step: locate the speed on the uniform grid, form z = [x_k; u_k] with two inputs per
excitation source, u_s = F_s(Omega) [cos phi_s, sin phi_s], and multiply by the table matrix
interpolated linearly in speed.  The first N rows of the product
are x_{k+1}; the last m rows are the bearing forces of x_k.  Nothing is allocated per step.

The interpolation weight t in [0, 1] between grid speeds is quantised to 1/``levels`` and the
blended matrix is rebuilt only when (interval, quantised weight) changes.  The speed moves slowly
compared with the step (the rotor inertia is 1.5e8 kg m^2), so most steps cost one
matrix-vector product instead of two; the speed resolution is grid_step / levels (0.25 rpm / 128
= 0.002 rpm by default, :data:`~rotor_twin.sim.discrete.GRID_STEP_RPM`).  ``levels = 0`` blends exactly at every step.

What makes it fast, each measured with ``rotor-twin bench-kernel`` or a variant of the loop: the
blended table and the buffers start on a cache line (:data:`ALIGN_BYTES`); the loop is compiled
once for dense and once for block-diagonal tables; the peaks of a step are taken during the next
step's product.  How the product is done: the tables are stored column by
column and the product accumulates four columns at a time into the result (an axpy form).  The
inner loop then runs over contiguous rows with no reduction, which LLVM vectorises without
fastmath, and the result is loaded and stored once per four columns.  Per row dot products
(the previous form) are latency bound on their reduction.  A block-diagonal state map (the
complex-mode model) is done column by column over each column's block only, O(N) instead of
O(N^2); the output rows stay dense.
"""
import math

import numpy as np

from .._jit import njit

__all__ = ["shaft_steps", "shaft_steps_c", "locate", "band_arrays", "minimal_steps", "aligned_copy",
           "is_dense"]

ALIGN_BYTES = 64
"""Alignment of the table and buffers the product streams through (a cache line).  Measured on
this machine's AVX2 (``rotor-twin bench-kernel``): the same SDE-20 product takes 188 ns a step from
a 32-byte-aligned table and 232-243 ns from any other offset, where half the 4-wide loads straddle
two cache lines; numpy and numba place arrays on 16-byte boundaries only."""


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


def band_arrays(blocks, n_state, n_inputs=2):
    """Row ranges (lo, hi), shape (n_state + n_inputs,) each, of the nonzero state rows of every column.

    ``blocks`` = ((start, size), ...) of a block-diagonal state map, or None (dense).  The input
    columns (Gamma, two per excitation source) are dense.
    """
    lo = np.zeros(n_state + n_inputs, dtype=np.int64)
    hi = np.full(n_state + n_inputs, n_state, dtype=np.int64)
    if blocks is not None:
        for a, d in blocks:
            lo[a:a + d] = a
            hi[a:a + d] = a + d
    return lo, hi


@njit
def _aligned_zeros(n):
    """A zero float64 vector of length n whose first element sits on an ALIGN_BYTES boundary."""
    pad = ALIGN_BYTES // 8
    buf = np.zeros(n + pad)
    off = ((ALIGN_BYTES - buf.ctypes.data % ALIGN_BYTES) % ALIGN_BYTES) // 8
    return buf[off:off + n]


def aligned_copy(a):
    """A C-contiguous copy of ``a`` whose data starts on an ALIGN_BYTES boundary (numpy side)."""
    a = np.asarray(a, dtype=float)
    out = _aligned_zeros(a.size).reshape(a.shape)
    out[...] = a
    return out


@njit(inline="always")
def _axpy_cols(T, z, new, r0, r1, c0, c1):
    """new[r0:r1] += T[c0:c1, r0:r1]^T z[c0:c1], four columns at a time."""
    c = c0
    while c + 4 <= c1:
        z0 = z[c]
        z1 = z[c + 1]
        z2 = z[c + 2]
        z3 = z[c + 3]
        t0 = T[c]
        t1 = T[c + 1]
        t2 = T[c + 2]
        t3 = T[c + 3]
        for r in range(r0, r1):
            new[r] += t0[r] * z0 + t1[r] * z1 + t2[r] * z2 + t3[r] * z3
        c += 4
    while c < c1:
        zc = z[c]
        tc = T[c]
        for r in range(r0, r1):
            new[r] += tc[r] * zc
        c += 1


@njit(inline="always")
def _product(T, z, new, n2, dense, lo, hi):
    """new = T^T z for a column-major table T (cols, rows); banded state rows unless ``dense``."""
    rows = new.shape[0]
    cols = z.shape[0]
    for r in range(rows):
        new[r] = 0.0
    if dense:
        _axpy_cols(T, z, new, 0, rows, 0, cols)
    else:
        c = 0
        while c < n2:                                    # diagonal blocks, unrolled for 1 x 1 and 2 x 2
            a = lo[c]
            d = hi[c] - a
            if d == 1:
                new[a] += T[a, a] * z[a]
            elif d == 2:
                z0 = z[a]
                z1 = z[a + 1]
                new[a] += T[a, a] * z0 + T[a + 1, a] * z1
                new[a + 1] += T[a, a + 1] * z0 + T[a + 1, a + 1] * z1
            else:
                for j in range(a, a + d):
                    zj = z[j]
                    tj = T[j]
                    for r in range(a, a + d):
                        new[r] += tj[r] * zj
            c = a + d
        _axpy_cols(T, z, new, 0, n2, n2, cols)           # Gamma columns, all state rows
        _axpy_cols(T, z, new, n2, rows, 0, cols)         # output rows, dense


@njit(inline="always")
def _blend(Ta, Tb, w, out, n2, dense, lo, hi):
    """out = Ta + w (Tb - Ta) on the nonzero entries (one flat, vectorisable loop when dense)."""
    cols = out.shape[0]
    rows = out.shape[1]
    if dense:
        a = Ta.ravel()
        b = Tb.ravel()
        o = out.ravel()
        for j in range(cols * rows):
            o[j] = a[j] + w * (b[j] - a[j])
        return
    for c in range(cols):
        ta = Ta[c]
        tb = Tb[c]
        oc = out[c]
        for r in range(lo[c], hi[c]):
            oc[r] = ta[r] + w * (tb[r] - ta[r])
        for r in range(n2, rows):
            oc[r] = ta[r] + w * (tb[r] - ta[r])


def is_dense(lo, hi, n_state):
    """True when the row ranges of :func:`band_arrays` span every state row (no block structure)."""
    return bool(np.all(lo[:n_state] == 0) and np.all(hi[:n_state] == n_state))


def shaft_steps_c(Wc, start, step, x, omega, phase, amp, y_out, q_out, decimate, decimate_q, y_max, y_min, y_absmax,
                  levels, lo, hi):
    """Advance ``x`` in place over ``len(omega)`` steps, with column-major tables.

    Parameters
    ----------
    Wc : (g, N+2S, N+m) float64, C-contiguous
        Column-major discrete tables (:attr:`~rotor_twin.sim.discrete.DiscreteShaft.Wc`) of a
        model with S excitation sources.
    start, step : float
        Grid of speeds [rad/s].
    x : (N,) float64
        State at the first step; overwritten with the state after the last step.
    omega : (k,) float64
        Speed [rad/s] at each step.
    phase, amp : (k, S) float64, C-contiguous (or (k,) for one source)
        Each source's phase p_s theta + xi_s [rad] and amplitude [N] at each step.
    y_out : (k_out, m) float64
        Bearing forces of every ``decimate``-th step (k_out = ceil(k / decimate)); may have 0 rows.
    q_out : (k_q, N) float64
        States of every ``decimate_q``-th step (k_q = ceil(k / decimate_q)); may have 0 rows.
    y_max, y_min, y_absmax : (m,) float64
        Running maximum, minimum and maximum magnitude of each output, updated in place.
    levels : int
        Quantisation of the interpolation weight (0: exact blend at every step).
    lo, hi : (N+2S,) int64
        Nonzero state rows of each column (:func:`band_arrays`); all 0 and N: dense.

    Notes
    -----
    The speed lookup and the excitation of all steps are computed first, in their own loop: they
    do not depend on the state, and out of the recurrence they no longer sit between one step's
    product and the next (measured: 110 ns of a 520 ns SDE-20 step).

    The loop is compiled twice, for dense and for block-diagonal tables (:func:`is_dense` picks
    one), so that each copy holds only its own product: with both in one loop the SDE-20 step took
    361 ns instead of 322 (one run, AMD EPYC).  Only the copy a model needs is compiled.
    """
    kernel = _compiled_for(lo, hi, x.shape[0])
    phase, amp = _per_source(phase, amp)
    return kernel(Wc, start, step, x, omega, phase, amp, y_out, q_out, decimate, decimate_q, y_max, y_min, y_absmax,
                  levels, lo, hi)


@njit(inline="always")
def _steps(Wc, start, step, x, omega, phase, amp, y_out, q_out, decimate, decimate_q, y_max, y_min, y_absmax,
           levels, lo, hi, dense):
    """The loop of :func:`shaft_steps_c`; ``dense`` is a constant of each compiled copy."""
    n2 = x.shape[0]
    cols = Wc.shape[1]
    rows = Wc.shape[2]
    m = rows - n2
    g = Wc.shape[0]
    nk = omega.shape[0]
    ns = phase.shape[1]                      # excitation sources: inputs z[n2 + 2 s], z[n2 + 2 s + 1]
    seg = np.empty(nk, dtype=np.int64)
    wgt = np.empty(nk)
    u = np.empty((nk, 2 * ns))
    for k in range(nk):
        i, t = locate(omega[k], start, step, g)
        seg[k] = i
        wgt[k] = t
        for s in range(ns):
            u[k, 2 * s] = amp[k, s] * math.cos(phase[k, s])
            u[k, 2 * s + 1] = amp[k, s] * math.sin(phase[k, s])
    # two buffers [x (N) | outputs (m) | spare]: the product of one reads [x_k, u_k] and writes
    # [x_k+1, y_k] into the other, whose first 2 S output slots then take u_k+1 (no state copies)
    size = max(rows, cols)
    za = _aligned_zeros(size)
    zb = _aligned_zeros(size)
    for c in range(n2):
        za[c] = x[c]
    T = _aligned_zeros(cols * rows).reshape((cols, rows))
    cur_i = -1
    cur_q = -1
    cur_t = -1.0
    store_y = y_out.shape[0] > 0
    store_q = q_out.shape[0] > 0
    jy = 0                                   # next rows of y_out and q_out, and steps until they are due
    jq = 0
    due_y = 0
    due_q = 0
    # this call's extremes, merged into y_max / y_min / y_absmax at the end: max |v| over the steps is
    # max(|min v|, |max v|), so two running comparisons a step do the work of three
    lmax = np.full(m, -np.inf)
    lmin = np.full(m, np.inf)
    for k in range(nk):
        if k % 2 == 0:
            z = za
            new = zb
        else:
            z = zb
            new = za
        if k > 0:                            # the extremes of the previous step's outputs, which z
            for r in range(m):               # holds until its first slots take u_k: done here, off
                v = z[n2 + r]                # the path from one product to the next, they cost about
                                             # half the 27 ns a step they took after the product
                lmax[r] = v if v > lmax[r] else lmax[r]
                lmin[r] = v if v < lmin[r] else lmin[r]
        i = seg[k]
        t = wgt[k]
        for c in range(2 * ns):
            z[n2 + c] = u[k, c]
        if levels > 0:
            tq = int(t * levels + 0.5)
            if i != cur_i or tq != cur_q:
                cur_i = i
                cur_q = tq
                _blend(Wc[i], Wc[i + 1], tq / levels, T, n2, dense, lo, hi)
        elif i != cur_i or t != cur_t:
            cur_i = i
            cur_t = t
            _blend(Wc[i], Wc[i + 1], t, T, n2, dense, lo, hi)
        _product(T, z[:cols], new[:rows], n2, dense, lo, hi)
        if store_y:
            if due_y == 0:
                for r in range(m):
                    y_out[jy, r] = new[n2 + r]
                jy += 1
                due_y = decimate
            due_y -= 1
        if store_q:
            if due_q == 0:
                for c in range(n2):
                    q_out[jq, c] = z[c]
                jq += 1
                due_q = decimate_q
            due_q -= 1
    last = za if nk % 2 == 0 else zb
    if nk > 0:
        for r in range(m):
            v = last[n2 + r]
            lmax[r] = v if v > lmax[r] else lmax[r]
            lmin[r] = v if v < lmin[r] else lmin[r]
    for r in range(m):
        hi_v = lmax[r]
        lo_v = lmin[r]
        if hi_v >= lo_v:                     # at least one value that is not NaN
            y_max[r] = hi_v if hi_v > y_max[r] else y_max[r]
            y_min[r] = lo_v if lo_v < y_min[r] else y_min[r]
            a = abs(hi_v)
            b = abs(lo_v)
            a = b if b > a else a
            y_absmax[r] = a if a > y_absmax[r] else y_absmax[r]
    for c in range(n2):
        x[c] = last[c]
    return x


@njit
def _steps_dense(Wc, start, step, x, omega, phase, amp, y_out, q_out, decimate, decimate_q, y_max, y_min, y_absmax,
                 levels, lo, hi):
    return _steps(Wc, start, step, x, omega, phase, amp, y_out, q_out, decimate, decimate_q, y_max, y_min, y_absmax,
                  levels, lo, hi, True)


@njit
def _steps_banded(Wc, start, step, x, omega, phase, amp, y_out, q_out, decimate, decimate_q, y_max, y_min, y_absmax,
                  levels, lo, hi):
    return _steps(Wc, start, step, x, omega, phase, amp, y_out, q_out, decimate, decimate_q, y_max, y_min, y_absmax,
                  levels, lo, hi, False)


def _per_source(phase, amp):
    """Phases and amplitudes as (k, S) arrays: a (k,) array (one source) becomes a (k, 1) view."""
    if phase.ndim == 1:
        phase = phase.reshape(-1, 1)
    if amp.ndim == 1:
        amp = amp.reshape(-1, 1)
    return phase, amp


def _compiled_for(lo, hi, n_state):
    """The compiled copy of the loop for tables with these row ranges."""
    return _steps_dense if is_dense(lo, hi, n_state) else _steps_banded


_DENSE = {}


def shaft_steps(W, start, step, x, omega, phase, amp, y_out, q_out, decimate, decimate_q, y_max, y_min, y_absmax,
                levels=128, band=None):
    """Advance ``x`` in place over ``len(omega)`` steps (the signature of the row-major kernel it replaces).

    ``W`` is (g, N+m, N+2) as rows x columns: :attr:`DiscreteShaft.W`, a view of the column-major
    tables, costs no copy; any other array is transposed once per call.  ``band`` =
    :attr:`DiscreteShaft.band` uses the block-diagonal structure (dense when None).  See
    :func:`shaft_steps_c` for the parameters.
    """
    Wc = W.transpose(0, 2, 1)
    if not Wc.flags.c_contiguous:
        Wc = np.ascontiguousarray(Wc)
    n2 = x.shape[0]
    key = (n2, Wc.shape[1], band)
    if key not in _DENSE:
        lo, hi = band_arrays(band, n2, Wc.shape[1] - n2)
        _DENSE[key] = lo, hi, _compiled_for(lo, hi, n2)
    lo, hi, kernel = _DENSE[key]
    phase, amp = _per_source(phase, amp)
    return kernel(Wc, float(start), float(step), x, omega, phase, amp, y_out, q_out, int(decimate), int(decimate_q),
                  y_max, y_min, y_absmax, int(levels), lo, hi)


@njit
def minimal_steps(T, z0, n_steps, lo, hi, n_inputs=2):
    """The limit the kernel is measured against: the same product with a fixed table, nothing else.

    ``T`` (N+2S, N+m) is one column-major grid table (pass it through :func:`aligned_copy`, as the
    kernel aligns its blended table); each step is ``new = T^T z`` (banded as the kernel does it)
    and the state part is fed back (``n_inputs`` = 2 S input columns follow the N state
    columns), so the steps cannot be overlapped or skipped.  Returns the final z.  Of the forms
    tried this is the fastest (AMD EPYC, ns a step, SDE-20 / cm-40): 188-192 / 303-305 here;
    190 / 339 compiled once per table kind, as the kernel is; 202 / 333 with the kernel's two
    alternating buffers instead of the copy of the state.
    """
    cols = T.shape[0]
    rows = T.shape[1]
    n2 = cols - n_inputs
    dense = True
    for c in range(n2):
        if lo[c] != 0 or hi[c] != n2:
            dense = False
    z = z0.copy()
    new = np.zeros(rows)
    for _ in range(n_steps):
        _product(T, z, new, n2, dense, lo, hi)
        for c in range(n2):
            z[c] = new[c]
    return z
