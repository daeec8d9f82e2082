"""The detectors' per-sample loops, compiled (numba when available, see :mod:`rotor_twin._jit`).

Each is the loop its class documents, statement for statement (the same floating-point operations
in the same order, so the results are bit for bit those of the plain Python loops they replace):

- :func:`residual_loop`: :meth:`~.residual.ResidualTest.run` (baseline learning, CUSUM, window sum);
- :func:`next_judged`: the search for the next sample :meth:`~.tracked.TrackedTest.run` judges;
- :func:`sos_cascade`: scipy's ``sosfilt`` along axis 0 with its state ``zi`` (sections in direct
  form II transposed, as scipy's own loop), for :class:`~.iso20816.BandRms`.

The classes keep their state in Python; :func:`residual_loop` takes it in a float array ``st`` and an
int array ``it`` (None stamps as ``NONE``) and hands it back updated, with the alarms raised as arrays.
"""
import numpy as np

from .._jit import njit

__all__ = ["residual_loop", "next_judged", "sos_cascade", "NONE"]

NONE = np.iinfo(np.int64).min
"""An absent stamp (Python's None) in the int state arrays."""


@njit(cache=True)
def residual_loop(t, x, m, settle_ns, W, slope, offset, h, hw, st, it, q_out, g_out, w_out, al_kind, al_t, al_on,
                  al_v):
    """st = [settle_sum, baseline (NaN: learning), g, window sum, last window sum];
    it = [t0, settle_n, g onset, window n, window start]; returns the number of alarms written
    (kind 0 cusum, 1 window)."""
    settle_sum, baseline, g, ws, last_ws = st[0], st[1], st[2], st[3], st[4]
    t0, settle_n, g_on, wn, w0 = it[0], it[1], it[2], it[3], it[4]
    learning = baseline != baseline
    na = 0
    for k in range(len(x)):
        tk, v = t[k], x[k]
        if t0 == NONE:
            t0 = tk
        if learning:
            if tk - t0 < settle_ns:
                if v == v:
                    settle_sum += v
                    settle_n += 1
                g_out[k] = g
                continue
            baseline = settle_sum / settle_n if settle_n else m
            learning = False
        if v - v != 0.0:
            g_out[k] = g
            continue
        q = m * v / baseline
        q_out[k] = q
        g_new = g + slope * q - offset
        if g_new <= 0.0:
            g, g_on = 0.0, NONE
        else:
            if g == 0.0:
                g_on = tk
            g = g_new
            if g >= h:
                al_kind[na], al_t[na], al_on[na], al_v[na] = 0, tk, g_on, g
                na += 1
                g, g_on = 0.0, NONE
        g_out[k] = g
        if wn == 0:
            w0 = tk
        ws += q
        wn += 1
        if wn == W:
            w_out[k] = ws
            last_ws = ws
            if ws >= hw:
                al_kind[na], al_t[na], al_on[na], al_v[na] = 1, tk, w0, ws
                na += 1
            ws, wn = 0.0, 0
    st[0], st[1], st[2], st[3], st[4] = settle_sum, baseline, g, ws, last_ws
    it[0], it[1], it[2], it[3], it[4] = t0, settle_n, g_on, wn, w0
    return na


@njit(cache=True)
def next_judged(t, valid, start, next_ns):
    """The first index k >= ``start`` with ``valid[k]`` and ``t[k] >= next_ns`` [ns], or -1: the next sample
    :meth:`~.tracked.TrackedTest.run` judges (its judgements are ``decorrelation_s`` apart, so the samples
    between are passed over here, and the judgement itself stays in Python: its ``** 0.5`` is Python's pow,
    which compiled code would replace by a square root that differs in the last bit now and then)."""
    for k in range(start, len(t)):
        if valid[k] and t[k] >= next_ns:
            return k
    return -1


@njit(cache=True)
def sos_cascade(sos, x, zi, y):
    """y (K, c) = the second-order sections ``sos`` (S, 6, a0 = 1) applied to x (K, c) along axis 0, from and
    updating the state ``zi`` (S, 2, c) in place (scipy.signal.sosfilt's recursion)."""
    S = sos.shape[0]
    for n in range(x.shape[0]):
        for c in range(x.shape[1]):
            x_cur = x[n, c]
            for s in range(S):
                x_new = sos[s, 0] * x_cur + zi[s, 0, c]
                zi[s, 0, c] = sos[s, 1] * x_cur - sos[s, 4] * x_new + zi[s, 1, c]
                zi[s, 1, c] = sos[s, 2] * x_cur - sos[s, 5] * x_new
                x_cur = x_new
            y[n, c] = x_cur
