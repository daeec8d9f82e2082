"""The detectors' per-sample loops, compiled (numba when available, see :mod:`rotor_twin._jit`).

- :func:`sos_cascade`: scipy's ``sosfilt`` along axis 0 with its state ``zi`` (sections in direct
  form II transposed, as scipy's own loop, the same operations in the same order), for
  :class:`~.iso20816.BandRms`.

:meth:`~.residual.ResidualTest.run` and :meth:`~.tracked.TrackedTest.run` stay Python loops: their
partial-row, speed-shape and learned-scale rules are not compiled yet.
"""

from .._jit import njit

__all__ = ["sos_cascade"]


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
