"""The detectors' per-sample loops, compiled (numba when available, see :mod:`rotor_twin._jit`).

Each is the loop its class documents, statement for statement (the same floating-point operations
in the same order, so the results are bit for bit those of the plain Python loops they replace):

- :func:`next_judged`: the search for the next sample :meth:`~.tracked.TrackedTest.run` judges;
- :func:`sos_cascade`: scipy's ``sosfilt`` along axis 0 with its state ``zi`` (sections in direct
  form II transposed, as scipy's own loop), for :class:`~.iso20816.BandRms`.

(:meth:`~.residual.ResidualTest.run` stays a Python loop: its partial-row and speed-shape rules are
not compiled yet.)
"""
import numpy as np

from .._jit import njit

__all__ = ["next_judged", "sos_cascade", "NONE"]

NONE = np.iinfo(np.int64).min
"""An absent stamp (Python's None) in the int state arrays."""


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
